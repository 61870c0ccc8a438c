"""The stationary distribution of a ghost model's chain: where beliefs end up with no readings.

The map of this module
----------------------
- :func:`stationary_distribution` -- ``(model, board)`` -> :class:`Stationary`: the vector, a
  status (``unique``, ``reducible`` or ``periodic``), a one-line explanation, how it was
  computed, and the same per connected region of the board (:class:`RegionStationary`).
- :func:`strong_components`, :func:`closed_classes`, :func:`class_period` -- the chain's
  communicating classes, which are closed, and their periods (:mod:`.classes`).
- :func:`gth_stationary` -- one dense irreducible matrix's stationary vector by state
  reduction (:mod:`.reduction`, which also does the sparse case).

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

How it is computed, exactly at any size
---------------------------------------
The vector is always the one the game's prior leads to: the long-run time average of
``elapse`` from the uniform prior, with no readings (the plain limit when the chain is
aperiodic). It is ``sum_C w_C pi_C`` over the closed classes ``C``, where ``pi_C`` solves
``pi = pi T`` on ``C`` and ``w_C`` is the probability that a ghost started uniformly ends up
in ``C``. By structure, never by board size:

1. The classes, closed or not, in time linear in the moves (:mod:`.classes`); each closed
   class's period from breadth-first levels (1 at once where a ghost can stay put).
2. Each closed class's ``pi_C`` by state reduction (Grassmann-Taksar-Heyman), which never
   subtracts: accurate to rounding however nearly reducible the chain (``clockwise:p=0.9``
   on ``maze`` has a second eigenvalue of ``1 - 5e-15``; a linear solve of
   ``pi (T - I) = 0`` is off by 6e-3 there, and by 0.5 in total variation on a maze of
   1,883 cells, with a residual of 1e-16). Small classes are one dense front; large ones are
   cut along grid lines (nested dissection, :mod:`.reduction`): ``O(n^1.5)`` work and
   ``O(n log n)`` memory on a room of ``n`` cells, less on a maze.
3. ``w_C`` by the same elimination with the closed classes as sinks: each transient cell's
   mass leaves along its row of the censored chain, and no subtraction makes the result
   depend on how small a leak out of a nearly closed set is.

Before any work the elimination's memory and time are estimated from its fronts: over the
memory budget (:mod:`ghostbusters.budget`) or :data:`MAX_SECONDS` it is refused with both
numbers, never run for hours nor answered approximately without saying so.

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

from ghostbusters import budget
from ghostbusters.analysis import classes as cls
from ghostbusters.analysis import reduction
from ghostbusters.board import Board
from ghostbusters.errors import GhostbustersError
from ghostbusters.models.ghosts import REVERSE, GhostModel, Transition

#: Eliminations estimated to take longer than this many seconds are refused (with the
#: estimate) rather than run unguarded.
MAX_SECONDS = 1800.0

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
    converged : always True: the vector is exact to rounding (kept for callers that ask).
    method : how the vector was computed (one line).
    """

    vector: np.ndarray
    status: str
    message: str
    classes: tuple[np.ndarray, ...]
    periods: tuple[int, ...]
    transient: np.ndarray
    regions: tuple[RegionStationary, ...]
    converged: bool = True
    method: str = ""

    @property
    def unique(self) -> bool:
        return self.status == UNIQUE

    @property
    def reducible(self) -> bool:
        return len(self.classes) > 1

    @property
    def periodic(self) -> bool:
        return any(p > 1 for p in self.periods)


