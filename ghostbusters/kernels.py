"""Compiled loops for the hot paths (numba, the optional ``[fast]`` extra), each exact.

Every kernel here computes the same numbers as the numpy code it replaces, bit for bit: the
same products summed in the same order (numba, without ``fastmath``, neither reorders nor
fuses floating-point operations), the same comparisons, the same integer arithmetic; terms a
kernel skips or adds differently are exact zeros (``x + 0.0 == x`` for the non-negative
beliefs). Tests
hold each kernel to its numpy reference. Without numba (or with ``GHOSTBUSTERS_NUMBA=0`` in
the environment) :data:`ENABLED` is False and the callers keep their numpy paths. numba is
imported on the first call of a kernel, not with the package.

- :func:`gather_elapse` -- ``out[r, j] = sum_k pred_probs[j, k] * rows[r, pred[j, k]]``, the
  forward step of :meth:`~ghostbusters.models.ghosts.Transition.elapse_padded`, summed over
  ``k = 0..4`` in order as ``einsum`` does.
- :func:`stencil_elapse` -- the same step on a board whose cells fill a rectangle in raster
  order: each predecessor is a fixed offset away, and runs of consecutive cells share their
  probabilities (:func:`stencil_runs`), so a step reads 8 bytes per cell instead of 88 and
  each run is a 5-point stencil with constant weights (what makes ``open:1000x1000`` fast).
- :func:`alias_successors`, :func:`distance_likelihood` -- the particle filter's move and
  likelihood, fused into one pass over the particles each.
- :func:`weigh`, :func:`systematic_comb` -- the bootstrap filter's reweighting (with the
  running total and last positive weight) and systematic resampling merged into one pass that
  writes the children's cells; :func:`systematic_parents` -- the same comb's parent indices.
- :func:`first_above` -- the samplers' draw (the first entry of a cumulative row above
  ``u`` times its total; 0 if none) for many rows.
- :func:`hunt_step` -- one turn of ``B`` hunts with one cell-only ghost model (the native
  vector env's hot path).
- :func:`exact_update` -- one turn of the exact filter for ``B`` games (``run``'s batches,
  the vector env's beliefs), with :func:`pairwise_sum`, numpy's own summation order for the
  normalisation.
- :func:`greedy_moves` -- the greedy agent's move for ``B`` games.
- :func:`worth` -- whether an array is large enough to hand to a kernel (:data:`MIN_SIZE`).
- :func:`only_if_worth` -- a block of little work runs the numpy paths rather than load numba
  (:data:`LOAD_WORTH`).
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

#: True when the compiled kernels are used: numba is installed (the optional ``[fast]``
#: extra) and ``GHOSTBUSTERS_NUMBA`` is not ``0``. numba itself is imported, and the kernels
#: compiled (or loaded from numba's cache), on the first call of a kernel, so importing the
#: package stays fast.
ENABLED = (importlib.util.find_spec("numba") is not None
           and os.environ.get("GHOSTBUSTERS_NUMBA", "1") != "0")

#: The smallest array (elements) the package's filters hand to a kernel: below it numpy is
#: fast enough, and small games (the grader's, ``run`` on small maps) never load numba.
MIN_SIZE = 65_536


#: About how many elements of work (cells or particles through a filter step, summed over the
#: steps) pay for loading numba and the kernels' machine code (~0.6 s and 50 MB here): a
#: compiled exact step of a million cells saves about 20 ms, so some 30 of them.
LOAD_WORTH = 30_000_000


def worth(size: int) -> bool:
    """True when a filter should hand an array of ``size`` elements to a kernel."""
    return ENABLED and size >= MIN_SIZE


@contextmanager
def only_if_worth(work: float) -> Iterator[None]:
    """Within this block the kernels run only if numba is loaded already or ``work`` (the
    elements the block will put through the filters, about) pays for loading it
    (:data:`LOAD_WORTH`); otherwise the numpy paths run, with the same numbers. For commands
    that do a few steps and stop (a snapshot at turn 5 of a million cells)."""
    global ENABLED
    saved = ENABLED
    if not _loaded and work < LOAD_WORTH:
        ENABLED = False
    try:
        yield
    finally:
        ENABLED = saved


_PYTHON: dict[str, Callable[..., Any]] = {}  # the kernels' Python source, in definition order
_loaded = False


def _load() -> None:
    """Replace every kernel's module-level name by its numba dispatcher (once), so kernels
    that call kernels resolve to compiled code."""
    global _loaded
    if not _loaded:
        import numba

        for name, fn in _PYTHON.items():
            globals()[name] = numba.njit(cache=True, nogil=True)(fn)
        _loaded = True


def _jit(fn: Callable[..., Any]) -> Callable[..., Any]:
    """A kernel: compiled on its first call (see :func:`_load`)."""
    name = fn.__name__
    _PYTHON[name] = fn
    return _caller(name, fn)


def _caller(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:

    def call(*args: Any) -> Any:
        _load()
        return globals()[name](*args)

    call.__name__, call.__doc__, call.__wrapped__ = name, fn.__doc__, fn  # type: ignore[attr-defined]
    return call


@_jit
def gather_elapse(rows: np.ndarray, pred: np.ndarray, pred_probs: np.ndarray,
                  out: np.ndarray) -> None:  # pragma: no cover - compiled
    n = pred.shape[0]
    for r in range(rows.shape[0]):
        for j in range(n):
            acc = 0.0
            for k in range(5):
                acc += pred_probs[j, k] * rows[r, pred[j, k]]
            out[r, j] = acc


@_jit
def stencil_elapse(rows: np.ndarray, starts: np.ndarray, coeffs: np.ndarray, offsets: np.ndarray,
                   out: np.ndarray) -> None:  # pragma: no cover - compiled
    for r in range(rows.shape[0]):
        src = rows[r]
        dst = out[r]
        for q in range(starts.shape[0] - 1):
            # One run of cells with the same probabilities: constants, contiguous loads.
            p0, p1, p2, p3, p4 = coeffs[q, 0], coeffs[q, 1], coeffs[q, 2], coeffs[q, 3], coeffs[q, 4]
            o0, o1, o2, o3, o4 = (offsets[q, 0], offsets[q, 1], offsets[q, 2], offsets[q, 3],
                                  offsets[q, 4])
            for j in range(starts[q], starts[q + 1]):
                dst[j] = (p0 * src[j + o0] + p1 * src[j + o1] + p2 * src[j + o2]
                          + p3 * src[j + o3] + p4 * src[j + o4])


@_jit
def alias_successors(cells: np.ndarray, v: np.ndarray, cut: np.ndarray, pairs: np.ndarray,
                     out: np.ndarray) -> None:  # pragma: no cover - compiled
    for i in range(cells.shape[0]):
        x = v[i] * 5.0
        slot = cells[i] * 5 + np.intp(x)
        keep = 1 if x < cut[slot] else 0
        out[i] = pairs[2 * slot + keep]


@_jit
def distance_likelihood(cells: np.ndarray, x: np.ndarray, y: np.ndarray, px: int, py: int,
                        table: np.ndarray, rows: np.ndarray,
                        out: np.ndarray) -> None:  # pragma: no cover - compiled
    for g in range(cells.shape[0]):
        row = rows[g]
        for i in range(cells.shape[1]):
            c = cells[g, i]
            out[g, i] = table[row, abs(x[c] - px) + abs(y[c] - py)]


@_jit
def weigh(weights: np.ndarray, like: np.ndarray) -> tuple[float, int]:  # pragma: no cover
    """``weights *= like`` in place; returns the weights' running total (``np.cumsum``'s last
    entry: the same additions in the same order) and the index of the last positive weight
    (-1 if none)."""
    total = 0.0
    last = -1
    for i in range(weights.shape[0]):
        w = weights[i] * like[i]
        weights[i] = w
        total += w
        if w > 0:
            last = i
    return total, last


@_jit
def systematic_comb(weights: np.ndarray, m: int, u: float, total: float, last: int,
                    cells: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """Systematic resampling's children, merged in one pass: particle ``i`` has the points
    ``k < ceil(s_i - u)`` not taken by the particles before it, where ``s_i`` is its scaled
    running weight (``m`` from ``last`` on): the numpy path's parents exactly. ``out[k]`` is
    that parent's entry of ``cells``. ``total`` and ``last`` as :func:`weigh` returns them
    (``total`` positive).

    Each particle writes four slots from the next free one whatever its count (most have 0-2
    children, and the next particle overwrites the spare slots): a loop whose length follows
    the weights would cost a mispredicted branch per particle, 4x the time."""
    scale = m / total
    running = 0.0
    k = 0
    for i in range(weights.shape[0]):
        running += weights[i]
        scaled = float(m) if i >= last else running * scale
        c = min(int(np.ceil(scaled - u)), m)
        value = cells[i]
        if k + 4 <= m:
            out[k] = value
            out[k + 1] = value
            out[k + 2] = value
            out[k + 3] = value
            if c > k + 4:
                for j in range(k + 4, c):
                    out[j] = value
        else:
            for j in range(k, c):
                out[j] = value
        if c > k:  # (a select, not a branch: keep the exit test outside it)
            k = c
        if k == m:
            break


@_jit
def systematic_parents(weights: np.ndarray, m: int, u: float,
                       out: np.ndarray) -> float:  # pragma: no cover - compiled
    """:func:`~ghostbusters.inference.resampling.systematic`'s parents into ``out`` (``(m,)``
    int64); returns the weights' total, and writes nothing unless it is positive and finite."""
    total = 0.0
    last = -1
    for i in range(weights.shape[0]):  # np.cumsum's running sum: the same additions in order
        total += weights[i]
        if weights[i] > 0:
            last = i
    if total > 0 and total < np.inf:
        systematic_comb(weights, m, u, total, last, np.arange(weights.shape[0]), out)
    return total


