"""Exact filtering: the forward algorithm, written once, for a batch of games.

- :class:`ExactFilter` -- the forward algorithm of ``B`` games x ``G`` ghosts at once,
  ``(B, G, n)`` beliefs: the one exact filter. ``exact`` is its batch of one; the many games
  of ``run``, ``compare`` and ``compare --agents`` and the vector env's beliefs are batches
  of many. The compiled
  turn (:func:`ghostbusters.kernels.exact_update`) is a back end of its hunt update, chosen
  once, when the filter is made, and held bit for bit to the numpy path by a test.
- :func:`normalise_batch` -- rows to sum 1; rows with no mass reset (to the evidence's reset
  belief) and are counted.
- :func:`forward_step` -- the forward kernel: rule out cells, then one sparse
  matrix-vector product per row (shared with smoothing).
- :class:`ExactInference` -- the ``exact`` module (a ``(G, n)`` array, one row per ghost).
- :class:`ExactGhostInference` -- the same filter (one game, one ghost) on the student
  interface.

What is ruled out, what a reading says and what a reset is come from the evidence
(:class:`~ghostbusters.evidence.Evidence`, or :class:`~ghostbusters.evidence.HuntTurns` for a
batch); this module multiplies, propagates and normalises.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ghostbusters import kernels
from ghostbusters.board import Board
from ghostbusters.evidence import Evidence, GhostEvidence, HuntTurns, rule_out
from ghostbusters.inference.base import GhostInference, InferenceModule
from ghostbusters.models.ghosts import GhostModel, Transition
from ghostbusters.world import World

#: The reset belief of the given games ((m,) indices into the batch): ``(m, n)``.
Resets = Callable[[np.ndarray], np.ndarray]


def normalise_batch(beliefs: np.ndarray, reset: Resets,
                    skip: np.ndarray | None = None) -> np.ndarray | None:
    """Normalise the rows of ``beliefs`` (``(B, G, n)``) in place; a row with no mass becomes
    its game's reset belief. Rows marked in ``skip`` ((B, G): captured ghosts) stay as they
    are. Returns the resets of each game, ``None`` when there were none."""
    total = beliefs.sum(axis=-1)
    if skip is not None:
        total[skip] = 1.0
    if _all_positive(total):  # the usual case
        beliefs /= total[..., None]
        return None
    dead = ~(total > 0)
    games, ghosts = np.nonzero(dead)
    beliefs[games, ghosts] = reset(games)
    total[dead] = 1.0
    beliefs /= total[..., None]
    counts: np.ndarray = dead.sum(axis=1)
    return counts


def _all_positive(total: np.ndarray) -> bool:
    """Whether every entry of ``total`` is > 0 (a NaN is not). A few entries (one game's
    ghosts) are compared in Python: a numpy reduction's set-up costs more than the test."""
    if total.size > 8:
        return bool(total.min() > 0)
    for t in total.ravel().tolist():
        if not t > 0:
            return False
    return True


def forward_step(table: Transition, padded: np.ndarray, ruled_out: tuple[int, ...]) -> np.ndarray:
    """``B'(j) = sum_i P(j | i) B(i)`` per row of ``(..., n + 1)`` beliefs whose last entry is
    0, after giving the ``ruled_out`` cells probability 0 (in place)."""
    for c in ruled_out:
        padded[..., c] = 0.0
    return table.elapse_padded(padded)