def _edges(table: Transition) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The moves with positive probability, as (source, target, probability) arrays, and
    whether the move back has positive probability too (the reverse of a move is a move)."""
    n = table.probs.shape[0]
    keep = table.probs > 0
    src = np.broadcast_to(np.arange(n)[:, None], keep.shape)[keep]
    dst = table.succ[keep]
    back = REVERSE[np.broadcast_to(np.arange(5), keep.shape)[keep]]
    return src, dst, table.probs[keep], table.probs[dst, back] > 0


def strong_components(n: int, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """(n,) a component label per node of the directed graph ``src -> dst`` (linear time,
    vectorised: :func:`ghostbusters.analysis.classes.strong_components`)."""
    return cls.strong_components(n, src, dst)


def _class_labels(n: int, src: np.ndarray, dst: np.ndarray, paired: np.ndarray | None = None
                  ) -> tuple[np.ndarray, int]:
    """(n,) each state's closed class, numbered by lowest state, or -1 (transient); and the
    number of closed classes."""
    comp = cls.strong_components(n, src, dst, paired)
    closed = cls.closed_components(comp, src, dst)
    first = np.full(n, n, dtype=np.int64)
    np.minimum.at(first, comp[closed], np.flatnonzero(closed))
    firsts = cls.unique(first[comp[closed]])
    rank = np.full(n + 1, -1, dtype=np.int64)
    rank[firsts] = np.arange(firsts.size)
    label = np.full(n, -1, dtype=np.int64)
    label[closed] = rank[first[comp[closed]]]
    return label, int(firsts.size)


def _split(label: np.ndarray, count: int) -> tuple[np.ndarray, ...]:
    """The cells of each class, lowest first."""
    order = np.argsort(label, kind="stable")
    order = order[label[order] >= 0]
    sizes = np.bincount(label[order], minlength=count)
    return tuple(np.split(order, np.cumsum(sizes)[:-1])) if count else ()


def closed_classes(n: int, src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, ...]:
    """The closed communicating classes (no edge leaves them), ordered by lowest cell."""
    return _split(*_class_labels(n, np.asarray(src), np.asarray(dst)))


def class_period(cells: np.ndarray, src: np.ndarray, dst: np.ndarray, n: int) -> int:
    """The period of a closed communicating class: the gcd of ``level(u) + 1 - level(v)``
    over its edges, with levels the breadth-first distances from one of its cells."""
    label = np.full(n, -1, dtype=np.int64)
    label[cells] = 0
    return int(cls.periods(label, np.asarray(src), np.asarray(dst), 1)[0])


def gth_stationary(p: np.ndarray) -> np.ndarray:
    """The stationary distribution of an irreducible stochastic matrix ``p`` (rows sum to 1)
    by Grassmann-Taksar-Heyman state reduction (dense; see :mod:`.reduction` for why it is
    accurate to a few ulps however close the chain is to reducible). ``O(m^3)`` flops."""
    return reduction.dense_stationary(p)


def _guard(plans: list[reduction.Plan], what: str) -> None:
    """Refuse eliminations over the memory budget or :data:`MAX_SECONDS`."""
    need = max((p.bytes for p in plans), default=0.0)
    budget.require(need, f"the exact stationary distribution of {what}")
    seconds = sum(p.seconds for p in plans)
    if seconds > MAX_SECONDS:
        raise GhostbustersError(
            f"the exact stationary distribution of {what} would take about "
            f"{_duration(seconds)} (state reduction, {budget.human(need)}), over the limit of "
            f"{_duration(MAX_SECONDS)}; refused: no method here gives a bounded answer faster")


def _duration(seconds: float) -> str:
    return f"{seconds:,.0f} s" if seconds < 120 else f"{seconds / 60:,.0f} minutes"


def _class_vectors(board: Board, label: np.ndarray, count: int, src: np.ndarray,
                   dst: np.ndarray, prob: np.ndarray, what: str
                   ) -> tuple[np.ndarray, np.ndarray, list[reduction.Plan]]:
    """(n,) each closed class's stationary vector (summing to 1 on the class, 0 elsewhere),
    and the mass a uniform start (one unit per cell) leaves in each class."""
    n = board.n
    # Planning itself holds the moves in several forms: refuse before it if even that is over.
    budget.require(reduction.BYTES_PER_LABEL * (n + count), f"the exact stationary distribution "
                   f"of {what} (planning its state reduction)")
    inside = label[src] >= 0
    last = np.full(count, -1, dtype=np.int64)
    np.maximum.at(last, label[label >= 0], np.flatnonzero(label >= 0))
    cells = np.flatnonzero(label >= 0)
    cells = cells[cells != last[label[cells]]]
    plans = [reduction.plan(cells, label[cells], board.xy, src[inside], dst[inside], n)]
    transient = np.flatnonzero(label < 0)
    if transient.size:
        out = label[src] < 0
        sink = np.where(label[dst[out]] >= 0, n + label[dst[out]], dst[out])
        _, group = np.unique(board.region[transient], return_inverse=True)
        plans.append(reduction.plan(transient, group, board.xy, src[out], sink, n + count))
    _guard(plans, what)
    pi = reduction.stationary_vectors(plans[0], src[inside], dst[inside], prob[inside], last)
    pi[label < 0] = 0.0
    total = np.bincount(label[label >= 0], weights=pi[label >= 0], minlength=count)
    pi[label >= 0] /= total[label[label >= 0]]
    mass = np.bincount(label[label >= 0], minlength=count).astype(np.float64)
    if transient.size:
        start = np.zeros(n + count)
        start[transient] = 1.0
        mass += reduction.absorbed_mass(plans[1], src[out], sink, prob[out], start)[n:]
    return pi, mass, plans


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
        For a model whose motion depends on the other ghosts (it has no one-ghost chain), or
        an elimination over the memory budget or :data:`MAX_SECONDS` (with the estimate).
    """
    if model.uses_context:
        raise GhostbustersError(
            f"ghost model {model.spec()} depends on the other ghosts: a single ghost's moves "
            "are not a Markov chain on the cells, so it has no stationary distribution here"
        )
    n = board.n
    src, dst, prob, paired = _edges(model.table(board))
    label, count = _class_labels(n, src, dst, paired)
    period = cls.periods(label, src, dst, count)
    moves = src != dst  # state reduction never reads a move that stays put
    src, dst, prob = src[moves], dst[moves], prob[moves]
    what = f"{model.spec()} on {board.name}"
    pi, mass, plans = _class_vectors(board, label, count, src, dst, prob, what)
    in_class = label >= 0
    vector = np.zeros(n)
    vector[in_class] = pi[in_class] * mass[label[in_class]] / n
    vector /= vector.sum()
    transient = ~in_class

    first = np.full(count, n, dtype=np.int64)
    np.minimum.at(first, label[in_class], np.flatnonzero(in_class))
    class_region = board.region[first]
    closed = np.bincount(class_region, minlength=board.regions)
    top = np.ones(board.regions, dtype=np.int64)
    np.maximum.at(top, class_region, period)
    regions = []
    for r in range(board.regions):
        cells = np.flatnonzero(board.region == r)
        sub = np.where(board.region == r, vector, 0.0)
        status = REDUCIBLE if closed[r] > 1 else PERIODIC if top[r] > 1 else UNIQUE
        regions.append(RegionStationary(region=r, cells=cells, status=status,
                                        closed=int(closed[r]), period=int(top[r]),
                                        vector=sub / sub.sum()))
    classes = _split(label, count)
    periods = tuple(int(p) for p in period)
    status = _status(list(periods))
    message = _message(status, classes, periods, int(transient.sum()), board.regions)
    fronts = sum(p.parent.size for p in plans)
    method = (f"exact state reduction (GTH, no subtractions): {fronts:,} front(s) for "
              f"{count:,} closed class(es)" + (f" and {int(transient.sum()):,} transient cell(s)"
                                               if transient.any() else ""))
    return Stationary(vector=vector, status=status, message=message, classes=classes,
                      periods=periods, transient=transient, regions=tuple(regions),
                      converged=True, method=method)