@_jit
def first_above(cdf: np.ndarray, rows: np.ndarray, u: np.ndarray,
                out: np.ndarray) -> None:  # pragma: no cover - compiled
    m = cdf.shape[1]
    for i in range(rows.shape[0]):
        r = rows[i]
        x = u[i] * cdf[r, m - 1]
        k = 0
        while k < m and not cdf[r, k] > x:
            k += 1
        out[i] = 0 if k == m else k


@_jit
def hunt_step(pacman: np.ndarray, ghosts: np.ndarray, moves: np.ndarray,
              neighbours: np.ndarray,
              buffer: np.ndarray, cursor: np.ndarray, move_cdf: np.ndarray, succ: np.ndarray,
              sensor_cdf: np.ndarray, sensor_lo: np.ndarray, xy: np.ndarray, code: int,
              readings: np.ndarray, turn: np.ndarray, score: np.ndarray, gained: np.ndarray,
              caught_by_pacman: np.ndarray, caught_by_ghosts: np.ndarray,
              capture_points: int, turn_cost: int) -> int:  # pragma: no cover - compiled
    """``Hunts.step`` for every game (one cell-only model): Pacman moves (a wall is Stop) and
    catches, every living ghost moves (one uniform each, in ghost order), Pacman catches
    again, and every living ghost is read (one uniform each; ``code`` for a captured one).
    ``cursor`` must leave ``2 G`` numbers. Returns how many ghosts were caught in all.
    The search for a reading starts at ``sensor_lo[d]``, the row's first positive entry:
    the entries before it are 0 and never exceed the drawn value."""
    num_ghosts = ghosts.shape[1]
    m = move_cdf.shape[1]
    r_max = sensor_cdf.shape[1]
    caught = 0
    for b in range(pacman.shape[0]):
        target = neighbours[pacman[b], moves[b]]
        p = target if target >= 0 else pacman[b]
        pacman[b] = p
        got = 0
        for g in range(num_ghosts):
            hit = ghosts[b, g] == p
            caught_by_pacman[b, g] = hit
            if hit:
                ghosts[b, g] = -1
                got += 1
        at = cursor[b]
        for g in range(num_ghosts):
            c = ghosts[b, g]
            if c < 0:
                continue
            x = buffer[b, at] * move_cdf[c, m - 1]
            at += 1
            k = 0
            while k < m and not move_cdf[c, k] > x:
                k += 1
            if k == m:
                k = 0
            ghosts[b, g] = succ[c, k]
        for g in range(num_ghosts):
            hit = ghosts[b, g] == p
            caught_by_ghosts[b, g] = hit
            if hit:
                ghosts[b, g] = -1
                got += 1
        for g in range(num_ghosts):
            c = ghosts[b, g]
            if c < 0:
                readings[b, g] = code
                continue
            d = abs(xy[c, 0] - xy[p, 0]) + abs(xy[c, 1] - xy[p, 1])
            x = buffer[b, at] * sensor_cdf[d, r_max - 1]
            at += 1
            k = sensor_lo[d]
            while k < r_max and not sensor_cdf[d, k] > x:
                k += 1
            readings[b, g] = 0 if k == r_max else k
        cursor[b] = at
        turn[b] += 1
        gained[b] = capture_points * got - turn_cost
        score[b] += gained[b]
        caught += got
    return caught


