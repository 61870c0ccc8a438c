"""The joint particle filter (the lecture's DBN particle filter): one particle = every ghost.

The map of this module
----------------------
- :data:`CAPTURED` -- the captured state of a ghost in a particle (``-1``).
- :class:`JointParticleFilter` -- the ``joint`` module: ``particles`` is ``(N, G)``, one
  complete assignment of the ghosts' cells per row, with log weights ``(N,)``: the joint
  layout of :class:`~ghostbusters.inference.proposals.ParticleLayout` (one block: every
  particle), moved by its proposal; its options are a
  :class:`~ghostbusters.inference.options.ParticleOptions`.

One turn, exactly as the game plays it
--------------------------------------
Elapse: in every particle, a ghost on Pacman's cell (``evidence.pacman``) is captured by his
move (and leaves the others' context); every other ghost draws its move from
``model.move_probs`` given the whole previous particle (so ``dispersing`` ghosts see each
other), all particles at once; a ghost that lands on Pacman is captured. Observe: a
particle's weight is multiplied by the product over ghosts of ``P(evidence | its cell)``
(:meth:`~ghostbusters.evidence.Evidence.likelihood_at`), where a ghost the evidence reports
captured has likelihood 1 for the captured state and 0 otherwise, and a living ghost has
likelihood 0 for it. Once a ghost is reported captured it stays pinned to the captured state
in every particle. Without Pacman (bust mode) nobody is caught by a move.

When every particle has weight 0 because of a capture no particle foresaw, the capture is
pinned anyway (counted in ``stats()["pins"]``); when the readings themselves are impossible
the particles are drawn afresh from the uniform prior and ``resets`` counts it.

Proposals
---------
The steps are composed by the proposal (:mod:`ghostbusters.inference.proposals`).
``bootstrap`` (the default) is the turn above: move by the model, weight by the product of
the ghosts' likelihoods. With several ghosts that product is sharp and few particles
survive it. ``optimal`` is the fully adapted filter: given a particle the ghosts move
independently, so the adapted proposal factorises over ghosts. Elapse only computes each
ghost's five move probabilities ``P(k | particle)`` and successors (the move is *deferred*);
observe weights each particle by ``prod_g sum_k P(k | particle) L_g(succ_k)``, resamples, then
draws each ghost's successor in proportion to ``P(k | particle) L_g(succ_k)``. While a move is
deferred (after elapse, before the reading) :attr:`beliefs` is the exact prediction of the
particles; a second elapse first makes the deferred move by the model, and an observe with
no move pending is the bootstrap reweighting, except the very first, which draws each
ghost's column from its exact posterior (the ghosts are independent under the prior).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ghostbusters.board import Board
from ghostbusters.evidence import Evidence
from ghostbusters.inference.base import InferenceModule, ParticleSet
from ghostbusters.inference.options import DEFAULT_INIT, ParticleOptions
from ghostbusters.inference.particle import (
    MoveTable,
    initial_cells,
    move_table,
    random_cells,
    sample_successors,
)
from ghostbusters.inference.proposals import DEFAULT_PROPOSAL, ParticleLayout
from ghostbusters.inference.resampling import DEFAULT_SCHEME, log_of_weights, normalise_log_weights
from ghostbusters.models.ghosts import GhostModel, draw_from_cdf, sample_moves
from ghostbusters.world import World

CAPTURED = -1

#: The joint layout's one block: every particle.
ALL = (0,)


@dataclass(frozen=True, eq=False)
class _Deferred:
    """A move computed at elapse and made at the next reading (the ``optimal`` proposal).

    Attributes
    ----------
    before : (N, G) the particles before the move, ghosts caught by Pacman's move captured.
    probs, succ : per moving ghost, (N, 5) ``P(k | particle)`` and the successor of each move
        (``CAPTURED`` where the ghost lands on Pacman, or for a ghost already caught).
    """

    before: np.ndarray
    probs: dict[int, np.ndarray]
    succ: dict[int, np.ndarray]


def padded_moves(board: Board, model: GhostModel) -> tuple[np.ndarray, np.ndarray]:
    """``(n + 1, 5)`` move probabilities and int32 successors of ``model``'s cell-only table,
    plus a last row for the captured state (Stop, to ``CAPTURED``), so that a column of
    particles indexes it directly (``CAPTURED`` = -1 is the last row). Built once per board.
    """
    def make() -> tuple[np.ndarray, np.ndarray]:
        t = model.table(board)
        probs = np.vstack([t.probs, [[1.0, 0.0, 0.0, 0.0, 0.0]]])
        succ = np.vstack([t.succ, np.full((1, 5), CAPTURED)]).astype(np.int32)
        return probs, succ

    return board.tables.get(model.table_key("joint-moves"), make)


class JointParticleFilter(ParticleLayout, InferenceModule):
    """Particles over the ghosts' joint state, ``(N, G)`` cells (``-1`` = captured).

    Parameters
    ----------
    particles : N, the number of joint particles (default 1,000: one particle now has to
        cover every ghost at once, and 300 lose track of four ghosts now and then).
    resampling : ``systematic`` (default), ``stratified``, ``multinomial`` or ``residual``.
    ess : resample only when the effective sample size falls below ``ess * N``; ``None``
        resamples after every reading.
    init : ``stratified`` (default: each ghost's column an unbiased stratified draw over the
        cells, :func:`~ghostbusters.inference.particle.stratified_cells`), ``uniform`` (each
        column spread evenly over the cells) or ``random`` (independent uniform draws); the
        columns are drawn and shuffled independently.
    proposal : ``bootstrap`` (move by the model, weight by the sensor) or ``optimal`` (the
        fully adapted proposal, see the module docstring).

    All of them are checked once, into :attr:`options`.
    """

    name = "joint"
    positional = "particles"

    def __init__(self, particles: int = 1000, resampling: str = DEFAULT_SCHEME,
                 ess: float | None = None, init: str = DEFAULT_INIT,
                 proposal: str = DEFAULT_PROPOSAL) -> None:
        super().__init__(ParticleOptions(particles, resampling, ess, init, proposal))
        self.pins = 0

    def initialize(self, world: World, rng: np.random.Generator) -> None:
        super().initialize(world, rng)
        board, ghost_models = world.board, world.ghost_models
        self.captured = np.zeros(len(ghost_models), dtype=bool)
        self.particles = self._prior(np.arange(len(ghost_models)), None)
        self.log_weights = np.zeros(self.num_particles)
        self.pins = 0
        self._tables: list[MoveTable] = [move_table(board, m) for m in ghost_models]
        self.start()

    def _prior(self, ghosts: np.ndarray, avoid: tuple[int, ...] | None) -> np.ndarray:
        """(N, len(ghosts)) cells from the uniform prior (leaving out the ``avoid`` cells)."""
        n, m, init = self.board.n, self.num_particles, self.options.init
        if init == "random":
            return random_cells(n, (m, ghosts.size), self.rng, avoid)
        if ghosts.size == 0:
            return np.empty((m, 0), dtype=np.int64)
        # Each column in its own random order: an order periodic in the cells would defeat
        # systematic resampling, and equal orders would tie the ghosts together.
        return np.stack([initial_cells(init, n, m, self.rng, avoid)
                         for _ in range(ghosts.size)],
                        axis=1).reshape(m, ghosts.size)

    # -- the protocol: the proposal composes the steps below ------------------------------
    def elapse(self, evidence: Evidence) -> None:
        self._beliefs = None
        self._proposal.elapse(self, ALL, evidence)

    def observe(self, evidence: Evidence) -> None:
        self._beliefs = None
        self._proposal.observe(self, ALL, evidence)

    # -- steps (of the one block: every particle) -----------------------------------------
    def _pin(self, evidence: Evidence) -> None:
        self.captured |= evidence.captured
        self.particles[:, self.captured] = CAPTURED

    def _before(self, pacman: int) -> np.ndarray:
        """(N, G) the particles as the ghosts start to move: captured ghosts, and ghosts on
        Pacman's new cell (caught by his move: they neither move nor are seen), CAPTURED."""
        before = self.particles
        before[:, self.captured] = CAPTURED
        return np.where(before == pacman, CAPTURED, before)

    @staticmethod
    def _pacman(evidence: Evidence) -> int:
        # No Pacman (bust mode): no cell catches a ghost; CAPTURED itself matches nothing new.
        return CAPTURED if evidence.pacman is None else evidence.pacman

    def condition(self, block: int, evidence: Evidence) -> bool:
        return True  # Pacman's move catches the ghosts on his cell in each particle (below)

    def move(self, block: int, evidence: Evidence) -> None:
        """Every ghost's move drawn by the model given the whole previous particle."""
        pacman = self._pacman(evidence)
        before = self._before(pacman)
        after = before.copy()
        g_all = self.num_ghosts
        for g in np.flatnonzero(~self.captured).tolist():
            rows = np.flatnonzero(before[:, g] >= 0)
            if rows.size == 0:
                continue
            model = self.ghost_models[g]
            cells = before[rows, g]
            if model.uses_context:
                others = before[rows][:, [k for k in range(g_all) if k != g]]
                moves = sample_moves(model.move_probs(self.board, cells, pacman, others),
                                     self.rng)
                nxt = self.board.neighbours[cells, moves]
                after[rows, g] = np.where(nxt >= 0, nxt, cells)
            else:
                after[rows, g] = sample_successors(self._tables[g], cells, self.rng)
        after[after == pacman] = CAPTURED  # landed on Pacman
        self.particles = after

    def moves(self, block: int, evidence: Evidence) -> _Deferred:
        """Each moving ghost's move probabilities and successors given its whole particle."""
        pacman = self._pacman(evidence)
        before = self._before(pacman)
        g_all = self.num_ghosts
        probs: dict[int, np.ndarray] = {}
        succ: dict[int, np.ndarray] = {}
        for g in np.flatnonzero(~self.captured).tolist():
            cells = before[:, g]
            model = self.ghost_models[g]
            table_probs, table_succ = padded_moves(self.board, model)
            if model.uses_context:
                others = before[:, [k for k in range(g_all) if k != g]]
                p = np.asarray(model.move_probs(self.board, np.maximum(cells, 0), pacman,
                                                others), dtype=np.float64)
                p[cells < 0] = table_probs[-1]
            else:
                p = table_probs[cells]  # CAPTURED (-1) picks the last row: Stop, captured
            nxt = table_succ[cells]
            nxt[nxt == pacman] = CAPTURED  # landed on Pacman
            probs[g], succ[g] = p, nxt
        return _Deferred(before=before, probs=probs, succ=succ)

    def make(self, block: int, moves: Any) -> None:
        """The particles after the deferred move, drawn from the model alone."""
        deferred: _Deferred = moves
        after: np.ndarray = deferred.before.copy()
        rows = np.arange(self.num_particles)
        for g, p in deferred.probs.items():
            after[:, g] = deferred.succ[g][rows, sample_moves(p, self.rng)]
        self.particles = after

    def _cell_likelihood(self, cells: np.ndarray, g: int, evidence: Evidence) -> np.ndarray:
        """``P(evidence about ghost g | cell)`` for an array of cells (``CAPTURED`` allowed).

        A ghost the evidence reports captured has likelihood 1 for the captured state and 0
        elsewhere; a living ghost has likelihood 0 for the captured state.
        """
        if evidence.captured[g]:
            like: np.ndarray = (cells == CAPTURED).astype(np.float64)
            return like
        # CAPTURED (-1) gathers the last cell's coordinates; its likelihood is zeroed below.
        like = evidence.likelihood_at(g, cells)
        like[cells < 0] = 0.0
        return like

    def _likelihood(self, evidence: Evidence, ghosts: np.ndarray) -> np.ndarray:
        """(N,) the product over ``ghosts`` of each particle's likelihood of the evidence."""
        out = np.ones(self.num_particles)
        for g in ghosts.tolist():
            out *= self._cell_likelihood(self.particles[:, g], g, evidence)
        return out

    def reweight(self, block: int, evidence: Evidence) -> None:
        newly = np.flatnonzero(evidence.captured & ~self.captured)
        living = np.flatnonzero(~evidence.captured)
        like = self._likelihood(evidence, living)
        if newly.size:
            caught = self._likelihood(evidence, newly)
            if (like * caught).any():
                like = like * caught
            else:
                self.pins += int(newly.size)  # no particle foresaw the capture: pin it
        self._pin(evidence)
        self.log_weights = self.log_weights + log_of_weights(like)
        weights, _ = normalise_log_weights(self.log_weights)
        if not weights.any():
            self._reset(living, evidence)
            return
        m = self.num_particles
        if self._should_resample(weights):
            self.particles = self.particles[self._scheme(weights, m, self.rng)]
            self.log_weights = np.zeros(m)
            self.resamples += 1
        else:
            self.log_weights = log_of_weights(weights)  # keep them on a safe scale

    def adapt(self, block: int, moves: Any, evidence: Evidence) -> None:
        """Weight by each particle's predictive likelihood, resample, then make the move by
        the fully adapted proposal, one ghost at a time (each vectorised over particles)."""
        deferred: _Deferred = moves
        m = self.num_particles
        like, caught = np.ones(m), np.ones(m)
        cdfs: dict[int, np.ndarray] = {}
        for g, p in deferred.probs.items():
            terms = p * self._cell_likelihood(deferred.succ[g], g, evidence)
            if evidence.captured[g]:
                caught *= terms.sum(axis=1)
            else:
                # Running sums along the moves: the last is the particle's factor, and the
                # successor is drawn from them.
                cdfs[g] = np.cumsum(terms, axis=1)
                like *= cdfs[g][:, -1]
        newly = np.flatnonzero(evidence.captured & ~self.captured)
        if newly.size:
            if (like * caught).any():
                like = like * caught
            else:
                self.pins += int(newly.size)  # no particle foresaw the capture: pin it
        self.log_weights = self.log_weights + log_of_weights(like)
        weights, _ = normalise_log_weights(self.log_weights)
        if not weights.any():
            self.particles = deferred.before.copy()
            self._pin(evidence)
            self._reset(np.flatnonzero(~evidence.captured), evidence)
            return
        if self._should_resample(weights):
            parents = self._scheme(weights, m, self.rng)
            self.particles = deferred.before[parents]
            self.log_weights = np.zeros(m)
            self.resamples += 1
        else:
            parents = np.arange(m)
            self.particles = deferred.before.copy()
            self.log_weights = log_of_weights(weights)
        base = parents * 5
        for g, cdf in cdfs.items():
            # A row with no mass has weight 0 and takes move 0 (it is never drawn again).
            col = draw_from_cdf(cdf[parents], self.rng)
            self.particles[:, g] = deferred.succ[g].ravel()[base + col]
        self._pin(evidence)  # the ghosts reported captured are captured in every particle

    def first(self, evidence: Evidence) -> bool:
        """The fully adapted step from the uniform prior (the first reading): the ghosts are
        independent there and each reading concerns one ghost, so each living ghost's column
        is drawn from its exact posterior ``P(cell | reading)``, with equal weights.

        O(n) per ghost, once. A ghost whose reading is impossible keeps its prior (the reset
        rule, counted) and a ``None`` reading pins the ghost.
        """
        self._pin(evidence)
        m = self.num_particles
        impossible = False
        for g in np.flatnonzero(~self.captured).tolist():
            like = evidence.likelihood(g)
            if not like.sum() > 0:
                impossible = True
                continue
            # Drawn by the resampling scheme, then shuffled: its output is sorted by cell,
            # and sorted columns side by side would tie the ghosts' cells together.
            self.particles[:, g] = self.rng.permutation(self._scheme(like, m, self.rng))
        self.log_weights = np.zeros(m)
        if impossible:
            self.count_reset()
        return True

    def _reset(self, living: np.ndarray, evidence: Evidence) -> None:
        """Impossible evidence: draw every living ghost afresh from the uniform prior over the
        cells the evidence does not rule out."""
        self.particles[:, living] = self._prior(living, evidence.ruled_out)
        self.log_weights = np.zeros(self.num_particles)
        self.count_reset()

    # -- reading -------------------------------------------------------------------------
    @property
    def weights(self) -> np.ndarray:
        """(N,) the particles' normalised weights."""
        return normalise_log_weights(self.log_weights)[0]

    def histogram(self) -> np.ndarray:
        """(G, n) each ghost's marginal: the weighted histogram of its column."""
        g, n = self.num_ghosts, self.board.n
        cells = self.particles
        keep = cells >= 0
        flat = (cells + (np.arange(g) * n)[None, :])[keep]
        wts = np.broadcast_to(self.weights[:, None], cells.shape)[keep]
        out: np.ndarray = np.bincount(flat, weights=wts,
                                      minlength=g * n).astype(float).reshape(g, n)
        return out

    def predicted(self, moves: dict[int, Any]) -> np.ndarray:
        """(G, n) the weighted histogram of the deferred move's successors (a prediction)."""
        deferred: _Deferred = moves[0]
        n, w = self.board.n, self.weights
        out = np.zeros((self.num_ghosts, n))
        for g, p in deferred.probs.items():
            succ = deferred.succ[g]
            keep = succ >= 0
            out[g] = np.bincount(succ[keep], weights=(w[:, None] * p)[keep], minlength=n)
        return out

    def stats(self) -> dict[str, int]:
        out = {"resets": int(self.resets)}
        if self.pins:
            out["pins"] = int(self.pins)
        if self.options.ess is not None:
            out["resamples"] = int(self.resamples)
        return out

    def particle_set(self) -> ParticleSet:
        return ParticleSet.of(self.particles, self.log_weights, "joint")
