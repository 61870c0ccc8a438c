"""Bust mode's sensing advisor: which cell to probe next, and when to bust (no display).

The map of this module
----------------------
- :class:`BustAdvisor` -- ``suggest(game) -> ("probe" | "bust", cell)`` for a
  :class:`~ghostbusters.game.bust.BustGame`. ``probe="info"`` (the sensing advisor)
  probes where the colour reading is expected to tell the most about the ghosts;
  ``probe="likely"`` (the baseline) probes the most likely ghost cell. Both bust the most
  likely cell once some ghost is there with probability at least ``bust_at``.
- :func:`ghost_here` -- ``P(at least one living ghost on cell c)`` for every cell.
- :func:`probe_information` -- the expected information (nats) of a probe at every cell.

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

from typing import TYPE_CHECKING, Literal

import numpy as np

from ghostbusters.board import Board
from ghostbusters.errors import GhostbustersError
from ghostbusters.game.planners import model_groups, predict, reading_entropy

if TYPE_CHECKING:
    from ghostbusters.game.bust import BustGame

Action = tuple[Literal["probe", "bust"], int]
PROBES = ("info", "likely")
#: Boards up to this many cells cost a probe at every cell; beyond, the most likely ones.
ALL_CELLS_LIMIT = 1024
#: ... this many of them.
CANDIDATES = 512


def ghost_here(beliefs: np.ndarray) -> np.ndarray:
    """(n,) ``1 - prod_g (1 - b_g(c))``: the chance that some ghost is on each cell."""
    hit: np.ndarray = 1.0 - np.prod(1.0 - beliefs, axis=0)
    return hit


def distances(board: Board, cells: np.ndarray) -> np.ndarray:
    """(k, n) Manhattan distances from each of ``cells`` (the sensor's distance)."""
    return np.stack([board.manhattan(int(c)) for c in cells.tolist()])


def probe_information(sensor_table: np.ndarray, entropy_by_distance: np.ndarray,
                      dist: np.ndarray, beliefs: np.ndarray) -> np.ndarray:
    """(k,) the expected information, summed over the ghosts, of a reading at each of the
    ``k`` cells whose distance rows are ``dist`` (k, n), for beliefs ``(G, n)`` at the time of
    the reading: ``sum_g H(colour_g) - sum_x b_g(x) H(colour | d(c, x))``."""
    reading = beliefs[None, :, :] @ sensor_table[dist]  # (k, G, R): P(colour of ghost g)
    with np.errstate(divide="ignore", invalid="ignore"):
        h_reading = -np.where(reading > 0, reading * np.log(reading), 0.0).sum(axis=(1, 2))
    gain: np.ndarray = h_reading - (beliefs @ entropy_by_distance[dist].T).sum(axis=0)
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
        """Tables for a new game: the ghosts' motion, the colour table, its entropies."""
        self._game = game
        self._motion = [(m.table(game.board), rows) for m, rows in model_groups(game.ghost_models)]
        self._table = game.sensor.table(game.board)
        self._entropy = reading_entropy(self._table)

    def suggest(self, game: BustGame) -> Action:
        """``("bust", cell)`` when some ghost is likely enough there, else ``("probe", cell)``."""
        if game.over:
            raise GhostbustersError("the game is over: nothing to suggest")
        if game is not self._game:
            self._start(game)
        beliefs = game.beliefs
        here = ghost_here(beliefs)
        best = int(np.argmax(here))
        if here[best] >= self.bust_at:
            return "bust", best
        if self.probe == "likely":
            return "probe", best
        ahead = predict(self._motion, beliefs, 1)[1]  # a probe lets one time step pass first
        n = game.board.n
        cells = (np.arange(n) if n <= ALL_CELLS_LIMIT
                 else np.argsort(-ghost_here(ahead), kind="stable")[:CANDIDATES])
        gain = probe_information(self._table, self._entropy, distances(game.board, cells), ahead)
        return "probe", int(cells[int(np.argmax(gain))])

    def play(self, game: BustGame, max_actions: int = 2000) -> bool:
        """Follow the advice until every ghost is busted (True) or ``max_actions`` run out."""
        for _ in range(max_actions):
            if game.over:
                return True
            action, cell = self.suggest(game)
            if action == "bust":
                game.bust(cell)
            else:
                game.probe(cell)
        return game.over
