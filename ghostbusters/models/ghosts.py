"""Ghost motion models: one object each, sampled by the game and read as probabilities by inference.

The map of this module
----------------------
- :class:`GhostModel` -- the shared interface, a frozen dataclass whose fields are the
  model's parameters (its ``spec()``, table keys and records come from them). ``move_probs``
  gives ``P(move | cell, context)`` over the five moves of the board's neighbour table for
  many cells at once; ``sample`` draws from exactly those probabilities; cell-only models
  also give a :class:`Transition` table built once per board.
- :class:`Transition` -- the sparse table of a cell-only model: successors and probabilities
  per cell (every row sums to 1), plus the predecessor form that makes one filtering step a
  gather and a sum.
- The models: :class:`Clockwise` (default), :class:`RandomWalk`, :class:`Stationary`,
  :class:`Dispersing` (depends on the other ghosts), :class:`GoSouth`.
- :func:`draw_from_cdf` -- the one categorical sampler (inverse CDF, one uniform per row),
  used by the ghosts, the sensors and the particle filters.
- :data:`GHOST_MODELS` and :func:`make_ghost_model` -- the registry (entry-point group
  ``ghostbusters.ghosts``), by name, with parameters as ``name:key=value,...`` (e.g.
  ``clockwise:p=0.9``, or ``clockwise:0.9``), or ``path/to/file.py:Class[:options]``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import cached_property
from typing import Any, ClassVar, cast

import numpy as np

from ghostbusters import kernels
from ghostbusters.board import DELTAS, LARGE_BOARD, Board
from ghostbusters.errors import GhostbustersError
from ghostbusters.registry import Registry, build, format_spec, parameters_of, table_key
from ghostbusters.tables import freeze, frozen_rows
from ghostbusters.values import elide

#: Boards from this many cells step by the raster stencil when their cells allow it.
STENCIL_CELLS = 4096
#: Cells whose neighbours :attr:`Transition._raster` checks at once.
RASTER_BLOCK = 1 << 15

#: The move that undoes each move (Stop, North, South, East, West).
REVERSE = np.array([0, 2, 1, 4, 3])


@dataclass(frozen=True, eq=False)
class Transition:
    """The transition table of a cell-only model on one board.

    Attributes
    ----------
    probs : (n, 5) float, ``P(move | cell)``; zero on walls; every row sums to 1.
    neighbours : the board's ``(n, 5)`` neighbour table (shared, not copied).

    Derived from those two on first use (a command builds only what it reads: a snapshot of
    a million cells at turn 0 needs ``probs`` alone), then kept:

    - ``pred`` : (n, 5) int32, for each cell ``j`` the cell that enters ``j`` by move ``k``
      (its neighbour in the reverse direction), or ``n`` (a padding index) where a wall is.
    - ``pred_probs`` : (n, 5) float, the probability of that predecessor's move into ``j``.
    - ``succ`` : (n, 5) int, the cell each move leads to (the cell itself where a wall blocks).
    - ``cdf`` : (n, 5) float, the running sum of ``probs`` along the moves (:meth:`draw`
      samples a few cells without it).

    ``pred`` and ``pred_probs`` are laid out in Fortran order, as they always have been
    (einsum's sums follow the layout, and results stay bit for bit the same).
    """

    probs: np.ndarray
    neighbours: np.ndarray

    @classmethod
    def build(cls, board: Board, probs: np.ndarray) -> Transition:
        return cls(probs=freeze(probs), neighbours=board.neighbours)

    def _column(self, k: int, cells: slice | np.ndarray = slice(None)
                ) -> tuple[np.ndarray, np.ndarray]:
        """Move ``k``'s columns of ``pred`` and ``pred_probs``, at ``cells`` (made now unless
        the tables are built)."""
        if "pred_probs" in self.__dict__:
            return self.pred[cells, k], self.pred_probs[cells, k]
        entering = np.ascontiguousarray(self.neighbours[cells, REVERSE[k]])
        n = self.probs.shape[0]
        wall = entering < 0
        # Grid moves are reversible, so the cell that enters j by move k is j's neighbour in
        # the reverse direction; this turns a step into a gather (no scatter-add).
        pred = np.where(wall, n, entering)
        probs = self.probs.ravel().take(np.where(wall, 0, entering) * 5 + k)
        probs[wall] = 0.0
        return pred, probs

    @cached_property
    def pred(self) -> np.ndarray:
        pred = np.empty((self.probs.shape[0], 5), dtype=np.int32, order="F")
        for k in range(5):  # a column at a time: no (n, 5) temporaries; cells fit int32
            pred[:, k] = self._column(k)[0]
        return freeze(pred)

    @cached_property
    def pred_probs(self) -> np.ndarray:
        out = np.empty((self.probs.shape[0], 5), order="F")
        for k in range(5):
            out[:, k] = self._column(k)[1]
        return freeze(out)

    @cached_property
    def succ(self) -> np.ndarray:
        nbrs = self.neighbours
        return freeze(np.where(nbrs >= 0, nbrs, np.arange(nbrs.shape[0])[:, None]))

    @cached_property
    def cdf(self) -> np.ndarray:
        return freeze(np.cumsum(self.probs, axis=1))

    def draw(self, cells: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(m,) the next cell of a ghost on each of ``cells``, drawn from its row of ``probs``
        with the next ``m`` uniforms of ``rng`` (:meth:`draw_with`)."""
        return self.draw_with(cells, rng.random(len(cells)))

    def draw_with(self, cells: np.ndarray, u: np.ndarray) -> np.ndarray:
        """:meth:`draw` with the uniforms ``u`` (one per cell) given.

        The same draw as ``succ[cells, pick(cdf[cells], u)]`` (a running sum along a row is
        the same numbers whether or not other rows are summed with it), on a large board
        without building ``cdf`` and ``succ`` for every cell.
        """
        if self.probs.shape[0] < LARGE_BOARD:  # small tables: cheaper to gather from
            nxt: np.ndarray = self.succ[cells, pick(self.cdf[cells], u)]
            return nxt
        moves = pick(np.cumsum(self.probs[cells], axis=1), u)
        nxt = self.neighbours[cells, moves]
        return np.where(nxt >= 0, nxt, cells)

    def elapse(self, belief: np.ndarray) -> np.ndarray:
        """One step of the forward algorithm: ``B'(j) = sum_i P(j | i) B(i)``.

        ``belief`` is ``(..., n)``; the result has the same shape.
        """
        padded = np.concatenate([belief, np.zeros(belief.shape[:-1] + (1,))], axis=-1)
        return self.elapse_padded(padded)

    def elapse_padded(self, padded: np.ndarray) -> np.ndarray:
        """:meth:`elapse` of ``(..., n + 1)`` beliefs whose last entry is 0 (no copy made).

        The sum runs on one of the table's two back ends, each chosen once for the board
        (:meth:`_numpy_step`, :meth:`_compiled_step`): the compiled one whenever the kernels
        are loaded and the work is worth it (:func:`kernels.worth`), with exactly the same
        numbers as numpy's.
        """
        rows = padded.reshape(-1, padded.shape[-1])
        if kernels.worth(rows.size) and rows.dtype == np.float64:
            step = self._compiled_step
        else:
            step = self._numpy_step
        return step(rows).reshape(padded.shape[:-1] + (-1,))

    @cached_property
    def _numpy_step(self) -> Callable[[np.ndarray], np.ndarray]:
        """numpy's back end for this board: one einsum over the predecessor table on boards
        of fewer than 4,096 cells; beyond, the raster stencil of slices where the cells fill a
        rectangle, else five 1-D gathers a row."""
        if self.probs.shape[0] < 4096:
            return self._einsum_step
        if self._stencil is not None:
            return self._stencil_elapse
        return self._gather_step

    @cached_property
    def _compiled_step(self) -> Callable[[np.ndarray], np.ndarray]:
        """The compiled back end: a 5-point stencil on a large board whose cells fill a
        rectangle, else one gather pass over the cells."""
        stencil = self._stencil

        def step(rows: np.ndarray) -> np.ndarray:
            out = np.empty((rows.shape[0], rows.shape[1] - 1))
            if stencil is not None:
                kernels.stencil_elapse(rows, *stencil, out)
            else:
                kernels.gather_elapse(rows, self.pred, self.pred_probs, out)
            return out

        return step

    def _einsum_step(self, rows: np.ndarray) -> np.ndarray:
        out: np.ndarray = np.einsum("gjk,jk->gj", rows.take(self.pred, axis=1), self.pred_probs)
        return out

    def _gather_step(self, rows: np.ndarray) -> np.ndarray:
        """A move at a time: five 1-D gathers per row, summed in the order of k as einsum
        sums them (and the kernels do), with no (n, 5) temporary."""
        pred, pred_probs = self.pred, self.pred_probs
        out = np.empty((rows.shape[0], rows.shape[1] - 1))
        term = np.empty(rows.shape[1] - 1)
        for r, acc in zip(rows, out):
            np.multiply(pred_probs[:, 0], r.take(pred[:, 0]), out=acc)
            for k in range(1, 5):
                np.multiply(pred_probs[:, k], r.take(pred[:, k]), out=term)
                acc += term
        return out

    @cached_property
    def _stencil(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The runs of :func:`kernels.stencil_elapse`, or None (small boards, cells that are
        not a raster, short runs). Made a move at a time, without ``pred`` or ``pred_probs``
        (60 MB on a million cells)."""
        n = self.probs.shape[0]
        if n < STENCIL_CELLS:
            return None
        raster = self._raster
        runs = (self._raster_runs(raster) if raster is not None
                else kernels.stencil_runs_of(self._column, n))
        # Runs pay off when they are long (rooms), not when every cell differs (mazes).
        return runs if runs is not None and runs[0].size * 8 < n else None

    @cached_property
    def _raster(self) -> tuple[tuple[int, np.ndarray], ...] | None:
        """For a board whose cells fill a rectangle in raster order: per move ``k``, the fixed
        offset ``o`` of the cell that enters ``j`` by it (``j + o``) and which cells have one;
        None on small boards and boards that are not a raster (found from the neighbour
        table alone)."""
        n = self.probs.shape[0]
        if n < STENCIL_CELLS:
            return None
        valid = np.empty((5, n), dtype=bool)
        offsets: list[int | None] = [None] * 5
        # A block of rows at a time, so that the five columns are read from the cache.
        for a in range(0, n, RASTER_BLOCK):
            rows = self.neighbours[a:a + RASTER_BLOCK]
            j = np.arange(a, a + rows.shape[0])
            for k in range(5):
                entering = rows[:, REVERSE[k]]
                has = valid[k, a:a + rows.shape[0]]
                np.greater_equal(entering, 0, out=has)
                if has.any():
                    delta = entering - j
                    if offsets[k] is None:
                        offsets[k] = int(delta[np.argmax(has)])
                    if ((delta != offsets[k]) & has).any():
                        return None
        return tuple((o or 0, valid[k]) for k, o in enumerate(offsets))

    def _raster_runs(self, raster: tuple[tuple[int, np.ndarray], ...]
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`kernels.stencil_runs` on a raster board (:attr:`_raster`), a move at a time:
        ``pred_probs``'s column of move ``k`` is ``probs``'s one offset away (0 where no cell
        enters), so no gather is needed."""
        n = self.probs.shape[0]
        change = np.zeros(max(n - 1, 0), dtype=bool)
        column = np.zeros(n)  # one column at a time: no (n, 5) table
        for k, (o, valid) in enumerate(raster):
            lo, hi = max(0, -o), min(n, n - o)
            column.fill(0.0)
            np.copyto(column[lo:hi], self.probs[lo + o:hi + o, k], where=valid[lo:hi])
            change |= column[1:] != column[:-1]
        starts = np.concatenate([[0], np.flatnonzero(change) + 1, [n]]).astype(np.int64)
        first = starts[:-1]
        coeffs = np.zeros((first.size, 5))
        offsets = np.zeros(5, dtype=np.int64)
        for k, (o, valid) in enumerate(raster):
            has = valid[first]
            coeffs[has, k] = self.probs[first[has] + o, k]
            offsets[k] = o
        return starts, coeffs, np.where(coeffs != 0, offsets[None, :], 0).astype(np.int64)

    def _stencil_elapse(self, rows: np.ndarray) -> np.ndarray:
        """The raster stencil in numpy: per move, the run probabilities laid out per cell times
        the beliefs one fixed offset away (a slice, no gather), added in the order of k. Where
        a move has probability 0 its term is ``0 * belief``, the 0 the gather adds; cells
        whose predecessor would fall off the board have probability 0 for that move."""
        # Chosen by elapse only when there is a stencil.
        starts, coeffs, offs = cast("tuple[np.ndarray, np.ndarray, np.ndarray]", self._stencil)
        n = rows.shape[1] - 1
        lengths = np.diff(starts)
        out = np.zeros((rows.shape[0], n))
        for k in range(5):
            used = coeffs[:, k] != 0
            if not used.any():
                continue
            o = int(offs[used, k][0])
            lo, hi = max(0, -o), min(n, n - o)
            coef = np.repeat(coeffs[:, k], lengths)[lo:hi]
            for r, acc in zip(rows, out):
                acc[lo:hi] += coef * r[lo + o:hi + o]
        return out

    def matrix(self) -> np.ndarray:
        """The dense ``(n, n)`` matrix ``T[i, j] = P(j | i)`` (for tests and small boards)."""
        n = self.succ.shape[0]
        t = np.zeros((n, n))
        np.add.at(t, (np.repeat(np.arange(n), 5), self.succ.ravel()), self.probs.ravel())
        return t


def sample_moves(probs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Draw one move index per row of ``probs`` (``(m, 5)``), exactly from those rows."""
    return draw_from_cdf(np.cumsum(probs, axis=1), rng)


def draw_from_cdf(cdf: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One index per row of ``cdf``, the running sums of a distribution along each row.

    The one categorical sampler of the package: one uniform draw per row, scaled by the row's
    total (rows need not be normalised, only have a positive total).
    """
    return pick(cdf, rng.random(len(cdf)))


def pick(cdf: np.ndarray, u: np.ndarray) -> np.ndarray:
    """:func:`draw_from_cdf` with the uniforms ``u`` (one per row) given: the first entry of
    each row above ``u`` times the row's total (0 in the one case where none is, ``u * total``
    rounding up to the total). Every draw of a move or a reading is this."""
    # The first entry whose cumulative sum exceeds u * total always has positive probability.
    picked: np.ndarray = (cdf > (u * cdf[..., -1])[..., None]).argmax(axis=-1)
    return picked


@dataclass(frozen=True)
class GhostModel(ABC):
    """How a ghost moves: ``P(next cell | cell, Pacman's cell, the other ghosts' cells)``.

    The five moves are those of :data:`ghostbusters.board.MOVES` and of the board's neighbour
    table; a move into a wall always has probability 0 and every row sums to 1.

    A model is a frozen dataclass whose fields are its parameters (``p: float = 0.8``):
    :meth:`params`, :meth:`spec`, the keys of its tables in a board's cache, game records and
    the grader's wire are all derived from them, so two models with different parameters
    never share a table. A subclass that takes parameters declares them as fields (it is
    decorated ``@dataclass(frozen=True)``); one that keeps them in attributes of its own is
    refused (:meth:`params`).
    """

    #: The registry name.
    name: ClassVar[str]
    #: True when the motion depends on the other ghosts' cells (or Pacman's).
    uses_context: ClassVar[bool] = False
    #: The option a bare value in a spec sets (``clockwise:0.9``), if any.
    positional: ClassVar[str | None] = None

    def params(self) -> dict[str, Any]:
        """The model's parameters: its fields (for records, reports and cache keys)."""
        return parameters_of(self, "ghost model")

    def spec(self) -> str:
        """A string that :func:`make_ghost_model` turns back into this model."""
        return format_spec(self.name, self.params())

    @abstractmethod
    def cell_probs(self, board: Board) -> np.ndarray:
        """(n, 5) ``P(move | cell)`` for every cell, without context.

        For context-dependent models this is the approximation used by a filter that tracks
        one ghost without knowing where the others are.
        """

    def move_probs(
        self,
        board: Board,
        cells: np.ndarray,
        pacman: int | None = None,
        others: np.ndarray | None = None,
    ) -> np.ndarray:
        """(m, 5) ``P(move | cell, context)`` for ``m`` cells at once.

        Parameters
        ----------
        cells : (m,) cell indices.
        pacman : Pacman's cell when the ghosts move.
        others : (m, k) the other ghosts' cells for each row, ``-1`` for a captured ghost.
        """
        probs: np.ndarray = self.table(board).probs[cells]
        return probs

    def table(self, board: Board) -> Transition:
        """The :class:`Transition` table of :meth:`cell_probs`, built once per board."""
        return board.tables.get(self._transition_key,
                                lambda: Transition.build(board, self._probs_table(board)))

    @cached_property
    def _transition_key(self) -> tuple[Any, ...]:
        return self.table_key("transition")

    def _probs_table(self, board: Board) -> np.ndarray:
        """:meth:`cell_probs` as the float64 table of :meth:`table` (a model that computes
        it in blocks writes it straight into frozen memory)."""
        return np.asarray(self.cell_probs(board), dtype=np.float64)

    def table_key(self, what: str) -> tuple[Any, ...]:
        """The key of a table derived from this model in a board's tables (its class and
        its parameters: :func:`parameters_of`)."""
        return table_key(self, what)

    def sample(
        self,
        board: Board,
        cells: np.ndarray,
        rng: np.random.Generator,
        pacman: int | None = None,
        others: np.ndarray | None = None,
    ) -> np.ndarray:
        """(m,) next cells, each drawn from :meth:`move_probs` for its row with the next ``m``
        uniforms of ``rng`` (:meth:`sample_with`)."""
        cells = np.asarray(cells)
        return self.sample_with(board, cells, rng.random(len(cells)), pacman, others)

    def sample_with(
        self,
        board: Board,
        cells: np.ndarray,
        u: np.ndarray,
        pacman: int | None = None,
        others: np.ndarray | None = None,
    ) -> np.ndarray:
        """:meth:`sample` with the uniforms ``u`` (one per cell) given: the game's draw."""
        cells = np.asarray(cells)
        if self.uses_context:
            moves = pick(np.cumsum(self.move_probs(board, cells, pacman, others), axis=1), u)
            nxt = board.neighbours[cells, moves]
            return np.where(nxt >= 0, nxt, cells)
        return self.table(board).draw_with(cells, u)


def _legal(board: Board) -> np.ndarray:
    return board.neighbours >= 0


#: Cells whose move probabilities are computed at once: a million cells' (n, 5) float
#: temporaries never exist together, and each block's stay in the cache.
BLOCK = 16_384


def _blocks(n: int) -> list[slice]:
    return [slice(a, min(n, a + BLOCK)) for a in range(0, n, BLOCK)]


def _row_count(mask: np.ndarray) -> np.ndarray:
    """(m, 1) int64, the True entries of each row (a column at a time: exact, and faster
    than a reduction along five entries)."""
    count = mask[:, 0].astype(np.int64)
    for k in range(1, mask.shape[1]):
        count += mask[:, k]
    return count[:, None]


def _row_max(a: np.ndarray) -> np.ndarray:
    """(m, 1) the largest entry of each row (a column at a time; a maximum is exact)."""
    top = a[:, 0].copy()
    for k in range(1, a.shape[1]):
        np.maximum(top, a[:, k], out=top)
    probs: np.ndarray = top[:, None]
    return probs


def _uniform(legal: np.ndarray) -> np.ndarray:
    probs: np.ndarray = legal / _row_count(legal)
    return probs


def _best_share(score: np.ndarray, legal: np.ndarray) -> np.ndarray:
    """Equal shares among the legal moves of highest score (ties split evenly)."""
    s = np.where(legal, score, -np.inf)
    # Within 1e-9 of the row's best: np.isclose(s, top, rtol=0, atol=1e-9), written out.
    best = (np.abs(s - _row_max(s)) <= 1e-9) & legal
    probs: np.ndarray = best / _row_count(best)
    return probs


@dataclass(frozen=True)
class BiasedModel(GhostModel):
    """A model that follows a bias with probability ``p`` and moves at random otherwise."""

    p: float = 0.8
    positional = "p"

    def __post_init__(self) -> None:
        p = self.p
        if isinstance(p, bool) or not isinstance(p, int | float) or not 0.0 <= p <= 1.0:
            raise GhostbustersError(f"ghost model {self.name}: p must be a number in [0, 1], "
                                    f"got {elide(repr(p))}")
        object.__setattr__(self, "p", float(p))


@dataclass(frozen=True)
class RandomWalk(GhostModel):
    """Uniform over the legal moves, Stop included."""

    name = "random"

    def cell_probs(self, board: Board) -> np.ndarray:
        return _uniform(_legal(board))


@dataclass(frozen=True)
class Stationary(GhostModel):
    """Never moves."""

    name = "stationary"

    def cell_probs(self, board: Board) -> np.ndarray:
        probs = np.zeros((board.n, 5))
        probs[:, 0] = 1.0
        return probs


@dataclass(frozen=True)
class Clockwise(BiasedModel):
    """The lecture's Ghostbusters HMM: usually move clockwise, sometimes at random.

    With probability ``p`` the ghost takes the legal move closest to the clockwise tangent;
    otherwise (probability ``1 - p``) it picks uniformly among its legal moves, Stop included.

    The tangent, precisely: let ``c`` be the mean ``(x, y)`` of the cells of the ghost's
    connected region and ``r = (x, y) - c`` the cell's offset from it, with ``y`` pointing up
    the screen. The clockwise tangent is ``t = (r_y, -r_x)``, ``r`` turned a quarter turn
    clockwise as seen on screen (above the centre it points east, right of it south). The
    moves closest to ``t`` are the legal non-Stop moves ``m`` maximising ``m . t``; ties (and
    the centre itself, where ``t = 0``) share ``p`` evenly, and a cell with no legal move gives
    ``p`` to Stop.
    """

    name = "clockwise"

    def tangent(self, board: Board, cells: slice | np.ndarray = slice(None)) -> np.ndarray:
        """(n, 2) the clockwise tangent ``t`` at every cell (see the class docstring), or at
        ``cells`` only."""
        r = board.xy[cells].astype(np.float64) - self._centres(board)[board.region[cells]]
        return np.stack([r[:, 1], -r[:, 0]], axis=1)

    @staticmethod
    def _centres(board: Board) -> np.ndarray:
        """(regions, 2) the mean ``(x, y)`` of each region's cells (once per board)."""
        def make() -> np.ndarray:
            counts = np.bincount(board.region)
            return np.stack([np.bincount(board.region, weights=board.xy[:, d]) / counts
                             for d in (0, 1)], axis=1)

        return board.tables.get(("board", "region-centres"), make)

    def cell_probs(self, board: Board) -> np.ndarray:
        probs = np.empty((board.n, 5))
        for cells, block in zip(_blocks(board.n), self._prob_blocks(board)):
            probs[cells] = block
        return probs

    def _prob_blocks(self, board: Board) -> Iterator[np.ndarray]:
        """:meth:`cell_probs` a block of cells at a time.

        A cell's row depends only on which moves are legal and which of them are closest to
        the tangent, ten bits: each block finds those bits a move at a time, on ``(m,)``
        arrays, and reads its rows from the table of every combination (:meth:`_rows`), the
        same arithmetic on the same booleans. The scores are those of ``tangent @ DELTAS.T``:
        each is one coordinate of the tangent times 1 or -1 (the other term is 0).
        """
        legal = _legal(board)
        table = self._rows()
        centres = self._centres(board)
        for cells in _blocks(board.n):
            lg = legal[cells]
            region = board.region[cells]
            rx = board.xy[cells, 0].astype(np.float64) - centres[region, 0]
            ry = board.xy[cells, 1].astype(np.float64) - centres[region, 1]
            tx, ty = ry, -rx  # the tangent
            stuck = ~(lg[:, 1] | lg[:, 2] | lg[:, 3] | lg[:, 4])
            scores = [np.where(stuck, 0.0, -np.inf)]  # Stop counts only when stuck
            for k in range(1, 5):
                dx, dy = (float(d) for d in DELTAS[k])
                scores.append(np.where(lg[:, k], tx * dx + ty * dy, -np.inf))
            top = scores[0].copy()
            for k in range(1, 5):
                np.maximum(top, scores[k], out=top)
            code = np.zeros(lg.shape[0], dtype=np.intp)
            for k in range(5):
                best = np.abs(scores[k] - top) <= 1e-9  # np.isclose(atol=1e-9), as _best_share
                code |= (lg[:, k].astype(np.intp) << k) | (best.astype(np.intp) << (5 + k))
            yield table[code]

    def _rows(self) -> np.ndarray:
        """(1024, 5) the row of every combination: code ``sum_k legal_k 2^k + best_k 2^(5+k)``
        (codes no cell has hold junk)."""
        bits = (np.arange(1024)[:, None] >> np.arange(10)[None, :]) & 1
        legal, best = bits[:, :5].astype(bool), bits[:, 5:].astype(bool) & bits[:, :5].astype(bool)
        with np.errstate(divide="ignore", invalid="ignore"):
            probs: np.ndarray = self.p * (best / _row_count(best)) + (1 - self.p) * _uniform(legal)
            return probs

    def _probs_table(self, board: Board) -> np.ndarray:
        if type(self).cell_probs is not Clockwise.cell_probs:  # a subclass's own numbers
            return super()._probs_table(board)
        return frozen_rows((board.n, 5), np.float64, self._prob_blocks(board))


@dataclass(frozen=True)
class GoSouth(BiasedModel):
    """A test model: with probability ``p`` move South when it can, otherwise at random."""

    name = "gosouth"

    def cell_probs(self, board: Board) -> np.ndarray:
        legal = _legal(board)
        south = np.zeros_like(legal)
        south[:, 2] = legal[:, 2]
        south[~legal[:, 2], 0] = True  # blocked: the biased part stays put
        probs: np.ndarray = self.p * south + (1 - self.p) * _uniform(legal)
        return probs


@dataclass(frozen=True)
class Dispersing(BiasedModel):
    """Moves away from the other ghosts.

    With probability ``p`` (default 0.5) the ghost takes the legal move (Stop included) that
    maximises the sum of Manhattan distances from its next cell to the other living ghosts
    (ties split evenly); otherwise it moves uniformly at random. Its motion depends on the
    other ghosts, so only a joint filter tracks it exactly; :meth:`cell_probs`, what a filter
    of one ghost must assume, is the random walk.
    """

    p: float = 0.5
    name = "dispersing"
    uses_context = True

    def cell_probs(self, board: Board) -> np.ndarray:
        return _uniform(_legal(board))

    def move_probs(
        self,
        board: Board,
        cells: np.ndarray,
        pacman: int | None = None,
        others: np.ndarray | None = None,
    ) -> np.ndarray:
        cells = np.asarray(cells)
        legal = board.neighbours[cells] >= 0
        uniform = _uniform(legal)
        if others is None or others.shape[-1] == 0:
            return uniform
        nxt = np.where(legal, board.neighbours[cells], cells[:, None])  # (m, 5)
        alive = others >= 0  # (m, k)
        oxy = board.xy[np.maximum(others, 0)]  # (m, k, 2)
        dist = np.abs(board.xy[nxt][:, :, None, :] - oxy[:, None, :, :]).sum(axis=-1)
        score = (dist * alive[:, None, :]).sum(axis=-1).astype(np.float64)
        probs: np.ndarray = self.p * _best_share(score, legal) + (1 - self.p) * uniform
        return probs


#: The ghost models by name (entry-point group ``ghostbusters.ghosts``).
GHOST_MODELS = Registry("ghost model", "ghostbusters.ghosts", base=GhostModel)
for _model in (Clockwise, RandomWalk, Stationary, Dispersing, GoSouth):
    GHOST_MODELS.add(_model)


def make_ghost_model(spec: str) -> GhostModel:
    """A ghost model from its registry name and parameters, e.g. ``clockwise:p=0.9``, or from
    ``path/to/file.py:Class[:options]`` / ``package.module:Class[:options]``."""

    return cast(GhostModel, build(GHOST_MODELS, spec))  # the registry checks the class