class ExactFilter:
    """The forward algorithm of ``B`` games x ``G`` ghosts, ``(B, G, n)`` beliefs.

    Each ghost is filtered with its model's :class:`Transition` table (a context-dependent
    model, such as ``dispersing``, contributes its one-ghost approximation; tracking that
    exactly is ``exact-joint``'s job). Rows start uniform; :meth:`elapse` gives the cells
    ruled out before the move probability 0, moves the belief and normalises; :meth:`observe`
    multiplies by the likelihoods and normalises. A row with no mass left becomes its game's
    reset belief and counts in ``resets[b]``; a captured ghost's row is 0.

    ``compiled`` (default: whenever the kernels are on and the ghosts share one model) makes
    :meth:`update_hunt` one compiled pass per turn, with the same numbers.
    """

    def __init__(self, world: World, size: int = 1, compiled: bool | None = None) -> None:
        self._build(world.board, world.ghost_models, size, compiled)

    @classmethod
    def of(cls, board: Board, ghost_models: Sequence[GhostModel], size: int = 1,
           compiled: bool | None = None) -> ExactFilter:
        """The filter of ``ghost_models`` on ``board`` (without a world: one ghost's filter)."""
        f = cls.__new__(cls)
        f._build(board, ghost_models, size, compiled)
        return f

    def _build(self, board: Board, ghost_models: Sequence[GhostModel], size: int,
               compiled: bool | None) -> None:
        self.n = n = board.n
        self.size, g = int(size), len(ghost_models)
        # A zero column after the cells lets the predecessor table pad with index n.
        self.padded = np.zeros((self.size, g, n + 1))
        self.beliefs = self.padded[..., :n]
        self.beliefs[:] = 1.0 / n
        self.captured = np.zeros((self.size, g), dtype=bool)
        self._any_captured = False
        self.resets = np.zeros(self.size, dtype=np.int64)
        groups: dict[int, tuple[Transition, list[int]]] = {}
        for k, model in enumerate(ghost_models):
            groups.setdefault(id(model), (model.table(board), []))[1].append(k)
        self.groups = [(table, np.array(rows)) for table, rows in groups.values()]
        if compiled is None:
            compiled = kernels.ENABLED and len(self.groups) == 1
        self.compiled = bool(compiled) and len(self.groups) == 1
        # The compiled turn's cell coordinates (only then: 16 MB on a million cells).
        self._xy = board.xy.astype(np.int64) if self.compiled else board.xy

    def restart(self, rows: np.ndarray) -> None:
        """The uniform prior for the games ``rows``."""
        self.beliefs[rows] = 1.0 / self.n
        self.captured[rows] = False
        self._any_captured = bool(self.captured.any())

    def _captures(self, captured: np.ndarray | None, rows: np.ndarray | None
                  ) -> np.ndarray | None:
        """Zero the rows of newly ``captured`` ghosts (``None``: nobody new); the captured
        mask of ``rows`` (``None``: nobody in them is captured)."""
        if captured is not None:
            if rows is None:
                self.captured |= captured
                self.beliefs[captured] = 0.0
            else:
                self.captured[rows] |= captured
            self._any_captured = True
        if not self._any_captured:
            return None
        return self.captured if rows is None else self.captured[rows]

    def elapse(self, ruled_out_before: np.ndarray | Sequence[Sequence[int]],
               captured: np.ndarray | None, reset: Resets,
               rows: np.ndarray | None = None) -> int:
        """One time step of the games ``rows`` (all when None): the ``ruled_out_before``
        cells ((b, k), ``n`` for none) get probability 0, then every row moves by its ghost's
        table and is normalised. Returns the resets."""
        padded = self.padded if rows is None else self.padded[rows]
        if not padded.shape[0]:  # no game to move (a batch of none, or no row chosen)
            return 0
        seen = self._captures(captured, rows) if captured is not None or self._any_captured \
            else None
        beliefs = self.beliefs if rows is None else padded[..., : self.n]
        if rows is not None and seen is not None:
            beliefs[seen] = 0.0
        rule_out(padded, ruled_out_before, None)
        if len(self.groups) == 1:
            beliefs[:] = self.groups[0][0].elapse_padded(padded)
        else:
            for table, ghost_rows in self.groups:
                beliefs[:, ghost_rows] = table.elapse_padded(padded[:, ghost_rows])
        resets = normalise_batch(beliefs, reset, seen)
        if rows is not None:
            self.padded[rows] = padded
        return 0 if resets is None else self._count(resets, rows)

    def observe(self, likelihoods: np.ndarray, captured: np.ndarray | None, reset: Resets,
                rows: np.ndarray | None = None) -> int:
        """The evidence of the games ``rows`` (indices; all when None): multiply by
        ``likelihoods`` ((b, G, n), a zero row for a captured ghost) and normalise. Returns
        the resets."""
        if not (self.size if rows is None else rows.size):  # no game to observe
            return 0
        seen = self._captures(captured, rows) if captured is not None or self._any_captured \
            else None
        if rows is None:
            beliefs = self.beliefs
            beliefs *= likelihoods
        else:
            beliefs = self.beliefs[rows]
            beliefs *= likelihoods
        resets = normalise_batch(beliefs, reset, seen)
        if rows is not None:
            self.beliefs[rows] = beliefs
        return 0 if resets is None else self._count(resets, rows)

    def _count(self, resets: np.ndarray, rows: np.ndarray | None) -> int:
        """Add the ``resets`` of the games ``rows`` (all when None) to their counts."""
        if rows is None:
            self.resets += resets
        else:
            self.resets[rows] += resets
        return int(resets.sum())

    def update_hunt(self, turns: HuntTurns, fresh: np.ndarray) -> None:
        """One turn of every game of a hunt: games marked ``fresh`` start from the prior and
        observe, the others elapse and observe."""
        if self.compiled:
            code = -1  # the captured ghosts' reading in ``turns``
            table = self.groups[0][0]
            kernels.exact_update(self.padded, turns.pacman, turns.readings, code, fresh,
                                 table.pred, table.pred_probs, turns.sensor.table(turns.board),
                                 self._xy, self.resets)
            self.captured = turns.captured.copy()
            self._any_captured = True  # (the mask is exact; a reader checks it)
            return
        if fresh.all():
            self.restart(np.arange(self.size))
        elif fresh.any():
            moving = np.flatnonzero(~fresh)
            self.elapse(turns.ruled_out_before()[moving], turns.captured[moving],
                        lambda games: turns.reset_rows(moving[games]), moving)
            self.restart(np.flatnonzero(fresh))
        else:
            self.elapse(turns.ruled_out_before(), turns.captured, turns.reset_rows)
        self.observe(turns.likelihoods(), turns.captured, turns.reset_rows)


