"""The particle filter: each ghost's belief as ``N`` weighted cell samples, in ``O(N)`` per step.

The map of this module
----------------------
- :func:`stratified_cells` -- the default initial cells (``init=stratified``): a stratified
  draw over the cells, unbiased for the uniform prior (see "The initial particles").
- :func:`spread` -- the even initial cells of ``init=uniform``: ``i mod n`` for ``i < N`` when
  ``N >= n`` (the lecture's prior), evenly spaced over the cells when ``N < n``;
  :func:`even_cells` puts that multiset in a random order (see "Why the even prior is
  shuffled"). :func:`random_cells` -- ``init=random``, independent uniform draws.
- :class:`MoveTable` / :func:`move_table` / :func:`alias_tables` -- a cell-only model's moves
  in Walker's alias form, built once per board; :func:`sample_successors` moves any array of
  particles with one uniform draw each and three gathers.
- ``P(evidence | particle)`` is :meth:`~ghostbusters.evidence.Evidence.likelihood_at`:
  ``O(N)`` whatever the board size.
- :func:`optimal_weights` -- the fully adapted proposal's per-particle weights and moves.
- :class:`Workspace` -- scratch arrays reused from step to step.
- :class:`ParticleFilter` -- the ``particle`` module, ``(G, N)`` particles: the one-ghost
  layout of :class:`~ghostbusters.inference.proposals.ParticleLayout` (a block is a ghost's
  row), moved by its proposal; its options are a
  :class:`~ghostbusters.inference.options.ParticleOptions`.
- :class:`ParticleGhostInference` -- the same filter for one ghost (``particle-ghost``).

Conditioning
------------
The filter conditions on the evidence as :mod:`ghostbusters.inference.exact` does: a particle
on a cell ruled out before the move gets weight 0, and the evidence's likelihood is 0 on the
cells ruled out now. When every particle of a ghost has weight 0 the evidence was impossible
under the particles: they are started again, by the ``init`` rule, over the cells not ruled
out and ``resets`` counts it.

The initial particles
---------------------
A start is unbiased when every cell's expected share of the ``N`` particles is ``1/n``. The
even spread (``init=uniform``) is not, unless ``n`` divides ``N``: with ``N < n`` the same
cells ``i * n // N`` are chosen in every game and the others never (on a 1,000-cell board
100 particles never look at 900 cells), and with ``N >= n`` the first ``N mod n`` cells hold
one particle more than the rest in every game (on smallHunt, 59 cells, 100 particles: cells
0-40 twice, 41-58 once). Independent draws (``init=random``) are unbiased but noisy: a cell's
count is binomial. The default, ``init=stratified``, is a stratified draw over the cells:
writing ``N = q k + r`` over the ``k`` allowed cells, every cell gets ``q`` particles and
``r`` distinct cells, drawn uniformly without replacement, one more. Every cell's expected
count is then exactly ``N / k``, and each count is ``q`` or ``q + 1``: no cell is left out
for ``N >= k``, and the error of any cell's share is at most ``1 / N``. The multiset is
shuffled like the even spread (below). The draw costs ``O(N)``: no array of all the cells.

Why the even prior is shuffled
------------------------------
Systematic resampling lays one comb of ``N`` evenly spaced points over the particles'
cumulative weights, in particle order. With particle ``i`` on cell ``i mod n`` the weights
after a reading are periodic in ``i`` with period ``n``, so every block of ``n`` particles
sees the same comb offsets and gets the same offspring: ``N`` particles act like ``n``, and
the error stops falling with ``N`` (measured on oneHunt after one reading: TV to exact 0.18
at ``N`` = 400 and at 40,000). The filter therefore places the same multiset of cells in a
random order, one permutation at initialisation (and at a reset), drawn from the module's
generator; no per-step shuffle is needed. Later steps keep the order aperiodic: resampling
returns children sorted by parent index, i.e. in the parents' (random) order, and moves never
reorder particles.

Proposals
---------
The filter's steps are composed by its proposal (:mod:`ghostbusters.inference.proposals`).
``bootstrap`` moves particles by the ghost model and weights by the likelihood. ``optimal``
defers the move to the next reading: it weights each particle by
``sum_k P(k | cell) P(reading | succ_k)``, resamples, then draws each successor in proportion
to those terms (the fully adapted filter, exact on a discrete grid).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ghostbusters import kernels
from ghostbusters.board import Board
from ghostbusters.evidence import Evidence, GhostEvidence
from ghostbusters.inference.base import GhostInference, InferenceModule, ParticleSet
from ghostbusters.inference.options import DEFAULT_INIT, ParticleOptions
from ghostbusters.inference.options import check_particles as check_particles  # display.live
from ghostbusters.inference.proposals import DEFAULT_PROPOSAL, ParticleLayout
from ghostbusters.inference.resampling import DEFAULT_SCHEME, systematic
from ghostbusters.models.ghosts import GhostModel, Transition, draw_from_cdf
from ghostbusters.tables import freeze
from ghostbusters.world import World


def _excluded(n: int, exclude: int | tuple[int, ...] | None) -> np.ndarray:
    """The sorted distinct cells to leave out, or none if that would leave no cell."""
    if exclude is None:
        return np.empty(0, dtype=np.int64)
    cells = np.unique(np.atleast_1d(np.asarray(exclude, dtype=np.int64)))
    return cells if cells.size < n else np.empty(0, dtype=np.int64)


def _skip(idx: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Map ``0..n-k-1`` onto the cells not in the sorted ``cells`` (``O(m log k)``)."""
    if cells.size == 1:
        idx += idx >= cells[0]
        return idx
    if cells.size:
        idx += np.searchsorted(cells - np.arange(cells.size), idx, side="right")
    return idx


