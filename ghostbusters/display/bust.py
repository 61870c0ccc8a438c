"""Bust mode, the lecture's Ghostbusters HMM: no Pacman; probe cells for colours, then bust.

- :class:`BustGame` -- the rules, with no pygame: the ghosts start anywhere (the uniform
  prior) and move by their model once per time step; a probe is one time step, then one colour
  reading per living ghost taken at the clicked cell (cost :data:`READING_COST`); a bust on a
  ghost's cell catches it (all caught: won), a bust on an empty cell costs
  :data:`WRONG_BUST_COST`; ``wait()`` lets a time step pass for free.
- :class:`ProbeSensor`, :func:`probe_board` -- how bust mode feeds the ordinary inference
  modules (below).
- :class:`BustWindow`, :func:`run_bust` -- the pygame front end (the ``bust`` view), and
  :meth:`BustWindow.play_script` for scripted probes (``--probe x,y``, ``--probe-script``:
  :func:`parse_probes`, :func:`read_probe_script`) that re-render a lecture's sequence.

Why an adapter, not the hunt's observations as they are
--------------------------------------------------------
In the hunt, ``Observation.pacman`` means two things: where the reading was taken, and a cell
no living ghost can be on (it would have been captured), so exact inference gives that cell
zero probability, both in ``observe`` (the sensor's likelihood is 0 there) and in ``elapse``
(before the move). Neither holds for a probe: the ghost may sit on the probed cell -- that is
what a red reading says -- and nothing rules any cell out when time passes. So bust mode
still goes through the ``InferenceModule`` interface, with two adapters:

* :class:`ProbeSensor` wraps the colour sensor with the same table (``sensor.table``) but a
  likelihood that keeps the probed cell; observations carry the probed cell as ``pacman``.
* :func:`probe_board` is the board plus one unreachable *phantom* cell (index ``n``, own
  region, Stop only). Time steps are elapsed with "Pacman" on the phantom, so the cell the
  module rules out is one no ghost can be on; the first step removes the prior's mass there.

The shown beliefs are the module's first ``n`` columns. A wrong bust's information (no ghost
on that cell) is not fed to the module; the player already knows it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ghostbusters.board import Board
from ghostbusters.display import colours as pal
from ghostbusters.display.board_view import Frame, fit_scale
from ghostbusters.display.export import Recording
from ghostbusters.display.render import Renderer
from ghostbusters.display.shell import register_view
from ghostbusters.display.window_base import COMMON_KEYS, BoardWindow, Key
from ghostbusters.errors import GhostbustersError
from ghostbusters.game.rules import streams
from ghostbusters.inference.base import InferenceModule, Observation
from ghostbusters.models.ghosts import GhostModel
from ghostbusters.models.sensors import Sensor

READING_COST = 1
WRONG_BUST_COST = 10
#: How many recent probes keep their colour dot on the board.
SHOWN_PROBES = 6


class ProbeSensor(Sensor):
    """A sensor read at a probed cell: ``base``'s table, and the probed cell is not ruled out."""

    def __init__(self, base: Sensor) -> None:
        self.base = base
        self.name = base.name  # type: ignore[misc]
        self.labels = base.labels  # type: ignore[misc]

    def params(self) -> dict[str, float]:
        return self.base.params()

    def distance_table(self, max_distance: int) -> np.ndarray:
        return self.base.distance_table(max_distance)

    def likelihood(self, board: Board, reading: int, pacman: int) -> np.ndarray:
        table = self.table(board)
        if not 0 <= reading < table.shape[1]:
            return np.zeros(board.n)
        return table[board.manhattan(pacman), reading]

    def likelihoods(self, board: Board, readings: np.ndarray, pacman: int) -> np.ndarray:
        return self.table(board)[board.manhattan(pacman)][:, readings].T.copy()


def probe_board(board: Board) -> Board:
    """``board`` plus a phantom cell ``n`` that no ghost reaches (see the module docstring)."""
    key = ("display", "bust", "probe-board")
    if key not in board._cache:
        n = board.n
        neighbours = np.vstack([board.neighbours, [[n, -1, -1, -1, -1]]])
        xy = np.vstack([board.xy, board.xy[:1]])  # any position: no reading is taken there
        region = np.append(board.region, board.region.max() + 1)
        for a in (neighbours, xy, region):
            a.flags.writeable = False
        board._cache[key] = dataclasses.replace(
            board, xy=xy, neighbours=neighbours, region=region, pacman_start=n, _cache={}
        )
    return board._cache[key]