class ExactInference(InferenceModule):
    """The ``exact`` module: :class:`ExactFilter`'s batch of one, on any evidence."""

    name = "exact"

    def initialize(self, world: World, rng: np.random.Generator) -> None:
        super().initialize(world, rng)
        self.filter = ExactFilter(world, 1, compiled=False)
        # One read-only view of the filter's (G, n) rows, made once (the rows change in place).
        self._shown: np.ndarray = self.filter.beliefs[0].view()
        self._shown.flags.writeable = False

    def observe(self, evidence: Evidence) -> None:
        resets = self.filter.observe(
            evidence.likelihoods()[None], evidence.captured[None] if evidence.any_captured
            else None, lambda games: evidence.uniform()[None])
        if resets:
            self.count_reset(resets)

    def elapse(self, evidence: Evidence) -> None:
        resets = self.filter.elapse(
            (evidence.ruled_out_before,), evidence.captured[None] if evidence.any_captured
            else None, lambda games: evidence.uniform()[None])
        if resets:
            self.count_reset(resets)

    @property
    def beliefs(self) -> np.ndarray:
        return self._shown


class ExactGhostInference(GhostInference):
    """The forward algorithm for one ghost, on the :class:`GhostInference` interface: an
    :class:`ExactFilter` of one game and one ghost."""

    name = "exact"

    def initialize(self, world: World, ghost: int, rng: np.random.Generator) -> None:
        super().initialize(world, ghost, rng)
        self.filter = ExactFilter.of(self.board, (self.ghost_model,), 1, compiled=False)

    def observe(self, evidence: GhostEvidence) -> None:
        self.count_reset(self.filter.observe(evidence.likelihood[None, None], None,
                                             lambda games: evidence.uniform()[None]))

    def elapse(self, evidence: GhostEvidence) -> None:
        self.count_reset(self.filter.elapse((evidence.ruled_out_before,), None,
                                            lambda games: evidence.uniform()[None]))

    @property
    def belief(self) -> np.ndarray:
        belief: np.ndarray = self.filter.beliefs[0, 0].copy()
        return belief