def spread(n: int, m: int, exclude: int | tuple[int, ...] | None = None) -> np.ndarray:
    """(m,) cells spread evenly over ``0..n-1``, leaving out the ``exclude`` cell(s) (unless
    that would leave none)."""
    cells = _excluded(n, exclude)
    k = n - cells.size
    idx = np.arange(m) % k if m >= k else (np.arange(m) * k) // m
    return _skip(idx, cells)  # O(m): no array of all the cells


def even_cells(n: int, m: int, rng: np.random.Generator,
               exclude: int | tuple[int, ...] | None = None) -> np.ndarray:
    """(m,) the cells of :func:`spread` in a random order (see the module docstring)."""
    return rng.permutation(spread(n, m, exclude))


def stratified_cells(n: int, m: int, rng: np.random.Generator,
                     exclude: int | tuple[int, ...] | None = None) -> np.ndarray:
    """(m,) cells of ``0..n-1`` (leaving out ``exclude``), each allowed cell ``m // k`` times
    and ``m % k`` distinct ones, drawn uniformly, once more, in a random order: an unbiased
    start with the least spread (see "The initial particles" in the module docstring)."""
    cells = _excluded(n, exclude)
    k = n - cells.size
    q, r = divmod(m, k)
    idx = rng.choice(k, size=r, replace=False)  # O(r) on large boards
    if q:
        idx = rng.permutation(np.concatenate([np.tile(np.arange(k), q), idx]))
    return _skip(idx, cells)


def random_cells(n: int, shape: tuple[int, ...], rng: np.random.Generator,
                 exclude: int | tuple[int, ...] | None = None) -> np.ndarray:
    """Cells drawn uniformly from ``0..n-1``, leaving out the ``exclude`` cell(s)."""
    cells = _excluded(n, exclude)
    if not cells.size:
        return rng.integers(n, size=shape)
    return _skip(rng.integers(n - cells.size, size=shape), cells)


def initial_cells(init: str, n: int, m: int, rng: np.random.Generator,
                  exclude: int | tuple[int, ...] | None = None) -> np.ndarray:
    """(m,) initial cells by the ``init`` option (one of
    :data:`~ghostbusters.inference.options.INITS`)."""
    if init == "stratified":
        return stratified_cells(n, m, rng, exclude)
    if init == "uniform":
        return even_cells(n, m, rng, exclude)
    return random_cells(n, (m,), rng, exclude)