class BustGame:
    """The rules of bust mode (see the module docstring).

    Parameters
    ----------
    board, ghost_models, sensor : the world (``sensor`` should be the colour sensor).
    inference : an uninitialised module; it tracks the ghosts through the adapters.
    seed : the game's seed (ghost moves and readings; the module gets its own stream).
    """

    def __init__(self, board: Board, ghost_models: Sequence[GhostModel], sensor: Sensor,
                 inference: InferenceModule, seed: int | None = 0) -> None:
        self.board = board
        self.ghost_models = tuple(ghost_models)
        self.sensor = sensor
        self.inference = inference
        self.seed = seed
        rng = streams(seed)
        self.rng = rng.world
        self.phantom = board.n
        self.ghosts = self.rng.integers(board.n, size=len(self.ghost_models))
        self.turn = 0
        self.score = 0
        self.readings_taken = 0
        self.wrong_busts = 0
        self.readings: tuple[int | None, ...] = tuple(None for _ in self.ghost_models)
        self.probes: list[tuple[int, tuple[int | None, ...]]] = []
        inference.initialize(probe_board(board), self.ghost_models, ProbeSensor(sensor),
                             rng.inference)
        self._time_step()

    @property
    def busted(self) -> np.ndarray:
        return self.ghosts < 0

    @property
    def won(self) -> bool:
        return bool(self.busted.all())

    @property
    def over(self) -> bool:
        return self.won

    @property
    def beliefs(self) -> np.ndarray:
        """(G, n) beliefs over the board's cells; zero rows for busted ghosts."""
        b = np.array(self.inference.beliefs[:, : self.board.n], dtype=np.float64)
        b[self.busted] = 0.0
        total = b.sum(axis=1, keepdims=True)
        return np.divide(b, total, out=np.zeros_like(b), where=total > 0)

    def _placeholder(self) -> tuple[int | None, ...]:
        # elapse reads only which ghosts are captured from the readings
        return tuple(None if g < 0 else 0 for g in self.ghosts.tolist())

    def _time_step(self) -> None:
        before = self.ghosts.copy()
        for g, model in enumerate(self.ghost_models):  # a handful of ghosts, not cells
            if before[g] < 0:
                continue
            others = np.delete(before, g)[None, :] if model.uses_context else None
            self.ghosts[g] = model.sample(self.board, before[[g]], self.rng, None, others)[0]
        self.turn += 1
        self.inference.elapse(Observation(self.turn, self.phantom, self._placeholder()))

    def _check(self, cell: int) -> int:
        if self.over:
            raise GhostbustersError("the game is over")
        if not 0 <= cell < self.board.n:
            raise GhostbustersError(f"{cell} is not a cell of {self.board.name}")
        return int(cell)

    def wait(self) -> None:
        """Let one time step pass without a reading (free)."""
        self._check(0)
        self._time_step()

    def probe(self, cell: int) -> tuple[int | None, ...]:
        """One time step, then a reading per living ghost at ``cell``; costs a point."""
        cell = self._check(cell)
        self._time_step()
        living = np.flatnonzero(self.ghosts >= 0)
        values = self.sensor.sample(self.board, self.ghosts[living], cell, self.rng)
        readings: list[int | None] = [None] * len(self.ghost_models)
        for g, r in zip(living.tolist(), values.tolist()):
            readings[g] = int(r)
        self.readings = tuple(readings)
        self.inference.observe(Observation(self.turn, cell, self.readings))
        self.score -= READING_COST
        self.readings_taken += 1
        self.probes = (self.probes + [(cell, self.readings)])[-SHOWN_PROBES:]
        return self.readings

    def bust(self, cell: int) -> bool:
        """Bust ``cell``: True if a ghost was there (caught), else it costs the miss."""
        cell = self._check(cell)
        hit = self.ghosts == cell
        if hit.any():
            self.ghosts[hit] = -1
            self.readings = tuple(None if h else r for h, r in zip(hit.tolist(), self.readings))
            return True
        self.score -= WRONG_BUST_COST
        self.wrong_busts += 1
        return False


#: Bust mode's keyboard (help is generated from it); clicks probe or bust.
BUST_KEYS: tuple[Key, ...] = (
    Key((), "click a cell", "take a reading there (1 point; time passes)", "click_at"),
    Key(("b", "space"), "B / Space, click", "bust that cell (a miss costs 10)", "arm"),
    Key(("t", "return", "enter"), "T / Enter", "let time pass without a reading", "wait_key"),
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

    def __init__(self, make_game: Any, seed: int, zoom: float = 1.0, show_ghosts: bool = False,
                 title: str = "exact", screen: Any = None, recording: Recording | None = None,
                 palette: str = "default") -> None:
        super().__init__(screen)
        self.make_game = make_game
        self.title = title
        self.show_ghosts = show_ghosts
        self.palette = palette
        self.armed = False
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
                                 legend="bust")
        self.view = self.renderer.views[0]

    def resize(self, width: int, height: int) -> None:
        """Bust mode keeps its cell size in a resized window (the board stays at the top left)."""

    def click_at(self, pos: tuple[int, int]) -> None:
        self.click(self.view.cell_at(pos))

    def arm(self, name: str, char: str) -> None:
        self.armed = not self.armed and not self.game.over

    def wait_key(self, name: str, char: str) -> None:
        if not self.game.over:
            self.game.wait()
            self._record()

    def toggle_ghosts(self, name: str, char: str) -> None:
        self.show_ghosts = not self.show_ghosts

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
        return Frame(beliefs=g.beliefs, pacman=None, readings=g.readings, turn=g.turn,
                     score=g.score, title=f"bust mode  {self.title}  seed {g.seed}", note=note,
                     ghosts=g.ghosts if (self.show_ghosts or g.over) else None,
                     numbers="all", marks=marks, captured=g.busted.tolist())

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

    def _record(self) -> None:
        self.actions += 1
        self.capture(self.actions, f"bust{self.game.seed}_{self.actions:04d}")

    def close(self) -> None:
        written = self.finish_recording()
        if written:
            print(f"recorded {written}")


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
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise GhostbustersError(f"{path}: cannot read the probe script: "
                                f"{getattr(exc, 'strerror', None) or exc}") from None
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
        return window

    return run_loop(attach, window.view.size, hint)
