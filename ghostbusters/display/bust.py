"""Bust mode's view: the rules are :class:`ghostbusters.game.bust.BustGame` (any registered
inference module tracks the ghosts there, through the evidence of each probe, wait and bust).

- :class:`BustWindow`, :func:`run_bust` -- the pygame front end (the ``bust`` view): clicks
  probe or bust, keys as in :data:`BUST_KEYS`; the cells show the module's beliefs as colours
  and percentages. :meth:`BustWindow.play_script` plays scripted probes (``--probe x,y``,
  ``--probe-script``: :func:`parse_probes`, :func:`read_probe_script`) that re-render a
  lecture's sequence.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ghostbusters.board import Board
from ghostbusters.display import colours as pal
from ghostbusters.display.camera import fit_scale
from ghostbusters.display.defaults import DEFAULTS
from ghostbusters.display.export import Recording
from ghostbusters.display.frame import Axes, Frame, Percentages, Probes, TrueGhosts
from ghostbusters.display.layers import (
    BeliefLayer,
    GhostLayer,
    JailLayer,
    OutlineLayer,
    PercentLayer,
    ProbeLayer,
)
from ghostbusters.display.layers.marks import reading_bands
from ghostbusters.display.render import Renderer
from ghostbusters.display.shell import register_view
from ghostbusters.display.window_base import COMMON_KEYS, BoardWindow, Key
from ghostbusters.errors import GhostbustersError
from ghostbusters.files import read_text
from ghostbusters.game.bust import READING_COST, WRONG_BUST_COST, BustGame
from ghostbusters.game.bust_advisor import BustAdvisor

__all__ = ["BUST_KEYS", "READING_COST", "WRONG_BUST_COST", "BustGame", "BustWindow",
           "ScriptStep", "parse_cell", "parse_probes", "read_probe_script", "run_bust"]
#: How many recent probes keep their colour dot on the board.
SHOWN_PROBES = 6


#: Bust mode's keyboard (help is generated from it); clicks probe or bust.
BUST_KEYS: tuple[Key, ...] = (
    Key((), "click a cell", "take a reading there (1 point; time passes)", "click_at"),
    Key(("b", "space"), "B / Space, click", "bust that cell (a miss costs 10)", "arm"),
    Key(("t", "return", "enter"), "T / Enter", "let time pass without a reading", "wait_key"),
    Key(("a",), "A", "show / hide the advisor's suggestion (probe or bust where)", "toggle_advice"),
    Key(("g",), "G", "show / hide the ghosts", "toggle_ghosts"),
    Key(("r",), "R", "new game (next seed)", "restart"),
    *COMMON_KEYS,
)


@register_view
class BustWindow(BoardWindow):
    """Bust mode in a window (or on any Surface): clicks probe or bust, keys as in the help.

    ``recording`` (``--record``) keeps a frame after every probe, bust and wait (and the first).
    """

    name = "bust"
    KEYS = BUST_KEYS
    HINT = "H: help \u00b7 click a cell: reading"
    #: The layers its legend explains, in order.
    LEGEND = (BeliefLayer, PercentLayer, ProbeLayer, OutlineLayer, GhostLayer, JailLayer)

    def __init__(self, make_game: Any, seed: int, zoom: float = 1.0, show_ghosts: bool = False,
                 title: str = "exact", screen: Any = None, recording: Recording | None = None,
                 palette: str = DEFAULTS.palette, belief_scale: str = DEFAULTS.belief_scale) -> None:
        super().__init__(screen)
        self.make_game = make_game
        self.belief_scale = belief_scale
        self.title = title
        self.show_ghosts = show_ghosts
        self.palette = palette
        self.armed = False
        self.advice = False
        self.advisor = BustAdvisor()
        self.game: BustGame = make_game(seed)
        board = self.game.board
        self.cell = max(28, fit_scale(board, 1, zoom))  # room for the percentages
        self._make_views(self.cell)
        self.screen = self._own_screen(screen)
        self.recording = recording
        self.actions = 0  # probes, busts and waits so far: a recording's frame numbers
        self.capture(0)

    def _make_views(self, cell: float) -> None:
        self.renderer = Renderer(self.game.board, cell, len(self.game.ghost_models),
                                 self.game.sensor, palette=self.palette, viewport=self.pane_viewport(),
                                 legend=self.LEGEND, belief_scale=self.belief_scale)
        self.view = self.renderer.views[0]

    def click_at(self, pos: tuple[int, int]) -> None:
        self.click(self.view.cell_at(pos, self.renderer.origins()[0]))

    def arm(self, name: str, char: str) -> None:
        self.armed = not self.armed and not self.game.over

    def wait_key(self, name: str, char: str) -> None:
        if not self.game.over:
            self.game.wait()
            self._record()

    def toggle_ghosts(self, name: str, char: str) -> None:
        self.show_ghosts = not self.show_ghosts

    def toggle_advice(self, name: str, char: str) -> None:
        self.advice = not self.advice

    def suggestion(self) -> tuple[str, int] | None:
        """The advisor's next action (:class:`~ghostbusters.game.bust_advisor.BustAdvisor`),
        or ``None`` when it is not shown or the game is over."""
        if not self.advice or self.game.over:
            return None
        return self.advisor.suggest(self.game)

    def restart(self, name: str, char: str) -> None:
        self.game = self.make_game((self.game.seed or 0) + 1)
        self.armed = False

    def click(self, cell: int) -> None:
        if cell < 0 or self.game.over:
            return
        if self.armed:
            self.game.bust(cell)
            self.armed = False
        else:
            self.game.probe(cell)
        self._record()

    def play_script(self, script: Sequence[ScriptStep]) -> None:
        """Run scripted probes, busts and waits (``--probe``, ``--probe-script``) in order,
        keeping a frame after each; stops when the game is won."""
        for step in script:
            if self.game.over:
                break
            if step.action == "wait":
                self.game.wait()
            elif step.action == "bust":
                self.game.bust(step.cell)
            else:
                self.game.probe(step.cell)
            self._record()

    def frame(self) -> Frame:
        g = self.game
        marks = {}
        labels = g.sensor.labels or ()
        for cell, readings in g.probes:
            seen = [r for r in readings if r is not None]
            if seen and labels:  # the reddest reading: the nearest ghost
                marks[cell] = pal.READING_COLOURS.get(labels[min(seen)], pal.TEXT)
        note = "BUST: click a cell" if self.armed else f"readings {g.readings_taken}"
        if g.wrong_busts:
            note += f"  misses {g.wrong_busts}"
        advice = self.suggestion()
        if advice is not None:
            action, cell = advice
            x, y = g.board.cell(cell)
            marks[cell] = pal.ADVICE
            note += f"  advice: {'BUST' if action == 'bust' else 'probe'} ({x},{y})"
        overlays: list = [Percentages(), Axes()]
        if self.show_ghosts or g.over:
            overlays.append(TrueGhosts(g.ghosts))
        if marks:
            overlays.append(Probes(marks))
        return Frame(beliefs=g.beliefs, readings=g.readings, turn=g.turn, score=g.score,
                     title=f"bust mode  {self.title}  seed {g.seed}", note=note, status=self.hint(),
                     captured=g.busted.tolist(), overlays=overlays)

    def draw(self) -> Any:
        self.renderer.draw(self.screen, [self.frame()])
        g = self.game
        if g.over:
            self._box([("BUSTED!", pal.BANNER_WON),
                       (f"score {g.score}: {g.readings_taken} readings, {g.wrong_busts} misses",
                        pal.TEXT), ("R: play again    Q: quit", pal.DIM_TEXT)])
        elif self.help:
            self._help_box("Bust mode", border=None)
        return self.screen

    def help_lines(self) -> list[str]:
        bands = ", ".join(f"{label} {band}" for label, band in reading_bands())
        return ["Goal: bust every ghost for as few points as you can: a reading costs 1, a "
                "wrong bust 10.",
                f"A reading at a cell is each ghost's noisy distance from it, as a colour: {bands}. "
                "The cells show where the ghosts may be, in percent."]

    def final_score(self) -> str:
        g = self.game
        head = "busted every ghost" if g.over else f"left at turn {g.turn}"
        return f"{head}: score {g.score}, {g.readings_taken} readings, {g.wrong_busts} misses " \
            f"(seed {g.seed})"

    def _record(self) -> None:
        self.actions += 1
        self.capture(self.actions, f"bust{self.game.seed}_{self.actions:04d}")

    def close(self) -> None:
        written = self.finish_recording()
        if written:
            print(f"recorded {written}")
        if not self.offscreen:
            print(self.final_score())


@dataclass(frozen=True)
class ScriptStep:
    """One scripted bust-mode action: ``probe`` or ``bust`` a cell, or ``wait``."""

    action: str
    cell: int = -1


def parse_cell(board: Board, text: str, where: str) -> int:
    """``x,y`` as a cell of ``board``; a one-line error naming ``where`` otherwise."""
    parts = text.replace(" ", "").split(",")
    try:
        x, y = (int(v) for v in parts)
    except ValueError:
        raise GhostbustersError(f"{where}: {text!r} is not x,y (two whole numbers)") from None
    inside = 0 <= x < board.width and 0 <= y < board.height
    cell = int(board.index_grid[x, y]) if inside else -1
    if cell < 0:
        raise GhostbustersError(f"{where}: ({x}, {y}) is not an open cell of {board.name} "
                                f"({board.width}x{board.height}, y = 0 at the bottom)")
    return cell


def parse_probes(board: Board, probes: Sequence[str]) -> list[ScriptStep]:
    """``--probe x,y`` options as probe steps."""
    return [ScriptStep("probe", parse_cell(board, p, f"--probe {p}")) for p in probes]


def read_probe_script(board: Board, path: str) -> list[ScriptStep]:
    """A probe script: one action a line -- ``x,y`` or ``probe x,y``, ``bust x,y``, ``wait``;
    ``#`` starts a comment. Errors name ``file:line:col``."""
    text = read_text(path, "probe script")  # capped; a FIFO or /dev/zero refused unread
    steps = []
    for number, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0]
        body = line.strip()
        if not body:
            continue
        col = len(line) - len(line.lstrip()) + 1
        word, _, rest = body.partition(" ")
        if word in ("wait", "bust", "probe"):
            action, arg = word, rest.strip()
        else:
            action, arg = "probe", body
        if action == "wait":
            if arg:
                raise GhostbustersError(f"{path}:{number}:{col}: 'wait' takes no cell")
            steps.append(ScriptStep("wait"))
            continue
        if not arg:
            raise GhostbustersError(f"{path}:{number}:{col}: '{action}' needs a cell x,y")
        try:
            steps.append(ScriptStep(action, parse_cell(board, arg, "")))
        except GhostbustersError as exc:
            raise GhostbustersError(f"{path}:{number}:{col}{exc}") from None
    return steps


def run_bust(window: BustWindow) -> int:
    """The interactive loop of bust mode on the display (:class:`NoDisplayError` without one)."""
    from ghostbusters.display.shell import run_loop

    hint = ("bust mode is played with the mouse, so it needs one; render it headless with "
            "`ghostbusters snapshot --mode bust --probe x,y out.png` or `ghostbusters play "
            "--mode bust --probe x,y --record bust.gif`")

    def attach(screen: Any) -> BustWindow:
        window.screen = screen
        window.offscreen = False  # built off-screen, shown in the window from here
        return window

    return run_loop(attach, window.view.size, hint)
