"""The interactive pygame window: keyboard or agent play, compare panes, banner, help.

- :class:`PlaySetup` -- what ``ghostbusters play`` asked for (world, inference specs, agent).
- :class:`Match` -- one game and its panes, with no pygame: the first inference spec is
  Pacman's (it drives the agent, or just shows beliefs for a person at the keys), the others
  are :class:`~ghostbusters.game.loop.Watcher` s on the same session, and every pane's
  total-variation distance to an exact pane (added unseen if none is shown) is kept live.
- :class:`PlayWindow` -- draws a match's panes side by side and handles the keys: arrows/WASD
  move (one turn a press), P pause, +/- speed, G ghosts, B beliefs, N numbers, R next seed,
  H help, Q/Esc quit (the keys, resizing and the clock shared by every window are in
  :class:`~ghostbusters.display.window_base.BoardWindow`). It draws on any Surface, so tests
  and recordings run off-screen.
- :func:`open_screen` -- the display window, or :class:`NoDisplayError` (one line, exit 2).
- :func:`run_loop` -- the interactive loop for any window object (play, replay, stationary).
- :func:`run_window`, :func:`run_headless` -- the play window's loop, and a recorded game played
  off-screen to its end.

With ``--record DIR`` every turn's frame is a PNG in ``DIR`` and every game is a JSON game record
(:class:`~ghostbusters.game.record.Recorder`): the first game ``DIR/game.json``, games after a
restart ``DIR/game-SEED.json``; a game left before its end is saved as a partial record.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ghostbusters.analysis.metrics import tv_distance
from ghostbusters.board import Board
from ghostbusters.display import colours as pal
from ghostbusters.display.board_view import BoardView, Frame, default_cell_size, load_pygame
from ghostbusters.display.window_base import MAX_FPS as MAX_FPS  # kept importable from here
from ghostbusters.display.window_base import MIN_FPS as MIN_FPS
from ghostbusters.display.window_base import BoardWindow
from ghostbusters.errors import GhostbustersError
from ghostbusters.game.agents import make_agent
from ghostbusters.game.loop import GameResult, GameSession, Hunter, Listener, TurnEvent, Watcher
from ghostbusters.game.record import Recorder, record_path
from ghostbusters.inference.spec import make_inference
from ghostbusters.models.ghosts import GhostModel
from ghostbusters.models.sensors import Sensor
from ghostbusters.world import World

#: SDL drivers that draw nowhere a person can see.
HEADLESS_DRIVERS = frozenset({"dummy", "offscreen"})
PANE_GAP = 8
FRAME_RATE = 60

HELP_LINES = (
    "arrows / WASD   move (one turn per press), Space: stay",
    "P               pause / resume the agent",
    "+ / -           agent speed",
    "G               show / hide the true ghosts",
    "B               beliefs on / off",
    "N               each ghost's most likely cell",
    "R               restart with the next seed",
    "H               this help",
    "Q / Esc         quit",
)


class NoDisplayError(GhostbustersError):
    """No display to open a window on."""

    def __init__(self, reason: str, hint: str | None = None) -> None:
        self.reason = reason
        super().__init__(
            f"no display available ({reason}); " + (hint or (
                "use `ghostbusters run --text`, or "
                "`ghostbusters play --record DIR --agent greedy` to write PNG frames"))
        )


def total_variation(beliefs: np.ndarray, reference: np.ndarray) -> float:
    """Mean over the ghosts alive in ``reference`` of ``0.5 * sum |b - ref|``."""
    alive = reference.sum(axis=1) > 0
    if not alive.any():
        return 0.0
    return float(tv_distance(beliefs[alive], reference[alive]).mean())


def _is_exact(spec: str) -> bool:
    return spec.strip() == "exact"


@dataclass
class PlaySetup:
    """The world and the players of ``ghostbusters play``."""

    world: World
    specs: Sequence[str] = ("exact",)
    options: dict[str, object] = field(default_factory=dict)
    agent: str | None = None
    seed: int = 0
    fps: float = 8.0
    zoom: float = 1.0
    show_ghosts: bool = False
    record: Path | None = None

    @property
    def board(self) -> Board:
        return self.world.board

    @property
    def ghost_models(self) -> Sequence[GhostModel]:
        return self.world.ghost_models

    @property
    def sensor(self) -> Sensor:
        return self.world.sensor


class Match:
    """One game with one pane per inference spec (see the module docstring).

    ``listeners`` hear the game too (e.g. a :class:`~ghostbusters.game.record.Recorder`).
    """

    def __init__(self, setup: PlaySetup, seed: int, listeners: Sequence[Listener] = ()) -> None:
        self.setup = setup
        self.seed = seed
        specs = list(setup.specs)
        self.specs = specs
        modules = [make_inference(s, **setup.options) for s in specs]
        # A person at the keys still gets beliefs: the Hunter's module runs, the agent idles.
        self.hunter = Hunter(modules[0], make_agent(setup.agent or "stop"))
        self.watchers = [Watcher(m, k) for k, m in enumerate(modules[1:])]
        self.reference: int | Watcher | None = None
        if len(specs) > 1:
            exact = [k for k, s in enumerate(specs) if _is_exact(s)]
            if exact:
                self.reference = exact[0]
            else:
                self.reference = Watcher(make_inference("exact"), len(specs))
        heard: list = list(self.watchers)
        if isinstance(self.reference, Watcher):
            heard.append(self.reference)
        heard += list(listeners)
        self.session = GameSession(setup.world, self.hunter, seed=seed, listeners=heard)
        self.event: TurnEvent = self.session.start()

    @property
    def over(self) -> bool:
        return self.session.over

    @property
    def result(self) -> GameResult | None:
        return self.session.result

    def pane_beliefs(self) -> list[np.ndarray]:
        """(G, n) beliefs of each pane, the driving module first."""
        return [self.event.beliefs] + [w.beliefs for w in self.watchers]

    def distances(self) -> list[float | None]:
        """Each pane's total-variation distance to the exact reference (``None``: no compare)."""
        if self.reference is None:
            return [None] * len(self.specs)
        panes = self.pane_beliefs()
        ref = self.reference.beliefs if isinstance(self.reference, Watcher) \
            else panes[self.reference]
        return [total_variation(b, ref) for b in panes]

    def step(self, move: int | None = None) -> TurnEvent | None:
        """One turn (``move=None``: the agent's); ``None`` if the game is over or the move is
        into a wall."""
        if self.over:
            return None
        if move is not None and self.setup.board.neighbours[self.event.evidence.pacman,
                                                              move] < 0:
            return None
        self.event = self.session.advance(move)
        return self.event


