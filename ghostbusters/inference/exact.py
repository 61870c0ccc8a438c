"""Exact filtering: the forward algorithm, one belief vector per ghost, all ghosts at once.

- :func:`uniform` -- the prior: uniform over the ghosts' state space.
- :func:`normalise` -- rows to sum 1; rows with no mass reset (to the evidence's reset
  belief) and are counted.
- :func:`forward_step` -- the forward kernel: rule out cells, then one sparse
  matrix-vector product per row (shared with smoothing).
- :class:`ExactInference` -- the ``exact`` module (a ``(G, n)`` array, one row per ghost).
- :class:`ExactGhostInference` -- the same filter for one ghost, on the student interface.

What is ruled out and what a reading says come from the
:class:`~ghostbusters.evidence.Evidence`; this module multiplies, propagates and normalises.
"""

from __future__ import annotations

import numpy as np

from ghostbusters.evidence import Evidence, GhostEvidence
from ghostbusters.inference.base import GhostInference, InferenceModule
from ghostbusters.models.ghosts import Transition
from ghostbusters.world import World


def uniform(n: int, rows: int) -> np.ndarray:
    """(rows, n) uniform beliefs."""
    return np.full((rows, n), 1.0 / n)


def normalise(beliefs: np.ndarray, evidence: Evidence | GhostEvidence,
              skip: np.ndarray | None = None) -> int:
    """Normalise the rows of ``beliefs`` (``(G, n)``) in place; rows with no mass become
    ``evidence.uniform()``. Rows marked in ``skip`` (captured ghosts) stay as they are.
    Returns the number of resets."""
    total = beliefs.sum(axis=1)
    if skip is not None:
        total[skip] = 1.0
    if total.min() > 0:  # the usual case; NaN compares False and takes the slow path
        beliefs /= total[:, None]
        return 0
    dead = ~(total > 0)
    if dead.any():
        beliefs[dead] = evidence.uniform()
        total[dead] = 1.0
    beliefs /= total[:, None]
    return int(dead.sum())


def forward_step(table: Transition, padded: np.ndarray, ruled_out: tuple[int, ...]) -> np.ndarray:
    """``B'(j) = sum_i P(j | i) B(i)`` per row of ``(..., n + 1)`` beliefs whose last entry is
    0, after giving the ``ruled_out`` cells probability 0 (in place)."""
    for c in ruled_out:
        padded[..., c] = 0.0
    return table.elapse_padded(padded)


class ExactInference(InferenceModule):
    """The forward algorithm for each ghost, vectorised over ghosts.

    Ghosts are filtered independently with their model's :class:`Transition` table (a
    context-dependent model, such as ``dispersing``, contributes its one-ghost approximation;
    tracking that exactly is ``exact-joint``'s job).
    """

    name = "exact"

    def initialize(self, world: World, rng: np.random.Generator) -> None:
        super().initialize(world, rng)
        board, g = world.board, world.num_ghosts
        # A zero column after the cells lets the predecessor table pad with index n.
        self._padded = np.zeros((g, board.n + 1))
        self._beliefs = self._padded[:, : board.n]
        self._beliefs[:] = 1.0 / board.n
        self.captured = np.zeros(g, dtype=bool)
        self._any_captured = False
        groups: dict[int, tuple[Transition, list[int]]] = {}
        for k, model in enumerate(world.ghost_models):
            groups.setdefault(id(model), (model.table(board), []))[1].append(k)
        self._groups = [(table, np.array(rows)) for table, rows in groups.values()]

    def _sync_captures(self, evidence: Evidence) -> np.ndarray | None:
        """Zero the rows of newly captured ghosts; the captured mask (``None``: nobody)."""
        if not (evidence.any_captured or self._any_captured):
            return None
        self._beliefs[evidence.captured & ~self.captured] = 0.0
        self.captured = evidence.captured | self.captured
        self._any_captured = True
        return self.captured

    def observe(self, evidence: Evidence) -> None:
        captured = self._sync_captures(evidence)
        self._beliefs *= evidence.likelihoods()
        self.resets += normalise(self._beliefs, evidence, captured)

    def elapse(self, evidence: Evidence) -> None:
        captured = self._sync_captures(evidence)
        if len(self._groups) == 1:
            self._beliefs[:] = forward_step(self._groups[0][0], self._padded,
                                            evidence.ruled_out_before)
        else:
            for c in evidence.ruled_out_before:
                self._beliefs[:, c] = 0.0
            for table, rows in self._groups:
                self._beliefs[rows] = table.elapse_padded(self._padded[rows])
        self.resets += normalise(self._beliefs, evidence, captured)

    @property
    def beliefs(self) -> np.ndarray:
        view = self._beliefs.view()
        view.flags.writeable = False
        return view


class ExactGhostInference(GhostInference):
    """The forward algorithm for one ghost, on the :class:`GhostInference` interface."""

    name = "exact"

    def initialize(self, world: World, ghost: int, rng: np.random.Generator) -> None:
        super().initialize(world, ghost, rng)
        self._padded = np.zeros((1, self.board.n + 1))
        self._padded[0, : self.board.n] = 1.0 / self.board.n
        self._table = self.ghost_model.table(self.board)

    def observe(self, evidence: GhostEvidence) -> None:
        belief = self._padded[:, : self.board.n]
        belief *= evidence.likelihood
        self.resets += normalise(belief, evidence)

    def elapse(self, evidence: GhostEvidence) -> None:
        belief = self._padded[:, : self.board.n]
        belief[:] = forward_step(self._table, self._padded, evidence.ruled_out_before)
        self.resets += normalise(belief, evidence)

    @property
    def belief(self) -> np.ndarray:
        return self._padded[0, : self.board.n].copy()