@dataclass(frozen=True, eq=False)
class MoveTable:
    """A cell-only model's moves in Walker's alias form, for one uniform draw per particle.

    Slot ``5 * i + k`` of cell ``i`` is chosen with probability 1/5 (``k`` = the integer part
    of ``5 u``); it yields the slot's own move when the rest of ``5 u`` is below its threshold
    and the slot's alias otherwise. Every move's total over the slots is exactly its probability, and a
    move of probability 0 (a wall) is never yielded.

    Attributes
    ----------
    cut : (n * 5,) float, ``k + threshold`` of each slot.
    pairs : (n * 5 * 2,) int32, for slot ``s`` its alias's successor at ``2 s`` and its own
        successor at ``2 s + 1`` (one gather picks either).
    succ : (n, 5) int, the successor of each move.
    transition : the model's :class:`Transition` table.
    """

    cut: np.ndarray
    pairs: np.ndarray
    succ: np.ndarray
    transition: Transition


def alias_tables(probs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Walker's alias tables for rows of 5 probabilities: thresholds and alias columns.

    Each of 4 rounds pairs every row's smallest unfinished column (scaled by 5, at most 1)
    with its largest (at least 1), which tops it up; the last column keeps threshold 1.
    """
    m, k = probs.shape
    rows = np.arange(m)
    scaled = probs * float(k)
    thr = np.ones((m, k))
    alias = np.tile(np.arange(k), (m, 1))
    done = np.zeros((m, k), dtype=bool)
    for _ in range(k - 1):
        small = np.argmin(np.where(done, np.inf, scaled), axis=1)
        masked = np.where(done, -np.inf, scaled)
        masked[rows, small] = -np.inf
        large = np.argmax(masked, axis=1)
        thr[rows, small] = scaled[rows, small]
        alias[rows, small] = large
        scaled[rows, large] -= 1.0 - scaled[rows, small]
        done[rows, small] = True
    thr = np.clip(thr, 0.0, 1.0)
    thr[probs <= 0] = 0.0  # a wall's slot always defers to its alias
    return thr, alias


def move_table(board: Board, model: GhostModel) -> MoveTable:
    """The :class:`MoveTable` of ``model``'s cell-only probabilities, built once per board."""
    def make() -> MoveTable:
        t = model.table(board)
        thr, alias = alias_tables(t.probs)
        rows = np.arange(board.n)[:, None]
        cut = (thr + np.arange(5)[None, :]).ravel()
        # int32 halves the memory the gathers touch on big boards (cells < 2**31).
        first = np.ascontiguousarray(t.succ, dtype=np.int32).ravel()
        second = t.succ[rows, alias].astype(np.int32).ravel()
        pairs = np.stack([second, first], axis=1).ravel()
        return MoveTable(cut=freeze(cut), pairs=freeze(pairs), succ=t.succ, transition=t)

    return board.tables.get(model.table_key("particle-moves"), make)


class Workspace:
    """Scratch arrays reused across steps: fresh large arrays cost page faults on every step."""

    def __init__(self) -> None:
        self._arrays: dict[tuple[str, tuple[int, ...]], np.ndarray] = {}

    def get(self, name: str, shape: tuple[int, ...], dtype: type) -> np.ndarray:
        key = (name, shape)
        a = self._arrays.get(key)
        if a is None or a.dtype != dtype:
            a = self._arrays[key] = np.empty(shape, dtype=dtype)
        return a


def sample_successors(table: MoveTable, cells: np.ndarray, rng: np.random.Generator,
                      out: np.ndarray | None = None, work: Workspace | None = None) -> np.ndarray:
    """Each particle's next cell, drawn from its cell's move probabilities (any shape).

    ``out`` (int32, may be ``cells`` itself) receives the result; ``work`` lends scratch space.
    """
    work = work or Workspace()
    shape = cells.shape
    v = rng.random(shape, out=work.get("v", shape, np.float64))
    if (kernels.worth(cells.size) and cells.flags.c_contiguous
            and (out is None or out.flags.c_contiguous)):
        # The same arithmetic as below, fused into one pass over the particles.
        result = np.empty(shape, dtype=table.pairs.dtype) if out is None else out
        kernels.alias_successors(cells.reshape(-1), v.reshape(-1), table.cut, table.pairs,
                                 result.reshape(-1))
        return result
    # Generator.random() is k / 2**53 with k < 2**53, and 5 k / 2**53 rounds to below 5, so
    # the slot never spills into the next cell.
    v *= 5.0
    slot = work.get("slot", shape, np.intp)
    np.multiply(cells, 5, out=slot)
    slot += v.astype(np.intp)
    keep = np.less(v, table.cut[slot], out=work.get("keep", shape, np.bool_))
    slot <<= 1  # pairs[2 s] is the alias's successor, pairs[2 s + 1] the slot's own
    slot += keep
    if out is None:
        pair: np.ndarray = table.pairs[slot]
        return pair
    return np.take(table.pairs, slot, out=out)


def optimal_weights(table: MoveTable, evidence: Evidence, ghost: int, cells: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The fully adapted proposal for ``(N,)`` particles of ghost ``ghost``.

    Returns
    -------
    terms : (N, 5) ``P(k | cell) P(evidence | succ_k)``; a particle's successor is drawn in
        proportion to its row.
    succ : (N, 5) the successor cell of each move.
    """
    succ = table.succ[cells]
    like = evidence.likelihood_at(ghost, succ.ravel())
    return table.transition.probs[cells] * like.reshape(succ.shape), succ


def draw_rows(terms: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One column index per row of non-negative ``terms`` (rows with a positive sum)."""
    return draw_from_cdf(np.cumsum(terms, axis=1), rng)


class ParticleFilter(ParticleLayout, InferenceModule):
    """A particle filter per ghost: ``particles`` are ``(G, N)`` int32 cells, ``weights``
    ``(G, N)``. Each ghost's row is updated in a handful of array operations over its ``N``
    particles; no step touches all ``n`` cells (only reading :attr:`beliefs` does).

    Parameters
    ----------
    particles : N, particles per ghost (default 300).
    resampling : ``systematic`` (default), ``stratified``, ``multinomial`` or ``residual``.
    ess : resample only when the effective sample size falls below ``ess * N`` (a fraction in
        ``(0, 1]``); ``None`` resamples after every reading.
    init : ``stratified`` (default: :func:`stratified_cells`, unbiased, each cell ``N // n``
        or one more times), ``uniform`` (the cells of :func:`spread` in a random order:
        :func:`even_cells`; biased unless ``n`` divides ``N``) or ``random`` (independent
        uniform draws).
    proposal : ``bootstrap`` (move by the model, weight by the sensor) or ``optimal``
        (:data:`~ghostbusters.inference.proposals.PROPOSALS`).

    All of them are checked once, into :attr:`options`. Context-dependent ghost models
    (``dispersing``) contribute their one-ghost approximation; the ``joint`` filter tracks
    them exactly.
    """

    name = "particle"
    positional = "particles"

    def __init__(self, particles: int = 300, resampling: str = DEFAULT_SCHEME,
                 ess: float | None = None, init: str = DEFAULT_INIT,
                 proposal: str = DEFAULT_PROPOSAL) -> None:
        super().__init__(ParticleOptions(particles, resampling, ess, init, proposal))

    def initialize(self, world: World, rng: np.random.Generator) -> None:
        super().initialize(world, rng)
        board, ghost_models = world.board, world.ghost_models
        g, m, init = len(ghost_models), self.num_particles, self.options.init
        # int32 cells: half the memory traffic of int64 (boards have fewer than 2**31 cells).
        if init == "random":
            self.particles = rng.integers(board.n, size=(g, m), dtype=np.int32)
        else:
            # One draw per ghost, each in a random order: an order periodic in the cells
            # defeats systematic resampling (see the module docstring).
            self.particles = np.array([initial_cells(init, board.n, m, rng)
                                       for _ in range(g)], dtype=np.int32).reshape(g, m)
        self.weights = np.full((g, m), 1.0 / m)
        self._work = Workspace()
        self.captured = np.zeros(g, dtype=bool)
        self.start()
        self._tables = [move_table(board, model) for model in ghost_models]
        # Large sets resampled by the systematic comb after every reading take the fused path.
        self._comb = (kernels.worth(m) and self._scheme is systematic
                      and self.options.ess is None and self._proposal.fuses)
        # The evidence's ghost of each row (a one-ghost filter tracks some ghost g).
        self.ghost_ids = list(range(g))

    # -- the protocol: the proposal composes the steps below ------------------------------
    def _living(self, evidence: Evidence) -> list[int]:
        self.captured |= evidence.captured[self.ghost_ids]
        living: list[int] = np.flatnonzero(~self.captured).tolist()
        return living

    def elapse(self, evidence: Evidence) -> None:
        self._elapse(evidence, self._living(evidence))

    def _elapse(self, evidence: Evidence, living: list[int]) -> None:
        """Move the particles of the ghosts in ``living``."""
        self._beliefs = None
        self._proposal.elapse(self, living, evidence)

    def observe(self, evidence: Evidence) -> None:
        self._beliefs = None
        self._proposal.observe(self, self._living(evidence), evidence)

    # -- steps of one ghost's row g (each vectorised over its particles) -------------------
    def _reinitialise(self, g: int, evidence: Evidence) -> None:
        """The lecture's rule for impossible evidence: start the particles again (counted),
        by the ``init`` rule, over the cells the evidence does not rule out."""
        n, m = self.board.n, self.num_particles
        self.particles[g] = initial_cells(self.options.init, n, m, self.rng, evidence.ruled_out)
        self.weights[g] = 1.0 / m
        self.count_reset()

    def condition(self, g: int, evidence: Evidence) -> bool:
        cells, w = self.particles[g], self.weights[g]
        for c in evidence.ruled_out_before:
            at = cells == c
            if at.any():
                w[at] = 0.0  # ruled out: in the hunt, Pacman's move would have caught it
        if evidence.ruled_out_before and not w.any():
            self._reinitialise(g, evidence)
            return False
        return True

    def move(self, g: int, evidence: Evidence) -> None:
        self.make(g, None)

    def moves(self, g: int, evidence: Evidence) -> None:
        return None  # the move is made from the row's cells as they are then

    def make(self, g: int, moves: Any) -> None:
        cells = self.particles[g]
        sample_successors(self._tables[g], cells, self.rng, cells, self._work)

    def first(self, evidence: Evidence) -> bool:
        return False  # the first reading reweights the prior like any other

    def reweight(self, g: int, evidence: Evidence) -> None:
        ghost = self.ghost_ids[g]
        w, m = self.weights[g], self.num_particles
        like = evidence.likelihood_at(ghost, self.particles[g],
                                      self._work.get("like", (m,), np.float64), self._work)
        if self._comb:
            self._weigh_and_comb(g, evidence, like)
            return
        w *= like
        total = w.sum()
        if not total > 0:
            self._reinitialise(g, evidence)
        elif self._should_resample(w):
            parents = self._scheme(w, m, self.rng)
            self.particles[g] = np.take(self.particles[g], parents,
                                        out=self._work.get("cells", (m,), np.int32))
            w.fill(1.0 / m)
            self.resamples += 1
        else:
            w /= total  # long games never underflow

    def _weigh_and_comb(self, g: int, evidence: Evidence, like: np.ndarray) -> None:
        """The bootstrap observe with systematic resampling after every reading, as two
        compiled passes over the particles: the same weights, random number and children
        as the steps above, bit for bit, with no parent array."""
        w, m = self.weights[g], self.num_particles
        total, last = kernels.weigh(w, like)
        if not total > 0:
            self._reinitialise(g, evidence)
            return
        children = self._work.get("cells", (m,), np.int32)
        kernels.systematic_comb(w, m, float(self.rng.random()), total, last, self.particles[g],
                                children)
        self.particles[g] = children
        w.fill(1.0 / m)
        self.resamples += 1

    def adapt(self, g: int, moves: Any, evidence: Evidence) -> None:
        """Weight by the predictive likelihood, resample, then move by the adapted proposal."""
        m = self.num_particles
        terms, succ = optimal_weights(self._tables[g], evidence, self.ghost_ids[g],
                                      self.particles[g])
        w = self.weights[g]
        w *= terms.sum(axis=1)
        total = w.sum()
        if not total > 0:
            self._reinitialise(g, evidence)
            return
        if self._should_resample(w):
            idx = self._scheme(w, m, self.rng)
            w.fill(1.0 / m)
            self.resamples += 1
            terms, succ = terms[idx], succ[idx]
        else:
            w /= total
        # Rows with no mass (weight 0) draw column 0: Stop, they stay put.
        self.particles[g] = succ[np.arange(m), draw_rows(terms, self.rng)]

    # -- reading -------------------------------------------------------------------------
    def histogram(self) -> np.ndarray:
        g, n = self.num_ghosts, self.board.n
        flat = (self.particles + (np.arange(g) * n)[:, None]).ravel()
        out: np.ndarray = np.bincount(flat, weights=self.weights.ravel(),
                                      minlength=g * n).reshape(g, n)
        return out

    def predicted(self, moves: dict[int, Any]) -> np.ndarray:
        """The histogram pushed through each living ghost's model (a deferred move)."""
        out = self.histogram()
        for k in np.flatnonzero(~self.captured).tolist():
            out[k] = self._tables[k].transition.elapse(out[k])
        return out

    def stats(self) -> dict[str, int]:
        out = {"resets": int(self.resets)}
        if self.options.ess is not None:
            out["resamples"] = int(self.resamples)
        return out

    def particle_set(self) -> ParticleSet:
        with np.errstate(divide="ignore"):  # a weight of 0 is a log weight of -inf
            return ParticleSet.of(self.particles, np.log(self.weights), "per-ghost")


class ParticleGhostInference(GhostInference):
    """:class:`ParticleFilter` for one ghost, on the :class:`GhostInference` interface.

    Takes the same options; it runs the same code on a single row.
    """

    name = "particle"
    positional = "particles"

    def __init__(self, particles: int = 300, resampling: str = DEFAULT_SCHEME,
                 ess: float | None = None, init: str = DEFAULT_INIT,
                 proposal: str = DEFAULT_PROPOSAL) -> None:
        self._filter = ParticleFilter(particles=particles, resampling=resampling, ess=ess,
                                      init=init, proposal=proposal)

    @property
    def options(self) -> ParticleOptions:
        return self._filter.options

    def initialize(self, world: World, ghost: int, rng: np.random.Generator) -> None:
        super().initialize(world, ghost, rng)
        self._filter.initialize(world.with_models([self.ghost_model]), rng)
        self._filter.ghost_ids = [self.ghost]

    def observe(self, evidence: GhostEvidence) -> None:
        self._filter.observe(evidence.evidence)

    def elapse(self, evidence: GhostEvidence) -> None:
        # Elapse only predicts, as ExactGhostInference does: a capture the evidence reports
        # is taken in by the next observe (the contract), so the row stays a prediction.
        f = self._filter
        f._elapse(evidence.evidence, np.flatnonzero(~f.captured).tolist())

    @property
    def belief(self) -> np.ndarray:
        belief: np.ndarray = self._filter.beliefs[0].copy()
        return belief

    @property
    def particles(self) -> np.ndarray:
        """(N,) the particles' cells."""
        cells: np.ndarray = self._filter.particles[0]
        return cells

    @property
    def resets(self) -> int:
        return self._filter.resets  # the filter counts them

    def particle_set(self) -> ParticleSet:
        return self._filter.particle_set()
