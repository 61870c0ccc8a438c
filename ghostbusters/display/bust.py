"""Bust mode, the lecture's Ghostbusters HMM: no Pacman; probe cells for colours, then bust.

- :class:`BustGame` -- the rules, with no pygame: the ghosts start anywhere (the uniform
  prior) and move by their model once per time step; a probe is one time step, then one colour
  reading per living ghost taken at the clicked cell (cost :data:`READING_COST`); a bust on a
  ghost's cell catches it (all caught: won), a bust on an empty cell costs
  :data:`WRONG_BUST_COST`; ``wait()`` lets a time step pass for free.
- :class:`ProbeSensor`, :func:`probe_board` -- how bust mode feeds the ordinary inference
  modules (below).
- :class:`BustWindow`, :func:`run_bust` -- the pygame front end.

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
from pathlib import Path
from typing import Any

import numpy as np

from ghostbusters.board import Board
from ghostbusters.display import colours as pal
from ghostbusters.display.board_view import BoardView, Frame, default_cell_size
from ghostbusters.display.window_base import BoardWindow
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


BUST_HELP = (
    "click a cell       take a reading there (1 point; time passes)",
    "B / Space, click   bust that cell (a miss costs 10)",
    "T / Enter          let time pass without a reading",
    "G                  show / hide the ghosts",
    "R                  new game (next seed)",
    "H                  this help     Q / Esc  quit",
)


class BustWindow(BoardWindow):
    """Bust mode in a window (or on any Surface): clicks probe or bust, keys as in the help."""

    def __init__(self, make_game: Any, seed: int, zoom: float = 1.0, show_ghosts: bool = False,
                 title: str = "exact", screen: Any = None, record: Path | None = None) -> None:
        super().__init__()
        self.make_game = make_game
        self.title = title
        self.show_ghosts = show_ghosts
        self.record = record
        self.armed = False
        self.game: BustGame = make_game(seed)
        board = self.game.board
        self.cell = max(28, default_cell_size(board, 1, zoom))  # room for the percentages
        self.view = BoardView(board, self.cell, len(self.game.ghost_models), self.game.sensor)
        self.screen = self._own_screen(screen)
        self._frames = 0

    def handle(self, event: Any) -> None:
        """A left click probes or busts; other events as in every window."""
        if event.type == self.pg.MOUSEBUTTONDOWN and event.button == 1:
            self.click(self.view.cell_at(event.pos))
        else:
            super().handle(event)

    def resize(self, width: int, height: int) -> None:
        """Bust mode keeps its cell size in a resized window (the board stays at the top left)."""

    def on_key(self, name: str, char: str) -> None:
        if name in ("b", "space"):
            self.armed = not self.armed and not self.game.over
        elif name in ("t", "return", "enter") and not self.game.over:
            self.game.wait()
            self._record()
        elif name == "g":
            self.show_ghosts = not self.show_ghosts
        elif name == "r":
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
                     numbers="all", marks=marks)

    def draw(self) -> Any:
        self.screen.fill(pal.BACKGROUND)
        self.view.draw(self.screen, self.frame())
        g = self.game
        if g.over:
            self._box([("BUSTED!", pal.BANNER_WON),
                       (f"score {g.score}: {g.readings_taken} readings, {g.wrong_busts} misses",
                        pal.TEXT), ("R: play again    Q: quit", pal.DIM_TEXT)])
        elif self.help:
            self._help_box("Bust mode", BUST_HELP, border=None)
        return self.screen

    def _record(self) -> None:
        if self.record is None:
            return
        self._frames += 1
        self._save_frame(self.record / f"bust{self.game.seed}_{self._frames:04d}.png")


def run_bust(window: BustWindow) -> int:
    """The interactive loop of bust mode on the display (:class:`NoDisplayError` without one)."""
    from ghostbusters.display.window import open_screen

    pg = window.pg
    window.screen = open_screen(
        window.view.size,
        hint="bust mode is played with the mouse, so it needs one; for a headless hunt use "
             "`ghostbusters run --text` or `ghostbusters play --record DIR --agent greedy`",
    )
    try:
        clock = pg.time.Clock()
        while window.process_events():
            window.draw()
            pg.display.flip()
            clock.tick(30)
    finally:
        pg.display.quit()
    return 0
