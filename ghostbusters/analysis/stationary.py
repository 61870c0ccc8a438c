"""The stationary distribution of a ghost model's chain: where beliefs end up with no readings.

The map of this module
----------------------
- :func:`stationary_distribution` -- ``(model, board)`` -> :class:`Stationary`: the vector, a
  status (``unique``, ``reducible`` or ``periodic``), a one-line explanation, and the same per
  connected region of the board (:class:`RegionStationary`).
- :func:`strong_components` -- vectorised strongly connected components of the move graph.
- :func:`closed_classes`, :func:`class_period` -- the chain's closed classes and their periods.
- :func:`gth_stationary` -- an irreducible matrix's stationary vector by state reduction.

What the status means
---------------------
A finite chain has a unique stationary distribution that every start converges to (in the
limit; see the mixing time below) exactly when it has one closed class and that class is
aperiodic (``unique``). With several closed classes
(``reducible``: several regions of the board, or a ``stationary`` ghost whose every cell is its
own class) there are many stationary distributions and where a belief ends up depends on where
it started. With one closed class of period ``d > 1`` (``periodic``) the stationary distribution
is unique but a belief oscillates and never converges to it. When both hold the status is
``reducible`` and :attr:`Stationary.periodic` is also true.

The vector is always the one the game's prior leads to: the long-run time average of ``elapse``
from the uniform prior, with no readings (the plain limit when the chain is aperiodic). It is
``sum_C w_C pi_C`` over the closed classes ``C``, where ``pi_C`` solves ``pi = pi T`` on ``C``
and ``w_C`` is the probability that a ghost started uniformly ends up in ``C``. For closed
classes of up to :data:`GTH_LIMIT` cells ``pi_C`` comes from :func:`gth_stationary` (state
reduction, free of subtractions: accurate to ~1e-14 even on nearly reducible chains such as
``clockwise:p=0.9`` on ``maze``, whose second eigenvalue is ``1 - 5e-15``); up to
:data:`DENSE_LIMIT` cells from one dense linear solve (fast, but on a nearly reducible chain
off by as much as its conditioning says); ``w_C`` is a linear solve of the absorption
equations. On larger boards it is power iteration of the lazy chain ``(I + T) / 2``
(same stationary distributions, never periodic) from the uniform prior, and
:attr:`Stationary.converged` says whether it met the tolerance (on a nearly reducible chain
it may stop far from the limit: the tolerance bounds the last step, not the distance).

What "converges" means
----------------------
The stationary distribution is where a belief ends up with no readings *in the limit*; how
fast it gets there is the chain's mixing time, about ``1 / (1 - lambda_2)`` steps. On most
boards that is tens to thousands of steps, but a nearly reducible chain can need ~1e14 steps:
then a game's beliefs never come close to it, even though it is unique.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ghostbusters.board import Board
from ghostbusters.errors import GhostbustersError
from ghostbusters.models.ghosts import GhostModel, Transition

#: Boards up to this many cells are solved directly (state reduction or a dense solve).
DENSE_LIMIT = 2000
#: Closed classes up to this many cells use state reduction (accurate on nearly reducible
#: chains; ~1 s at 1,000 cells, growing as the cube); larger ones one dense solve.
GTH_LIMIT = 1000
#: Power iteration (large boards) stops when the L1 change per step is below this...
TOLERANCE = 1e-12
#: ...or after this many steps.
MAX_ITERATIONS = 200_000

UNIQUE, REDUCIBLE, PERIODIC = "unique", "reducible", "periodic"


@dataclass(frozen=True)
class RegionStationary:
    """The chain restricted to one connected region of the board.

    Attributes
    ----------
    region : the region's label (``board.region``).
    cells : the region's cell indices.
    status : ``unique``, ``reducible`` or ``periodic`` within the region.
    closed : the number of closed classes in the region.
    period : the largest period of those classes.
    vector : (n,) the limit from the uniform prior on this region (zero elsewhere).
    """

    region: int
    cells: np.ndarray
    status: str
    closed: int
    period: int
    vector: np.ndarray


@dataclass(frozen=True)
class Stationary:
    """A cell-only model's stationary distribution on a board.

    Attributes
    ----------
    vector : (n,) where the uniform prior ends up with no readings (sums to 1).
    status : ``unique``, ``reducible`` or ``periodic`` (see the module docstring).
    message : one line for people.
    classes : the closed classes, as arrays of cells (lowest cell first).
    periods : the period of each closed class.
    transient : (n,) bool, the cells outside every closed class (they end with 0 mass).
    regions : the same analysis per connected region.
    converged : False only if power iteration (large boards) hit its step limit.
    """

    vector: np.ndarray
    status: str
    message: str
    classes: tuple[np.ndarray, ...]
    periods: tuple[int, ...]
    transient: np.ndarray
    regions: tuple[RegionStationary, ...]
    converged: bool = True

    @property
    def unique(self) -> bool:
        return self.status == UNIQUE

    @property
    def reducible(self) -> bool:
        return len(self.classes) > 1

    @property
    def periodic(self) -> bool:
        return any(p > 1 for p in self.periods)


def _edges(table: Transition) -> tuple[np.ndarray, np.ndarray]:
    """The moves with positive probability, as (source, target) cell arrays."""
    n = table.succ.shape[0]
    keep = table.probs > 0
    src = np.broadcast_to(np.arange(n)[:, None], keep.shape)[keep]
    return src, table.succ[keep]


def strong_components(n: int, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """(n,) a component label per node of the directed graph ``src -> dst``.

    The colouring method, vectorised: each node takes the largest node index that reaches it;
    a node whose colour is its own index is a root, and its component is the nodes of its
    colour that reach it back. Repeat on what is left.
    """
    comp = np.full(n, -1, dtype=np.int64)
    remaining = np.ones(n, dtype=bool)
    index = np.arange(n)
    while remaining.any():
        keep = remaining[src] & remaining[dst]
        s, d = src[keep], dst[keep]
        colour = np.where(remaining, index, -1)
        while True:
            new = colour.copy()
            np.maximum.at(new, d, colour[s])
            if np.array_equal(new, colour):
                break
            colour = new
        found = remaining & (colour == index)
        same = colour[s] == colour[d]
        s, d = s[same], d[same]
        while True:
            grow = found[d] & ~found[s]
            if not grow.any():
                break
            found[s[grow]] = True
        comp[found] = colour[found]
        remaining &= ~found
    return comp


def closed_classes(n: int, src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, ...]:
    """The closed communicating classes (no edge leaves them), ordered by lowest cell."""
    comp = strong_components(n, src, dst)
    leaving = np.unique(comp[src][comp[src] != comp[dst]])
    closed = np.setdiff1d(np.unique(comp), leaving)
    classes = [np.flatnonzero(comp == c) for c in closed]
    return tuple(sorted(classes, key=lambda c: int(c[0])))


def class_period(cells: np.ndarray, src: np.ndarray, dst: np.ndarray, n: int) -> int:
    """The period of a communicating class: the gcd of ``level(u) + 1 - level(v)`` over its
    edges, with levels the breadth-first distances from one of its cells."""
    inside = np.zeros(n, dtype=bool)
    inside[cells] = True
    keep = inside[src] & inside[dst]
    s, d = src[keep], dst[keep]
    level = np.full(n, -1, dtype=np.int64)
    level[cells[0]] = 0
    frontier = np.array([cells[0]])
    step = 0
    while frontier.size:
        step += 1
        on = np.zeros(n, dtype=bool)
        on[frontier] = True
        reached = np.unique(d[on[s]])
        reached = reached[level[reached] < 0]
        level[reached] = step
        frontier = reached
    return int(np.gcd.reduce(np.abs(level[s] + 1 - level[d])))


def _dense_limit(table: Transition, classes: tuple[np.ndarray, ...], n: int) -> np.ndarray:
    """``sum_C w_C pi_C``: ``pi_C`` by state reduction, ``w_C`` by a linear solve."""
    t = table.matrix()
    vector = np.zeros(n)
    in_class = np.zeros(n, dtype=bool)
    for c in classes:
        in_class[c] = True
    transient = np.flatnonzero(~in_class)
    absorbed = np.zeros(len(classes))
    if transient.size:
        # Absorption probabilities h (transient x classes): (I - Q) h = R.
        q = t[np.ix_(transient, transient)]
        r = np.stack([t[np.ix_(transient, c)].sum(axis=1) for c in classes], axis=1)
        h = np.linalg.solve(np.eye(transient.size) - q, r)
        absorbed = h.sum(axis=0)
    for k, c in enumerate(classes):
        block = t[np.ix_(c, c)]
        pi = gth_stationary(block) if c.size <= GTH_LIMIT else _solve_stationary(block)
        vector[c] = pi * (c.size + absorbed[k]) / n
    return vector / vector.sum()


def _solve_stationary(p: np.ndarray) -> np.ndarray:
    """``pi (P - I) = 0, sum(pi) = 1`` by one dense solve: fast, but it loses digits on nearly
    reducible chains (used above :data:`GTH_LIMIT` states only)."""
    a = p.T - np.eye(p.shape[0])
    a[-1, :] = 1.0  # replace one (redundant) balance equation by sum(pi) = 1
    rhs = np.zeros(p.shape[0])
    rhs[-1] = 1.0
    pi = np.clip(np.linalg.solve(a, rhs), 0.0, None)
    return pi / pi.sum()


def gth_stationary(p: np.ndarray) -> np.ndarray:
    """The stationary distribution of an irreducible stochastic matrix ``p`` (rows sum to 1)
    by Grassmann-Taksar-Heyman state reduction.

    Each step censors the chain to one state fewer: the last state's outflow to the states
    kept is ``s = sum_j p[k, j]`` (a sum, never ``1 - p[k, k]``), its column is divided by
    it, and the paths through it are added to the rest. No step subtracts, so the result is
    accurate to a few ulps however close the chain is to reducible (where a linear solve of
    ``pi (P - I) = 0`` loses as many digits as the gap ``1 - lambda_2`` has). One
    vectorised outer-product update per state: ``O(m^3 / 3)`` flops.
    """
    a = np.array(p, dtype=np.float64)
    m = a.shape[0]
    for k in range(m - 1, 0, -1):
        out = a[k, :k].sum()
        if not out > 0:
            raise GhostbustersError("the chain is not irreducible: a state cannot be left")
        a[:k, k] /= out
        a[:k, :k] += np.outer(a[:k, k], a[k, :k])
    pi = np.zeros(m)
    pi[0] = 1.0
    for k in range(1, m):
        pi[k] = pi[:k] @ a[:k, k]
    return pi / pi.sum()


def _iterative_limit(table: Transition, n: int) -> tuple[np.ndarray, bool]:
    """Power iteration of the lazy chain from the uniform prior."""
    b = np.full(n, 1.0 / n)
    for _ in range(MAX_ITERATIONS):
        nxt = 0.5 * (b + table.elapse(b))
        nxt /= nxt.sum()
        change = np.abs(nxt - b).sum()
        b = nxt
        if change < TOLERANCE:
            return b, True
    return b, False


def _status(periods: list[int]) -> str:
    if len(periods) > 1:
        return REDUCIBLE
    return PERIODIC if periods and periods[0] > 1 else UNIQUE


def _message(status: str, classes: tuple[np.ndarray, ...], periods: tuple[int, ...],
             transient: int, regions: int) -> str:
    sizes = [c.size for c in classes]
    tail = f"; {transient} transient cell(s) end with no mass" if transient else ""
    if status == UNIQUE:
        return (f"unique: one closed class of {sizes[0]} cell(s), aperiodic; every start "
                f"converges to it in the limit (how fast: the mixing time){tail}")
    if status == PERIODIC:
        return (f"periodic (period {periods[0]}): the stationary distribution is unique but a "
                f"belief with no readings oscillates instead of converging; shown: its time "
                f"average{tail}")
    where = f" over {regions} separate regions" if regions > 1 else ""
    periodic = " (some periodic)" if any(p > 1 for p in periods) else ""
    return (f"not unique: reducible, {len(classes)} closed classes{periodic}{where}; where a "
            f"belief ends up depends on where it starts; shown: the limit from the uniform "
            f"prior{tail}")


def stationary_distribution(model: GhostModel, board: Board) -> Stationary:
    """The stationary distribution of ``model``'s chain on ``board``, and whether it is unique.

    Raises
    ------
    GhostbustersError
        For a model whose motion depends on the other ghosts (it has no one-ghost chain).
    """
    if model.uses_context:
        raise GhostbustersError(
            f"ghost model {model.spec()} depends on the other ghosts: a single ghost's moves "
            "are not a Markov chain on the cells, so it has no stationary distribution here"
        )
    n = board.n
    table = model.table(board)
    src, dst = _edges(table)
    classes = closed_classes(n, src, dst)
    periods = tuple(class_period(c, src, dst, n) for c in classes)
    if n <= DENSE_LIMIT:
        vector, converged = _dense_limit(table, classes, n), True
    else:
        vector, converged = _iterative_limit(table, n)
    transient = np.ones(n, dtype=bool)
    for c in classes:
        transient[c] = False
    vector[transient] = 0.0 if converged else vector[transient]
    vector = vector / vector.sum()

    regions = []
    for r in range(board.regions):
        cells = np.flatnonzero(board.region == r)
        mine = [k for k, c in enumerate(classes) if board.region[c[0]] == r]
        sub = np.where(board.region == r, vector, 0.0)
        regions.append(RegionStationary(
            region=r, cells=cells, status=_status([periods[k] for k in mine]), closed=len(mine),
            period=max((periods[k] for k in mine), default=1), vector=sub / sub.sum(),
        ))
    status = _status(list(periods))
    message = _message(status, classes, periods, int(transient.sum()), board.regions)
    if not converged:
        message += f" (power iteration stopped after {MAX_ITERATIONS} steps)"
    return Stationary(vector=vector, status=status, message=message, classes=classes,
                      periods=periods, transient=transient, regions=tuple(regions),
                      converged=converged)
