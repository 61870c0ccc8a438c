"""The randomness of a batch of games: each game's uniforms, and the one draw made from them.

- :func:`~ghostbusters.models.ghosts.pick` -- the categorical draw of the package: per row of
  running sums, the first entry above ``u`` times the row's total. Every sampler (ghost
  moves, readings) is this; the models own it.
- :class:`GameUniforms` -- each game's numbers straight from its own ``Generator``, as many
  as it needs each call (one game, or a few: nothing is read ahead), game by game.
- :class:`UniformBuffer` -- each game's ``Generator`` read ahead into a ``(B, K)`` block, so a
  batch of many games takes its next numbers with one gather.
- :class:`RowSampler` -- :func:`pick` for many rows of one cumulative table at once, by a
  branchless binary search (or the compiled :func:`kernels.first_above`): a back end of the
  same draw, bit for bit.

Both uniform sources give game ``b`` exactly the numbers its own ``Generator.random`` would
give next, in order (a double is one 64-bit draw, so reading ahead changes nothing); which
one a batch uses is chosen once, when the batch is made.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np

from ghostbusters import kernels
from ghostbusters.models.ghosts import pick

__all__ = ["GameUniforms", "RowSampler", "UniformBuffer", "pick"]


class _NotStarted:
    """The generator of a game not yet started: asking it for numbers is a bug."""

    def random(self, *args: object, **kwargs: object) -> np.ndarray:
        raise RuntimeError("a game's numbers were asked for before the game started")


_NOT_STARTED = cast(np.random.Generator, _NotStarted())


class GameUniforms:
    """Each game's numbers drawn from its own ``Generator`` when asked (nothing read ahead,
    so a caller that shares the generator sees it where the game left it)."""

    def __init__(self, size: int) -> None:
        # Game b's generator, once started (``restart``): its next numbers are
        # ``generators[b].random(count)``.
        self.generators: list[np.random.Generator] = [_NOT_STARTED] * int(size)

    def restart(self, b: int, rng: np.random.Generator) -> None:
        """Game ``b`` reads ``rng`` from now on."""
        self.generators[b] = rng

    def next(self, b: int, count: int) -> np.ndarray:
        """Game ``b``'s next ``count`` numbers."""
        return self.generators[b].random(count)


class UniformBuffer:
    """Each game's world stream, read ahead: ``take`` gives every game its next numbers.

    ``take(mask)`` hands game ``b`` as many consecutive uniforms as ``mask[b]`` has True
    entries, in the order of the True entries: exactly the numbers its own
    ``Generator.random`` would give next.
    """

    def __init__(self, size: int, width: int, block: int) -> None:
        self.width = int(width)  # the most numbers one ``take`` gives a game
        self.block = max(int(block), 2 * self.width)
        self.buffer = np.zeros((size, self.block))
        self._flat = self.buffer.reshape(-1)
        self._row_start = np.arange(size) * self.block
        self.cursor = np.zeros(size, dtype=np.int64)
        self.generators: list[np.random.Generator | None] = [None] * size

    def restart(self, b: int, rng: np.random.Generator) -> None:
        """Game ``b`` reads ``rng`` from now on."""
        self.generators[b] = rng
        rng.random(out=self.buffer[b])
        self.cursor[b] = 0

    def take(self, mask: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """(b, k) uniforms for the True entries of ``mask`` (``(b, k)``; junk elsewhere), for
        the games ``rows`` (default: every game, in order)."""
        cursor = self.cursor if rows is None else self.cursor[rows]
        if cursor.max() > self.block - self.width:
            self.refill(np.flatnonzero(self.cursor > self.block - self.width))
            cursor = self.cursor if rows is None else self.cursor[rows]
        rank = np.empty(mask.shape, dtype=np.int64)  # 1, 2, ... along each row's True entries
        running = np.zeros(mask.shape[0], dtype=np.int64)
        for k in range(mask.shape[1]):  # a few ghosts: cheaper than cumsum along short rows
            running += mask[:, k]
            rank[:, k] = running
        start = self._row_start if rows is None else self._row_start[rows]
        u: np.ndarray = self._flat[(start + cursor - 1)[:, None] + rank]
        if rows is None:
            self.cursor += running
        else:
            self.cursor[rows] += running
        return u

    def ensure(self, count: int) -> None:
        """Every game has at least ``count`` numbers left (a compiled turn reads the buffer
        itself)."""
        if self.cursor.max() > self.block - count:
            self.refill(np.flatnonzero(self.cursor > self.block - count))

    def refill(self, games: Sequence[int] | np.ndarray) -> None:
        for b in np.asarray(games).tolist():  # about one game in block / width per call
            gen = self.generators[b]
            assert gen is not None
            rest = self.buffer[b, self.cursor[b]:].copy()
            self.buffer[b, : rest.size] = rest
            self.buffer[b, rest.size:] = gen.random(self.block - rest.size)
            self.cursor[b] = 0


class RowSampler:
    """:func:`pick` of rows of one cumulative table, ``argmax(cdf[row] > u * cdf[row, -1])``,
    for many rows at once.

    ``cdf`` is a table of running sums (a ghost model's ``Transition.cdf``, a sensor's
    cumulative table), so each row is non-decreasing. The entries before a row's first
    positive one are 0 and never exceed ``x = u * total``, and the answer is at most the
    row's first entry equal to its total; :meth:`draw` keeps that span of each row (``lo``
    onwards, padded with ``+inf`` to a power of two) and counts its entries ``<= x`` by a
    branchless binary search. The count is the first index whose entry exceeds ``x``: the
    samplers' index, and 0, as theirs, in the one case where no entry exceeds ``x``
    (``u * total`` rounding up to ``total``).
    """

    def __init__(self, cdf: np.ndarray) -> None:
        cdf = np.asarray(cdf, dtype=np.float64)
        self.cdf = np.ascontiguousarray(cdf)
        positive = cdf > 0
        self.lo = np.where(positive.any(axis=1), np.argmax(positive, axis=1), 0)
        hi = np.argmax(cdf >= cdf[:, -1:], axis=1)
        span = int((hi - self.lo).max()) + 1
        self.pad = 1 << span.bit_length()  # > span: at least one +inf per row
        cols = self.lo[:, None] + np.arange(self.pad)[None, :]
        inside = np.take_along_axis(cdf, np.minimum(cols, cdf.shape[1] - 1), axis=1)
        self.window = np.where(cols <= hi[:, None], inside, np.inf).reshape(-1)
        self.total = np.ascontiguousarray(cdf[:, -1])
        self.steps = [self.pad >> (k + 1) for k in range(self.pad.bit_length() - 1)]

    def draw(self, rows: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The drawn column of each of ``rows`` (any shape) for uniforms ``u`` (same shape)."""
        if kernels.ENABLED:
            out = np.empty(rows.size, dtype=np.int64)
            kernels.first_above(self.cdf, np.ascontiguousarray(rows).reshape(-1),
                                np.ascontiguousarray(u, dtype=np.float64).reshape(-1), out)
            return out.reshape(rows.shape)
        total = self.total[rows]
        x = u * total
        base = rows * self.pad - 1
        pos = np.zeros(rows.shape, dtype=np.int64)
        for step in self.steps:
            pos += (self.window[base + pos + step] <= x) * step
        return np.where(x < total, self.lo[rows] + pos, 0)
