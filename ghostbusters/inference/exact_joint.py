"""Exact filtering over the ghosts' joint state: the ground truth for the joint particle filter.

The map of this module
----------------------
- :data:`MAX_STATES` -- the largest joint state space accepted: 2,000,000 states (``n^G``).
- :func:`joint_move_probs` -- ``P(move_g | joint state)`` for every joint state of the living
  ghosts, from each model's ``move_probs`` (context included), built once per board.
- :class:`ExactJointInference` -- the ``exact-joint`` module: a belief over ``n^L`` joint
  states of the ``L`` living ghosts; ``beliefs`` are the per-ghost marginals ``(G, n)``.

One step, as the game plays it
------------------------------
Ghosts move independently *given the previous joint state*, so the joint transition is a sum
over the ``5^L`` move combinations of products of per-ghost move probabilities; each term is
scattered to its successor state with ``np.bincount`` (the predecessor form is a scatter
here, as successors of distinct states collide). Each living ghost's coordinate runs over
``0..n``, where ``n`` means "captured since the last reading" (so ``(n + 1)^L`` numbers are
stored; the limit is stated on ``n^G``). A ghost on Pacman's new cell is captured by his move
(it goes to ``n`` and leaves the others' context: those states' probabilities are computed
afresh); a ghost that lands on Pacman is captured.

Elapse reads no readings: the capture that a ``None`` reading reports is conditioned on by
``observe`` (which selects coordinate ``n`` for that ghost and drops its axis, and excludes it
for the others), as the other filters and the grader's elapse-only cases expect. Between an
elapse and the next reading each ghost's row of :attr:`beliefs` is its prediction given that
it is still on the board. (Taking captures in at elapse, as this module once did, zeroed a
ghost's row in elapse-only feeds and conditioned the others on its capture.) A capture that
no state foresaw (a reading of ``None`` with no move in between, or a bust) sums that ghost
out. Impossible evidence resets to uniform over the states with no ghost on Pacman's cell,
counted in ``resets``.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from ghostbusters.board import Board
from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import Evidence
from ghostbusters.inference.base import InferenceModule
from ghostbusters.models.ghosts import GhostModel
from ghostbusters.world import World

#: The largest number of joint states (``n^G``) that ``exact-joint`` accepts.
MAX_STATES = 2_000_000
_CHUNK = 1 << 17


def _context(coords: np.ndarray, living: Sequence[int], g: int, num_ghosts: int) -> np.ndarray:
    """(m, G - 1) the other ghosts' cells for ghost ``g``, ``-1`` for captured ones."""
    others = np.full((coords.shape[0], num_ghosts - 1), -1, dtype=np.int64)
    for j, k in enumerate(living):
        if k != g:
            others[:, k if k < g else k - 1] = coords[:, j]
    return others


def joint_move_probs(board: Board, models: Sequence[GhostModel], living: Sequence[int],
                     pacman: int | None = None) -> np.ndarray:
    """(n^L, L, 5) ``P(move | joint state)`` for each living ghost, for every joint state.

    States are C-ordered over the living ghosts' cells. Cached per board (keyed by the
    models and the living set) for the context-dependent case; ``pacman`` is passed to the
    models but, as in the game, only the ghosts' own cells set the context.
    """
    n, big_l = board.n, len(living)
    key = ("exact-joint-moves", tuple(m.table_key("") for m in models), tuple(living))

    def make() -> np.ndarray:
        size = n**big_l
        out = np.empty((size, big_l, 5))
        for start in range(0, size, _CHUNK):
            idx = np.arange(start, min(size, start + _CHUNK))
            coords = np.stack(np.unravel_index(idx, (n,) * big_l), axis=1)
            for j, g in enumerate(living):
                out[idx, j] = _move_probs(board, models, living, g, coords, j, pacman)
        return out

    return board.tables.get(key, make)