def pane_views(setup: PlaySetup, cell: int) -> tuple[list[BoardView], tuple[int, int]]:
    """One view per pane at ``cell`` pixels, and the size of all panes side by side."""
    views = [BoardView(setup.board, cell, len(setup.ghost_models), setup.sensor)
             for _ in setup.specs]
    w, h = views[0].size
    return views, (len(views) * w + (len(views) - 1) * PANE_GAP, h)


def open_screen(size: tuple[int, int], hint: str | None = None) -> Any:
    """A resizable window of ``size``; :class:`NoDisplayError` (with ``hint`` for what to do
    instead) if no display can be opened."""
    pg = load_pygame()
    if (sys.platform.startswith("linux") and "SDL_VIDEODRIVER" not in os.environ
            and not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY")):
        # Asking SDL here only adds its own complaints on stderr to the same answer.
        raise NoDisplayError("neither DISPLAY nor WAYLAND_DISPLAY is set", hint)
    try:
        pg.display.init()
        driver = pg.display.get_driver()
        if driver in HEADLESS_DRIVERS:
            pg.display.quit()
            raise NoDisplayError(f"SDL video driver is {driver!r}", hint)
        screen = pg.display.set_mode(size, pg.RESIZABLE)
    except pg.error as exc:
        pg.display.quit()
        raise NoDisplayError(str(exc).splitlines()[0] if str(exc) else "SDL could not open a window",
                             hint) from None
    pg.display.set_caption("ghostbusters")
    return screen


class PlayWindow(BoardWindow):
    """A match drawn as panes side by side, with the keyboard and the agent's clock.

    Parameters
    ----------
    setup : what to play.
    screen : the Surface to draw on (the display's, or an off-screen one); ``None`` makes an
        off-screen Surface of the right size.
    """

    MOVE_KEYS = {
        "up": 1, "w": 1, "down": 2, "s": 2, "right": 3, "d": 3, "left": 4, "a": 4,
        "space": 0, ".": 0,
    }

    pane_gap = PANE_GAP

    def __init__(self, setup: PlaySetup, screen: Any = None) -> None:
        super().__init__()
        self.setup = setup
        self.seed = setup.seed
        self.fps = float(setup.fps)
        self.paused = False
        self.show_ghosts = setup.show_ghosts
        self.show_beliefs = True
        self.numbers = False
        self.show_speed = True  # the agent's speed in the status bar (not in snapshots)
        self.cell = default_cell_size(setup.board, len(setup.specs), setup.zoom)
        self._make_views(self.cell)
        self.screen = self._own_screen(screen)
        self.recorder: Recorder | None = None
        self.first_seed = setup.seed
        self.new_game(self.seed)

    # -- state ------------------------------------------------------------------------------

    @property
    def panes(self) -> int:  # type: ignore[override]
        return len(self.views)

    @property
    def view(self) -> BoardView:
        """The first pane's view (all panes share its sizes)."""
        return self.views[0]

    @property
    def size(self) -> tuple[int, int]:
        return self._size

    def _make_views(self, cell: int) -> None:
        self.views, self._size = pane_views(self.setup, cell)

    def new_game(self, seed: int) -> None:
        self.save_record()  # the game being left, if it has not ended (and so saved) yet
        self.seed = seed
        listeners = []
        if self.setup.record is not None:
            self.recorder = Recorder(self.record_file(seed), seed=seed, meta={
                "agent": self.setup.agent or "keyboard", "inference": self.setup.specs[0],
                "source": "ghostbusters play"}, force=True)  # the folder was checked up front
            listeners.append(self.recorder)
        self.match = Match(self.setup, seed, listeners)
        self._due = 0.0
        self._record()

    def record_file(self, seed: int) -> Path | None:
        """The game record of the game with ``seed`` under ``--record`` (``None`` without)."""
        folder = self.setup.record
        if folder is None:
            return None
        path = folder / "game.json"
        return path if seed == self.first_seed else record_path(path, seed)

    def save_record(self) -> None:
        """Write the current game's record now if it has not ended (an ended game saved itself)."""
        if self.recorder is not None and not self.match.over and self.recorder.path is not None:
            self.recorder.save(self.recorder.path)

    def close(self) -> None:
        """The window is closing: keep the record of an unfinished game."""
        self.save_record()

    # -- input ------------------------------------------------------------------------------

    def on_key(self, name: str, char: str) -> None:
        """Moves, pause, toggles, restart and speed (by pygame key name: ``"up"``, ``"p"``)."""
        if self._speed_key(name, char):
            return
        if name == "p":
            self.paused = not self.paused
        elif name == "g":
            self.show_ghosts = not self.show_ghosts
        elif name == "b":
            self.show_beliefs = not self.show_beliefs
        elif name == "n":
            self.numbers = not self.numbers
        elif name == "r":
            self.new_game(self.seed + 1)
        elif name in self.MOVE_KEYS and self.setup.agent is None and not self.paused:
            if self.match.step(self.MOVE_KEYS[name]) is not None:
                self._record()

    def tick(self, seconds: float) -> int:
        """Let ``seconds`` pass on the agent's clock; returns the turns played."""
        if self.setup.agent is None or self.paused or self.match.over:
            return 0
        return self._run_clock(seconds, lambda: not self.match.over, self._agent_turn)

    def _agent_turn(self) -> None:
        self.match.step()
        self._record()

    # -- drawing ----------------------------------------------------------------------------

    def frames(self) -> list[Frame]:
        """One :class:`Frame` per pane for the current turn."""
        m, ev = self.match, self.match.event
        obs = ev.evidence
        tv = m.distances()
        agent = self.setup.agent or "keyboard"
        frames = []
        for k, (spec, beliefs) in enumerate(zip(m.specs, m.pane_beliefs())):
            if tv[k] is not None:
                note = f"TV {tv[k]:.3f}" + ("  (exact)" if tv[k] == 0 and _is_exact(spec) else "")
            else:
                note = f"{agent}" + (f" {self.fps:g}/s" if self.setup.agent and self.show_speed else "")
            if k == 0 and self.paused:
                note = "paused  " + note
            title = spec + ("  drives" if k == 0 and len(m.specs) > 1 else "") + \
                f"   seed {m.seed}"
            frames.append(Frame(
                beliefs=beliefs, pacman=obs.pacman, readings=tuple(obs.reading_list()), turn=obs.turn,
                score=ev.score, title=title, note=note,
                ghosts=ev.ghosts if self.show_ghosts else None, facing=ev.move,
                numbers="argmax" if self.numbers else "off", show_beliefs=self.show_beliefs,
            ))
        return frames

    def draw(self) -> Any:
        """Draw the panes, then the banner or the help on top; returns the Surface."""
        screen = self.screen
        screen.fill(pal.BACKGROUND)
        x = 0
        for view, frame in zip(self.views, self.frames()):
            if x + view.size[0] <= screen.get_width() and view.size[1] <= screen.get_height():
                view.draw(screen, frame, (x, 0))
            x += view.size[0] + PANE_GAP
        if self.match.over and self.match.result is not None:
            self._banner(self.match.result)
        if self.help:
            self._help_box("Keys", HELP_LINES)
        return screen

    def _banner(self, r: GameResult) -> None:
        colour = pal.BANNER_WON if r.won else pal.BANNER_LOST
        head = "WON" if r.won else "LOST"
        self._box([(f"{head}   score {r.score}", colour),
                   (f"{r.moves} turns, {r.captured}/{r.ghosts} ghosts caught", pal.TEXT),
                   ("R: play again (next seed)    Q: quit", pal.DIM_TEXT)], colour)

    def _record(self) -> None:
        """With ``--record``, write this turn's frame as a PNG."""
        folder = self.setup.record
        if folder is None:
            return
        turn = self.match.event.evidence.turn
        self._save_frame(folder / f"game{self.seed}_turn{turn:04d}.png")


def run_loop(make_window: Any, size: tuple[int, int], hint: str | None = None) -> int:
    """Open a window of ``size``, build ``make_window(screen)`` and run it until the user quits.

    The window object needs ``process_events() -> bool``, ``tick(seconds)``, ``draw()``, a
    ``screen`` attribute and optionally ``close()`` (called however the loop ends).
    :class:`NoDisplayError` (with ``hint``) if there is no display.
    """
    pg = load_pygame()
    screen = open_screen(size, hint)
    window = None
    try:
        window = make_window(screen)
        clock = pg.time.Clock()
        while window.process_events():
            window.screen = pg.display.get_surface()
            window.tick(clock.get_time() / 1000.0)
            window.draw()
            pg.display.flip()
            clock.tick(FRAME_RATE)
    finally:
        if window is not None and hasattr(window, "close"):
            window.close()
        pg.display.quit()
    return 0


def run_window(setup: PlaySetup) -> int:
    """Open the window and play until the player quits; :class:`NoDisplayError` without one."""
    _, size = pane_views(setup, default_cell_size(setup.board, len(setup.specs), setup.zoom))
    return run_loop(lambda screen: PlayWindow(setup, screen), size)


def run_headless(setup: PlaySetup) -> GameResult:
    """Play one game off-screen to its end under the agent, recording every turn."""
    if setup.agent is None:
        raise GhostbustersError("an off-screen game needs --agent (nobody is at the keys)")
    window = PlayWindow(setup)
    while not window.match.over:
        window.match.step()
        window._record()
    assert window.match.result is not None
    return window.match.result
