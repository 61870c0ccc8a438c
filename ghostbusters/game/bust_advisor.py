"""Bust mode's sensing advisor: which cell to probe next, and when to bust (no display).

The map of this module
----------------------
- :class:`BustAdvisor` -- ``suggest(game) -> ("probe" | "bust", cell)`` for a
  :class:`~ghostbusters.game.bust.BustGame`. ``probe="info"`` (the sensing advisor)
  probes where the colour reading is expected to tell the most about the ghosts;
  ``probe="likely"`` (the baseline) probes the most likely ghost cell. Both bust the most
  likely cell once some ghost is there with probability at least ``bust_at``.
  ``suggest_batch(beliefs)`` is the same advice for the rows of a batch of games
  (``compare --bust``); ``suggest`` is its batch of one. ``follow`` is "follow the advice to
  the end" for the rows of a batch (:func:`~ghostbusters.game.bust_batch.play_busts`);
  ``play(game)`` is its batch of one.
- :func:`ghost_here` -- ``P(at least one living ghost on cell c)`` for every cell.
- :func:`probe_information` -- the expected information (nats) of a probe at every cell,
  for a batch of games' beliefs.

What the advisor knows
----------------------
Only what the player sees: ``game.beliefs`` (the module's beliefs, which take in every probe
and every bust, a miss included; busted ghosts' rows are zero), the board, the ghosts' models
and the sensor. A probe lets one time step pass and then reads every living ghost's colour at
the probed cell, so its information is computed on the beliefs pushed one step through each
ghost's model (:meth:`~ghostbusters.models.ghosts.Transition.elapse`), reading the sensor's
own table ``P(colour | distance)``, with nothing ruled out (the ghost may be on the probed
cell).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Literal

import numpy as np

from ghostbusters.board import Board
from ghostbusters.errors import GhostbustersError
from ghostbusters.game.planners import model_groups, predict, reading_entropy
from ghostbusters.models.ghosts import GhostModel
from ghostbusters.models.sensors import Sensor

if TYPE_CHECKING:
    from ghostbusters.game.bust import BustGame

Action = tuple[Literal["probe", "bust"], int]
PROBES = ("info", "likely")
#: Boards up to this many cells cost a probe at every cell; beyond, the most likely ones.
ALL_CELLS_LIMIT = 1024
#: ... this many of them.
CANDIDATES = 512


def advisor_rows(cells: int) -> int:
    """The rows of the advisor's table on a board of ``cells``: a probe at every cell up to
    :data:`ALL_CELLS_LIMIT`, else one game's :data:`CANDIDATES` at a time
    (:func:`ghostbusters.budget.advisor_bytes` sizes it)."""
    return cells if cells <= ALL_CELLS_LIMIT else min(CANDIDATES, cells)


def ghost_here(beliefs: np.ndarray) -> np.ndarray:
    """(..., n) ``1 - prod_g (1 - b_g(c))``: the chance that some ghost is on each cell, for
    beliefs ``(..., G, n)``."""
    hit: np.ndarray = 1.0 - np.prod(1.0 - beliefs, axis=-2)
    return hit


def distances(board: Board, cells: np.ndarray) -> np.ndarray:
    """(k, n) Manhattan distances from each of ``cells`` (the sensor's distance)."""
    return np.stack([board.manhattan(int(c)) for c in cells.tolist()])


def probe_information(by_distance: np.ndarray, entropy: np.ndarray,
                      beliefs: np.ndarray) -> np.ndarray:
    """(B, k) the expected information, summed over the ghosts, of a reading at each of ``k``
    cells, for ``B`` games' beliefs ``(B, G, n)`` at the time of the reading:
    ``sum_g H(colour_g) - sum_x b_g(x) H(colour | d(c, x))``. ``by_distance`` (k, n, R) is
    the sensor's table at each cell's distance to every cell, ``entropy`` (n, k) its
    entropies."""
    reading = beliefs[:, None, :, :] @ by_distance  # (B, k, G, R): P(colour of ghost g)
    with np.errstate(divide="ignore", invalid="ignore"):
        h_reading = -np.where(reading > 0, reading * np.log(reading), 0.0).sum(axis=(2, 3))
    gain: np.ndarray = h_reading - (beliefs @ entropy).sum(axis=1)
    return gain


class BustAdvisor:
    """Suggests the next action in bust mode (see the module docstring).

    Parameters
    ----------
    probe : ``"info"`` (the most informative cell) or ``"likely"`` (the most likely cell).
    bust_at : bust once some ghost is on the most likely cell with at least this probability
        (0.5: of 0.3, 0.5 and 0.7 it scored best on room on the tuning seeds 0-999 of
        :mod:`ghostbusters.experiments.seeds`).
    """

    def __init__(self, probe: str = "info", bust_at: float = 0.5) -> None:
        if probe not in PROBES:
            raise GhostbustersError(f"bust advisor: probe must be one of {', '.join(PROBES)}, "
                                    f"not {probe!r}")
        if not 0 < bust_at <= 1:  # NaN fails too
            raise GhostbustersError(f"bust advisor: bust_at must be in (0, 1], got {bust_at}")
        self.probe = probe
        self.bust_at = float(bust_at)
        self._game: BustGame | None = None

    def _start(self, game: BustGame) -> None:
        self._game = game
        self._tables(game.board, game.ghost_models, game.sensor)

    def _tables(self, board: Board, ghost_models: Sequence[GhostModel], sensor: Sensor) -> None:
        """Tables for a board: the ghosts' motion, the colour table, its entropies and, on a
        board small enough to probe every cell, each cell's table by distance to every cell."""
        self._motion = [(m.table(board), rows) for m, rows in model_groups(ghost_models)]
        self._table = sensor.table(board)
        self._entropy = reading_entropy(self._table)
        self._board = board
        self._every: tuple[np.ndarray, np.ndarray] | None = None
        if advisor_rows(board.n) == board.n:
            dist = distances(board, np.arange(board.n))
            self._every = (self._table[dist], self._entropy[dist].T)

    def suggest(self, game: BustGame) -> Action:
        """``("bust", cell)`` when some ghost is likely enough there, else ``("probe", cell)``."""
        if game.over:
            raise GhostbustersError("the game is over: nothing to suggest")
        if game is not self._game:
            self._start(game)
        bust, cells = self.suggest_batch(game.beliefs[None])
        return ("bust" if bust[0] else "probe"), int(cells[0])

    def start_batch(self, board: Board, ghost_models: Sequence[GhostModel],
                    sensor: Sensor) -> None:
        """Advise games on ``board`` with these ghosts and sensor (:meth:`suggest_batch`)."""
        self._game = None
        self._tables(board, ghost_models, sensor)

    def suggest_batch(self, beliefs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For ``B`` games' beliefs ``(B, G, n)`` (none over): whether each busts, and the cell
        it busts or probes; game ``b``'s advice is :meth:`suggest` of game ``b`` alone."""
        here = ghost_here(beliefs)
        best = np.argmax(here, axis=1)
        bust = here[np.arange(best.size), best] >= self.bust_at
        cells = best.copy()
        if self.probe == "likely" or bust.all():
            return bust, cells
        probing = np.flatnonzero(~bust)
        ahead = np.ascontiguousarray(  # a probe lets one time step pass first
            predict(self._motion, beliefs[probing].swapaxes(0, 1), 1)[1].swapaxes(0, 1))
        if self._every is not None:  # every cell a candidate, the same tables for every game
            by_distance, entropy = self._every
            gain = probe_information(by_distance, entropy, ahead)
            cells[probing] = np.argmax(gain, axis=1)
            return bust, cells
        for i, b in enumerate(probing.tolist()):  # the most likely cells, game by game
            candidates = np.argsort(-ghost_here(ahead[i]), kind="stable")[:CANDIDATES]
            dist = distances(self._board, candidates)
            gain = probe_information(self._table[dist], self._entropy[dist].T, ahead[i][None])
            cells[b] = candidates[int(np.argmax(gain[0]))]
        return bust, cells

    def follow(self, rows: np.ndarray, beliefs: Callable[[np.ndarray], np.ndarray],
               probe: Callable[[np.ndarray, np.ndarray], object],
               bust: Callable[[np.ndarray, np.ndarray], object],
               won: Callable[[np.ndarray], np.ndarray], max_actions: int,
               seconds: np.ndarray | None = None) -> None:
        """The games ``rows`` of a batch follow the advice until each is won or has taken
        ``max_actions`` actions (probes and busts). Each action step asks ``beliefs(active)``
        ((m, G, n), the tables started for their board), then ``probe(rows, cells)`` for the
        rows that probe and ``bust(rows, cells)`` for those that bust; ``won(rows)`` says which
        are over. ``seconds`` (by row) adds each row's share of each step's time."""
        active = rows
        for _ in range(max_actions):
            active = active[~won(active)]
            if not active.size:
                break
            start = time.perf_counter()
            busting, cells = self.suggest_batch(beliefs(active))
            if not busting.all():  # a probe: a time step, then the readings
                probe(active[~busting], cells[~busting])
            if busting.any():
                bust(active[busting], cells[busting])
            if seconds is not None:
                seconds[active] += (time.perf_counter() - start) / active.size

    def play(self, game: BustGame, max_actions: int = 2000) -> bool:
        """Follow the advice until every ghost is busted (True) or ``max_actions`` run out:
        :meth:`follow` on the batch of one."""
        if game is not self._game:
            self._start(game)
        self.follow(np.zeros(1, dtype=np.int64), lambda rows: game.beliefs[None],
                    lambda rows, cells: game.probe(int(cells[0])),
                    lambda rows, cells: game.bust(int(cells[0])),
                    lambda rows: np.array([game.over]), max_actions)
        return game.over
