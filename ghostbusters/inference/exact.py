"""Exact filtering: the forward algorithm, one belief vector per ghost, all ghosts at once.

- :func:`uniform` -- the prior: uniform over the ghosts' state space.
- :func:`normalise` -- rows to sum 1; rows with no mass reset to uniform (and are counted).
- :func:`elapse_step` -- the passage of time: one sparse matrix-vector product per row.
- :class:`ExactInference` -- the ``exact`` module (a ``(G, n)`` array, one row per ghost).
- :class:`ExactGhostInference` -- the same filter for one ghost, on the student interface.

The filter conditions on everything the game tells Pacman: a living ghost was not on Pacman's
new cell before it moved (it would have been captured by his move) nor after (likewise by its
own), so both steps give that cell zero probability.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ghostbusters.board import Board
from ghostbusters.inference.base import GhostInference, InferenceModule, Observation
from ghostbusters.models.ghosts import GhostModel, Transition
from ghostbusters.models.sensors import Sensor


def uniform(board: Board, rows: int) -> np.ndarray:
    """(rows, n) uniform beliefs."""
    return np.full((rows, board.n), 1.0 / board.n)


def normalise(beliefs: np.ndarray, avoid: int | None = None, skip: np.ndarray | None = None) -> int:
    """Normalise the rows of ``beliefs`` (``(G, n)``) in place; rows with no mass become uniform.

    The uniform reset leaves out cell ``avoid`` (Pacman's cell, where no living ghost is);
    rows marked in ``skip`` (captured ghosts) stay as they are. Returns the number of resets.
    """
    total = beliefs.sum(axis=1)
    if skip is not None:
        total[skip] = 1.0
    if total.min() > 0:  # the usual case; NaN compares False and takes the slow path
        beliefs /= total[:, None]
        return 0
    dead = ~(total > 0)
    if dead.any():
        n = beliefs.shape[1]
        reset = np.ones(n)
        if avoid is not None and n > 1:
            reset[avoid] = 0.0
        beliefs[dead] = reset / reset.sum()
        total[dead] = 1.0
    beliefs /= total[:, None]
    return int(dead.sum())


def elapse_step(table: Transition, beliefs: np.ndarray, pacman: int | None) -> np.ndarray:
    """``B'(j) = sum_i P(j | i) B(i)`` per row, after ruling out Pacman's cell before the move."""
    if pacman is not None:
        beliefs = beliefs.copy()
        beliefs[..., pacman] = 0.0
    return table.elapse(beliefs)


class ExactInference(InferenceModule):
    """The forward algorithm for each ghost, vectorised over ghosts.

    Ghosts are filtered independently with their model's :class:`Transition` table (a
    context-dependent model, such as ``dispersing``, contributes its one-ghost approximation;
    tracking that exactly is ``exact-joint``'s job).
    """

    name = "exact"

    def initialize(
        self,
        board: Board,
        ghost_models: Sequence[GhostModel],
        sensor: Sensor,
        rng: np.random.Generator,
    ) -> None:
        super().initialize(board, ghost_models, sensor, rng)
        # A zero column after the cells lets the predecessor table pad with index n.
        self._padded = np.zeros((len(ghost_models), board.n + 1))
        self._beliefs = self._padded[:, : board.n]
        self._beliefs[:] = 1.0 / board.n
        self.captured = np.zeros(len(ghost_models), dtype=bool)
        self._any_captured = False
        groups: dict[int, tuple[Transition, list[int]]] = {}
        for g, model in enumerate(ghost_models):
            groups.setdefault(id(model), (model.table(board), []))[1].append(g)
        self._groups = [(table, np.array(rows)) for table, rows in groups.values()]

    def _sync_captures(self, observation: Observation) -> np.ndarray:
        """Zero the rows of newly captured ghosts; the readings, with 0 for captured ghosts."""
        readings = observation.reading_array
        if self._any_captured or None in observation.readings:
            captured = readings < 0
            self._beliefs[captured & ~self.captured] = 0.0
            self.captured = captured | self.captured
            self._any_captured = True
            return np.maximum(readings, 0)
        return readings

    def observe(self, observation: Observation) -> None:
        readings = self._sync_captures(observation)
        self._beliefs *= self.sensor.likelihoods(self.board, readings, observation.pacman)
        self.resets += normalise(
            self._beliefs, observation.pacman, self.captured if self._any_captured else None
        )

    def elapse(self, observation: Observation) -> None:
        self._sync_captures(observation)
        # Ruled out before the move: a ghost on Pacman's new cell would have been captured.
        self._beliefs[:, observation.pacman] = 0.0
        if len(self._groups) == 1:
            self._beliefs[:] = self._groups[0][0].elapse_padded(self._padded)
        else:
            for table, rows in self._groups:
                self._beliefs[rows] = table.elapse_padded(self._padded[rows])
        self.resets += normalise(
            self._beliefs, observation.pacman, self.captured if self._any_captured else None
        )

    @property
    def beliefs(self) -> np.ndarray:
        view = self._beliefs.view()
        view.flags.writeable = False
        return view


class ExactGhostInference(GhostInference):
    """The forward algorithm for one ghost, on the :class:`GhostInference` interface."""

    name = "exact"

    def initialize(
        self, board: Board, ghost_model: GhostModel, sensor: Sensor, rng: np.random.Generator
    ) -> None:
        super().initialize(board, ghost_model, sensor, rng)
        self._belief = uniform(board, 1)
        self._table = ghost_model.table(board)

    def observe(self, reading: int, pacman: int) -> None:
        self._belief *= self.sensor.likelihood(self.board, reading, pacman)
        self.resets += normalise(self._belief, pacman)

    def elapse(self, pacman: int) -> None:
        self._belief = elapse_step(self._table, self._belief, pacman)
        self.resets += normalise(self._belief, pacman)

    @property
    def belief(self) -> np.ndarray:
        return self._belief[0].copy()