def _move_probs(board: Board, models: Sequence[GhostModel], living: Sequence[int], g: int,
                coords: np.ndarray, j: int, pacman: int | None,
                cells: np.ndarray | None = None) -> np.ndarray:
    """(m, 5) ghost ``g``'s move probabilities in the states ``coords`` (``-1`` = captured,
    then ``cells`` gives a valid cell to compute with)."""
    model = models[g]
    cells = coords[:, j] if cells is None else cells
    if not model.uses_context:
        probs: np.ndarray = model.table(board).probs[cells]
        return probs
    return model.move_probs(board, cells, pacman, _context(coords, living, g, len(models)))


class ExactJointInference(InferenceModule):
    """The forward algorithm over the product of the living ghosts' cells.

    Exact for every ghost model, context-dependent ones (``dispersing``) included, as long as
    the context is the other ghosts' cells (a model that also reads Pacman's cell would need
    its table rebuilt for every cell of his). Refuses
    (:class:`GhostbustersError`) boards where ``n^G`` exceeds :data:`MAX_STATES` (2,000,000).
    """

    name = "exact-joint"

    def initialize(self, world: World, rng: np.random.Generator) -> None:
        board, ghost_models = world.board, world.ghost_models
        states = board.n ** len(ghost_models)
        if states > MAX_STATES:
            raise GhostbustersError(
                f"exact-joint: {board.n} cells ^ {len(ghost_models)} ghosts = {states:,} joint "
                f"states, more than the limit of {MAX_STATES:,}; use a smaller board, fewer "
                "ghosts (--num-ghosts) or the joint particle filter (--inference joint)"
            )
        super().initialize(world, rng)
        self.living = list(range(len(ghost_models)))
        one = np.ones(board.n + 1)
        one[-1] = 0.0
        self._set_product(one)
        self._beliefs: np.ndarray | None = None

    # -- steps ---------------------------------------------------------------------------
    def _shape(self) -> tuple[int, ...]:
        return (self.board.n + 1,) * len(self.living)

    def _set_product(self, one: np.ndarray) -> None:
        """The joint belief: the product of ``one`` (``(n + 1,)``) over the living ghosts."""
        joint = np.ones(())
        for _ in self.living:
            joint = np.multiply.outer(joint, one)
        self.joint = np.ascontiguousarray(joint / joint.sum()).ravel()

    def _uniform(self, evidence: Evidence) -> None:
        """Uniform over the joint states with no living ghost on a ruled-out cell (a reset)."""
        one = np.zeros(self.board.n + 1)
        one[:-1] = evidence.uniform()
        self._set_product(one)
        self.count_reset()

    def elapse(self, evidence: Evidence) -> None:
        """Move every living ghost; captures wait in the ``n`` coordinate for :meth:`observe`.

        The readings are not read here: the reading that reports a capture is conditioned on
        in :meth:`observe` (as every other filter does), so elapse-only calls keep predicting.
        """
        self._beliefs = None
        living = self.living
        if not living:
            return
        # Pacman's cell catches ghosts during the move (-1: no Pacman, nobody is caught).
        board, n = self.board, self.board.n
        c = -1 if evidence.pacman is None else evidence.pacman
        big_l = len(living)
        support = np.flatnonzero(self.joint > 0)
        mass = self.joint[support]
        coords = np.stack(np.unravel_index(support, self._shape()), axis=1)  # (k, L), n = caught
        # Out of play for this move: caught since the last reading, or by Pacman's move.
        gone = (coords == n) | (coords == c)
        cells = np.minimum(coords, n - 1)  # a valid index for the gone ones (overwritten)
        probs = np.empty((support.size, big_l, 5))
        clean = np.flatnonzero(~gone.any(axis=1))
        if clean.size:
            flat = np.ravel_multi_index(tuple(coords[clean].T), (n,) * big_l)
            probs[clean] = joint_move_probs(board, self.ghost_models, living)[flat]
        dirty = np.flatnonzero(gone.any(axis=1))
        if dirty.size:
            # The gone ghosts leave the others' context: these states' moves computed afresh.
            ctx = np.where(gone[dirty], -1, coords[dirty])
            for j, g in enumerate(living):
                probs[dirty, j] = _move_probs(board, self.ghost_models, living, g, ctx, j, c,
                                              cells[dirty, j])
        stay = np.zeros(5)
        stay[0] = 1.0
        probs[gone] = stay
        # Successor coordinate per ghost and move, in 0..n where n means "captured".
        nbrs = board.neighbours[cells]
        succ = np.where(nbrs >= 0, nbrs, cells[..., None])  # (k, L, 5)
        succ = np.where((succ == c) | gone[..., None], n, succ)
        strides = (n + 1) ** np.arange(big_l - 1, -1, -1)
        out = np.zeros((n + 1) ** big_l)
        # All but the last ghost's moves in a loop; the last ghost's five at once.
        for head in itertools.product(range(5), repeat=big_l - 1):
            w = mass.copy()
            dest = np.zeros(support.size, dtype=np.int64)
            for j, k in enumerate(head):
                w *= probs[:, j, k]
                dest += succ[:, j, k] * strides[j]
            w_last = w[:, None] * probs[:, -1, :]
            dest_last = dest[:, None] + succ[:, -1, :] * strides[-1]
            keep = w_last > 0
            out += np.bincount(dest_last[keep], weights=w_last[keep], minlength=out.size)
        self.joint = out / out.sum()

    def observe(self, evidence: Evidence) -> None:
        self._beliefs = None
        if not self.living:
            return
        n = self.board.n
        joint = self.joint.reshape(self._shape())
        keep: list[int] = []
        for j, g in enumerate(self.living):
            view = [1] * len(self.living)
            view[j] = n + 1
            if evidence.captured[g]:
                factor = np.zeros(n + 1)
                factor[n] = 1.0
                # A capture no state foresaw (no move since the last reading, or a bust):
                # that ghost is summed out instead (the factor 1 everywhere).
                if not np.moveaxis(joint, j, 0)[n].any():
                    factor[:] = 1.0
            else:
                factor = np.zeros(n + 1)
                factor[:n] = evidence.likelihood(g)
                keep.append(j)
            joint = joint * factor.reshape(view)
        gone = tuple(j for j in range(len(self.living)) if j not in keep)
        if gone:
            joint = joint.sum(axis=gone)
            self.living = [self.living[j] for j in keep]
        self.joint = np.ascontiguousarray(joint).ravel()
        if not self.living:
            self.joint = np.ones(1)
            return
        total = self.joint.sum()
        if total > 0:
            self.joint /= total
        else:
            self._uniform(evidence)

    # -- reading -------------------------------------------------------------------------
    @property
    def beliefs(self) -> np.ndarray:
        """(G, n) the per-ghost marginals of the joint belief (zero rows once captured).

        A ghost's row is conditioned on its being on the board: between an elapse and the
        reading that follows, a capture not yet reported is left out of its row.
        """
        if self._beliefs is None:
            n = self.board.n
            out = np.zeros((self.num_ghosts, n))
            if self.living:
                joint = self.joint.reshape(self._shape())
                axes = tuple(range(len(self.living)))
                for j, g in enumerate(self.living):
                    row = joint.sum(axis=tuple(a for a in axes if a != j))[:n]
                    total = row.sum()
                    out[g] = row / total if total > 0 else row
            out.flags.writeable = False
            self._beliefs = out
        return self._beliefs

    @property
    def joint_belief(self) -> np.ndarray:
        """The joint belief over the living ghosts' cells, shape ``(n,) * L`` (C order),
        given that none of them has been captured since the last reading."""
        cells = self.joint.reshape(self._shape())[(slice(0, self.board.n),) * len(self.living)]
        total = cells.sum()
        return cells / total if total > 0 else cells
