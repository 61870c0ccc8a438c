"""A running summary of many games: constant memory in the number of games.

- :class:`RunningSummary` -- ``add(result)`` per :class:`~ghostbusters.game.loop.GameResult`;
  then the count, wins, the score's mean, population standard deviation, min and max, the
  mean number of moves and the sum of each ``stats`` counter (in the order they first
  appeared), which is what ``ghostbusters run`` prints.

Why exact sums, not Welford's update: scores and moves are whole numbers, so their sums and
the sum of the squared scores are exact Python ints; the mean is ``float(sum) / count``, which
is what :func:`statistics.fmean` gives (``fsum`` is exact on ints, correctly rounded), and the
standard deviation is the correctly rounded square root of the exact ``(n Q - S^2) / n^2``,
which is what :func:`statistics.pstdev` gives. The printed numbers are therefore the same as
those of the list of every result that ``run`` once kept (~0.44 KB a game).
"""

from __future__ import annotations

import math
import sys

from ghostbusters.game.loop import GameResult

#: Bits kept by the square root before its one rounding to a float (as :mod:`statistics`).
_SQRT_BITS = 2 * sys.float_info.mant_dig + 3


def _sqrt_of_fraction(num: int, den: int) -> float:
    """``sqrt(num / den)`` correctly rounded to a float (``num >= 0``, ``den > 0``): the
    integer square root rounded to odd, then one division (CPython's :mod:`statistics`
    method, bpo-45876)."""

    def root_rto(n: int, m: int) -> int:
        a = math.isqrt(n // m)
        return a | (a * a * m != n)

    q = (num.bit_length() - den.bit_length() - _SQRT_BITS) // 2
    if q >= 0:
        return (root_rto(num, den << 2 * q) << q) / 1
    return root_rto(num << -2 * q, den) / (1 << -q)


class RunningSummary:
    """What ``run`` prints about its games, updated one game at a time."""

    def __init__(self) -> None:
        self.games = 0
        self.wins = 0
        self._score_sum = 0
        self._score_squares = 0
        self.score_min: int | None = None
        self.score_max: int | None = None
        self._moves_sum = 0
        self.counters: dict[str, int] = {}

    def add(self, result: GameResult) -> None:
        score = int(result.score)
        self.games += 1
        self.wins += bool(result.won)
        self._score_sum += score
        self._score_squares += score * score
        self.score_min = score if self.score_min is None else min(self.score_min, score)
        self.score_max = score if self.score_max is None else max(self.score_max, score)
        self._moves_sum += int(result.moves)
        for key, value in result.stats.items():
            self.counters[key] = self.counters.get(key, 0) + value

    @property
    def score_mean(self) -> float:
        return float(self._score_sum) / self.games

    @property
    def score_sd(self) -> float:
        """The population standard deviation (as :func:`statistics.pstdev`)."""
        n = self.games
        return _sqrt_of_fraction(n * self._score_squares - self._score_sum ** 2, n * n)

    @property
    def moves_mean(self) -> float:
        return float(self._moves_sum) / self.games