@_jit
def _block_sum(a: np.ndarray, start: int, n: int) -> float:  # pragma: no cover - compiled
    """numpy's sum of at most 128 doubles: in order below 8, else 8 running sums."""
    if n < 8:
        res = 0.0
        for i in range(start, start + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[start], a[start + 1], a[start + 2], a[start + 3]
    r4, r5, r6, r7 = a[start + 4], a[start + 5], a[start + 6], a[start + 7]
    i = 8
    while i < n - (n % 8):
        r0 += a[start + i]
        r1 += a[start + i + 1]
        r2 += a[start + i + 2]
        r3 += a[start + i + 3]
        r4 += a[start + i + 4]
        r5 += a[start + i + 5]
        r6 += a[start + i + 6]
        r7 += a[start + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[start + i]
        i += 1
    return res


@_jit
def pairwise_sum(a: np.ndarray, start: int, n: int) -> float:  # pragma: no cover - compiled
    """``a[start:start + n].sum()`` exactly as numpy adds doubles (:func:`pairwise_sum_with`,
    with scratch of its own)."""
    return pairwise_sum_with(a, start, n, np.empty((3, 64), dtype=np.int64), np.empty(64))


@_jit
def pairwise_sum_with(a: np.ndarray, start: int, n: int, stack: np.ndarray,
                      values: np.ndarray) -> float:  # pragma: no cover - compiled
    """``a[start:start + n].sum()`` exactly as numpy adds doubles: blocks of up to 128
    (:func:`_block_sum`), halves (rounded to multiples of 8) added pairwise. numpy recurses;
    this walks the same tree with a stack (numba's cache cannot keep recursive functions),
    in ``stack`` ((3, 64) int64) and ``values`` ((64,) float) lent by the caller, so a hot
    loop allocates nothing."""
    if n <= 128:
        return _block_sum(a, start, n)
    starts, sizes, stage = stack[0], stack[1], stack[2]
    top, count = 0, 0
    starts[0], sizes[0], stage[0] = start, n, 0
    while top >= 0:
        s, m = starts[top], sizes[top]
        if m <= 128:
            values[count] = _block_sum(a, s, m)
            count += 1
            top -= 1
            continue
        half = m // 2
        half -= half % 8
        if stage[top] == 0:  # the left half first
            stage[top] = 1
            top += 1
            starts[top], sizes[top], stage[top] = s, half, 0
        elif stage[top] == 1:  # then the right half
            stage[top] = 2
            top += 1
            starts[top], sizes[top], stage[top] = s + half, m - half, 0
        else:  # then left + right
            values[count - 2] = values[count - 2] + values[count - 1]
            count -= 1
            top -= 1
    return values[0]


@_jit
def _normalise_row(row: np.ndarray, n: int, pacman: int, stack: np.ndarray,
                   values: np.ndarray) -> int:  # pragma: no cover - compiled
    """``exact.normalise_batch`` of one living ghost's row; 1 if it was reset to uniform."""
    total = pairwise_sum_with(row, 0, n, stack, values)
    if total > 0:
        for j in range(n):
            row[j] /= total
        return 0
    value = 1.0 / (n - 1) if n > 1 else 1.0
    for j in range(n):
        row[j] = value
    if n > 1:
        row[pacman] = 0.0
    return 1


@_jit
def _exact_games(padded: np.ndarray, pacman: np.ndarray, readings: np.ndarray, code: int,
                 fresh: np.ndarray, pred: np.ndarray, pred_probs: np.ndarray,
                 sensor_table: np.ndarray, xy: np.ndarray, resets: np.ndarray,
                 lo: int, hi: int) -> None:  # pragma: no cover - compiled
    """:func:`exact_update` of the games ``lo`` to ``hi`` (with scratch of their own)."""
    num_ghosts = readings.shape[1]
    n = pred.shape[0]
    moved = np.empty(n)
    dist = np.empty(n, dtype=np.int64)
    stack, values = np.empty((3, 64), dtype=np.int64), np.empty(64)
    for b in range(lo, hi):
        p = pacman[b]
        px, py = xy[p, 0], xy[p, 1]
        for j in range(n):  # the readings' distances, once for the game's ghosts
            dist[j] = abs(xy[j, 0] - px) + abs(xy[j, 1] - py)
        for g in range(num_ghosts):
            row = padded[b, g]
            if readings[b, g] == code:
                for j in range(n):
                    row[j] = 0.0
                continue
            if fresh[b]:
                for j in range(n):
                    row[j] = 1.0 / n
            else:
                row[p] = 0.0
                for j in range(n):
                    acc = 0.0
                    for k in range(5):
                        acc += pred_probs[j, k] * row[pred[j, k]]
                    moved[j] = acc
                for j in range(n):
                    row[j] = moved[j]
                resets[b] += _normalise_row(row, n, p, stack, values)
            r = readings[b, g]
            for j in range(n):
                row[j] *= sensor_table[dist[j], r]
            row[p] *= 0.0
            resets[b] += _normalise_row(row, n, p, stack, values)


def exact_update(padded: np.ndarray, pacman: np.ndarray, readings: np.ndarray, code: int,
                 fresh: np.ndarray, pred: np.ndarray, pred_probs: np.ndarray,
                 sensor_table: np.ndarray, xy: np.ndarray, resets: np.ndarray) -> None:
    """``ExactFilter.update_hunt`` for every game (one ghost model): a fresh game starts
    from the uniform prior and observes; the others elapse (Pacman's new cell ruled out
    first), renormalise, observe, renormalise. Captured ghosts' rows are 0. Each game's
    resets are added to ``resets[b]``."""
    _exact_games(padded, pacman, readings, code, fresh, pred, pred_probs, sensor_table, xy,
                 resets, 0, readings.shape[0])


@_jit
def greedy_moves(beliefs: np.ndarray, pacman: np.ndarray, neighbours: np.ndarray,
                 maze: np.ndarray, far: int, out: np.ndarray) -> None:  # pragma: no cover
    """``GreedyAgent.act`` for every game: of each living ghost's most likely cell (its
    first maximum), the one nearest to Pacman by maze distance (``maze``, every pair; -1:
    unreachable; the first ghost on a tie), then the legal move closest to it (the first on
    a tie); Stop where no target is reachable."""
    num_games, num_ghosts, n = beliefs.shape
    for b in range(num_games):
        here = pacman[b]
        best, target = far, -1
        for g in range(num_ghosts):
            top, arg, living = -1.0, 0, False
            for j in range(n):
                v = beliefs[b, g, j]
                if v != 0.0:
                    living = True
                if v > top:
                    top, arg = v, j
            if living:
                d = maze[arg, here]
                if 0 <= d < best:
                    best, target = d, arg
        move = 0
        if target >= 0:
            closest = far + 1
            for k in range(5):
                c = neighbours[here, k]
                d = maze[target, c] if c >= 0 else far
                if d < closest:
                    closest, move = d, k
        out[b] = move


def _offset(pred: np.ndarray, probs: np.ndarray, j: np.ndarray, n: int
            ) -> tuple[bool, int | None]:
    """Whether a move's used predecessors over cells ``j`` sit at one fixed offset
    ``pred - j``, and that offset (None when the move has probability 0 on all of them)."""
    used = probs != 0
    if not used.any():
        return True, None
    if ((pred >= n) & used).any():
        return False, None
    delta = pred - j
    first = int(delta[np.argmax(used)])
    return not ((delta != first) & used).any(), first


def stencil_runs(pred: np.ndarray, pred_probs: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The tables of :func:`stencil_elapse`, or None when the cells are not a raster.

    Cells are cut into runs of consecutive indices with the same row of ``pred_probs``:
    ``starts`` (runs + 1,), and per run the five probabilities and the five predecessor
    offsets. A move of probability 0 gets offset 0 (the cell itself), so its term is
    ``0 * belief``, exactly the 0 the gather adds for it.
    """
    return stencil_runs_of(lambda k, cells=slice(None): (pred[cells, k], pred_probs[cells, k]),
                           pred.shape[0])


def stencil_runs_of(column: Callable[..., tuple[np.ndarray, np.ndarray]], n: int,
                    block: int = 1 << 16) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """:func:`stencil_runs` with ``column(k, cells)`` giving move ``k``'s columns of ``pred``
    and ``pred_probs`` at ``cells`` (a slice). The columns are made ``block`` cells at a time,
    so neither the ``(n, 5)`` tables nor a whole column's temporaries ever exist."""
    offsets = np.zeros(5, dtype=np.int64)
    known = np.zeros(5, dtype=bool)  # an offset seen for the move
    change = np.zeros(max(n - 1, 0), dtype=bool)
    last: list[float] = []
    for a in range(0, n, block):
        cells = slice(a, min(n, a + block))
        j = np.arange(cells.start, cells.stop)
        for k in range(5):
            pred, probs = column(k, cells)
            fixed, offset = _offset(pred, probs, j, n)
            if not fixed or (offset is not None and known[k] and offset != offsets[k]):
                return None
            if offset is not None:
                offsets[k], known[k] = offset, True
            change[a:cells.stop - 1] |= probs[1:] != probs[:-1]
            if a:
                change[a - 1] |= probs[0] != last[k]
                last[k] = probs[-1]
            else:
                last.append(probs[-1])
    starts = np.concatenate([[0], np.flatnonzero(change) + 1, [n]]).astype(np.int64)
    coeffs = np.empty((starts.size - 1, 5))
    for k in range(5):
        coeffs[:, k] = column(k, starts[:-1])[1]
    offs = np.where(coeffs != 0, offsets[None, :], 0).astype(np.int64)
    return starts, coeffs, offs
