"""Sensors: Pacman's noisy readings of each ghost, sampled and read as likelihoods from one table.

The map of this module
----------------------
- :class:`Sensor` -- the shared interface, a frozen dataclass whose fields are the sensor's
  parameters (its ``spec()``, table keys and records come from them). Every sensor is a
  table ``P(reading | d)`` over the Manhattan distance ``d`` from Pacman to the ghost, built
  once per board; ``sample`` draws from its rows and ``likelihood`` reads its columns, so the
  likelihood is exactly the distribution the sampler draws from, and each row sums to 1 over
  the readings.
- :class:`Sonar` -- the P4 noisy distance (the default).
- :class:`Colour` -- the lecture's red / orange / yellow / green sensor.
- :data:`SENSORS` and :func:`make_sensor` -- the registry (entry-point group
  ``ghostbusters.sensors``), by name (``sonar:width=3``, ``sonar:3``).

A sensor knows nothing of the game: which cells are ruled out (Pacman's, a missed bust) and
what a captured ghost means are the rules of :class:`~ghostbusters.evidence.Evidence`, which
multiplies them into these likelihoods.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar, cast

import numpy as np

from ghostbusters import kernels
from ghostbusters.board import LARGE_BOARD, Board
from ghostbusters.errors import GhostbustersError
from ghostbusters.models.ghosts import pick
from ghostbusters.registry import Registry, build, format_spec, parameters_of, table_key
from ghostbusters.values import elide


def noise_pmf(width: int) -> np.ndarray:
    """``P(e)`` for ``e = -width..width``, proportional to ``2 ** (width - |e|)``."""
    e = np.arange(-width, width + 1)
    w = 2.0 ** (width - np.abs(e))
    probs: np.ndarray = w / w.sum()
    return probs


def noisy_distance_table(max_distance: int, width: int) -> np.ndarray:
    """``P(r | d)`` for ``r = max(0, d + e)``: shape ``(max_distance + 1, max_distance + width + 1)``."""
    pmf = noise_pmf(width)
    table = np.zeros((max_distance + 1, max_distance + width + 1))
    d = np.arange(max_distance + 1)[:, None]
    r = np.maximum(0, d + np.arange(-width, width + 1)[None, :])
    np.add.at(table, (np.broadcast_to(d, r.shape), r), np.broadcast_to(pmf, r.shape))
    return table


def noise_width(sensor: str, width: float) -> int:
    """``width`` as a whole number ``0..64``, or :class:`GhostbustersError` (NaN and inf too)."""
    if isinstance(width, bool) or not isinstance(width, int | float):
        raise GhostbustersError(f"sensor {sensor}: width must be a whole number 0..64, "
                                f"got {elide(repr(width))}")
    if not (0 <= width <= 64 and width == int(width)):  # NaN fails the first test
        raise GhostbustersError(
            f"sensor {sensor}: width must be a whole number 0..64, got {width:g}"
        )
    return int(width)


@dataclass(frozen=True)
class Sensor(ABC):
    """A noisy reading of one ghost, as a function of its Manhattan distance from Pacman.

    A sensor is a frozen dataclass whose fields are its parameters (``width: int = 7``):
    :meth:`params`, :meth:`spec`, its tables' keys in a board's cache, game records and the
    grader's wire are derived from them (see :class:`~ghostbusters.models.ghosts.GhostModel`).
    """

    name: ClassVar[str]
    #: Names of the readings for categorical sensors; ``None`` for numeric readings.
    labels: ClassVar[tuple[str, ...] | None] = None
    #: The option a bare value in a spec sets (``sonar:3``).
    positional: ClassVar[str | None] = "width"

    def params(self) -> dict[str, Any]:
        """The sensor's parameters: its fields (for records, reports and cache keys)."""
        return parameters_of(self, "sensor")

    def _key(self, what: str) -> tuple[Any, ...]:
        """The key of this sensor's tables in a board's tables (parameters fixed at creation)."""
        keys: dict[str, tuple[Any, ...]] = self.__dict__.setdefault("_keys", {})
        if what not in keys:
            keys[what] = table_key(self, what)
        return keys[what]

    def spec(self) -> str:
        """A string that :func:`make_sensor` turns back into this sensor."""
        return format_spec(self.name, self.params())

    @abstractmethod
    def distance_table(self, max_distance: int) -> np.ndarray:
        """``(max_distance + 1, R)``: ``P(reading | d)`` for readings ``0..R-1``."""

    def table(self, board: Board) -> np.ndarray:
        """:meth:`distance_table` for every distance on ``board``, built once per board."""
        return board.tables.get(self._key("sensor"),
                                lambda: self.distance_table(board.width + board.height))

    def readings_on(self, board: Board) -> int:
        """The number of readings the sensor can give on ``board``."""
        return int(self.table(board).shape[1])

    def likelihood(self, board: Board, reading: int, at: int) -> np.ndarray:
        """(n,) ``P(reading | ghost cell)`` for a reading taken at cell ``at``.

        A reading the sensor can never give makes the whole vector 0.
        """
        table = self.table(board)
        if not 0 <= reading < table.shape[1]:
            return np.zeros(board.n)
        like: np.ndarray = table[board.manhattan(at), reading]
        return like

    def likelihoods(self, board: Board, readings: np.ndarray, at: int) -> np.ndarray:
        """(k, n): :meth:`likelihood` for ``k`` readings at once (a new, writeable array)."""
        table = self.table(board)
        readings = np.asarray(readings)
        valid = (readings >= 0) & (readings < table.shape[1])
        distances = board.manhattan(at, keep=False)
        # The readings' columns gathered as rows: no transposed copy of the table (32 MB on
        # a million cells, where the filter itself holds 8 MB a ghost).
        if valid.all():
            rows: np.ndarray = table.T[readings].take(distances, axis=1)
            return rows
        like: np.ndarray = table.T[np.where(valid, readings, 0)].take(distances, axis=1)
        like[~valid] = 0.0  # a reading the sensor never gives
        return like

    def cell_likelihood(self, board: Board, cells: np.ndarray, readings: np.ndarray | int,
                        at: int, zero_at: bool = False, out: np.ndarray | None = None,
                        work: Any = None) -> np.ndarray:
        """``P(reading | cell)`` for an array of cells, ``O(cells)`` whatever the board size.

        ``cells`` is ``(N,)`` with one reading, or ``(G, N)`` with ``(G,)`` readings; a
        reading outside the sensor's range gives 0. ``zero_at`` also gives 0 on the cell
        ``at`` itself (distance 0); ``out`` (float64) receives the result and ``work`` (an
        object with ``get(name, shape, dtype)``) lends scratch arrays, for the particle
        filters' hot path.
        """
        table = self._likelihood_by_reading(board, zero_at)
        x, y = self._coordinates(board)
        px, py = (int(v) for v in board.xy[at])
        r = np.asarray(readings)
        r = np.where((r >= 0) & (r < table.shape[0] - 1), r, table.shape[0] - 1)
        if (kernels.worth(cells.size) and cells.ndim == r.ndim + 1 and cells.flags.c_contiguous
                and (out is None or out.flags.c_contiguous)):
            # The same table entries as below, read in one pass over the cells.
            result = np.empty(cells.shape) if out is None else out
            kernels.distance_likelihood(cells.reshape(-1, cells.shape[-1]), x, y, px, py, table,
                                        r.reshape(-1), result.reshape(-1, cells.shape[-1]))
            return result
        d = _scratch(work, "dx", cells.shape, np.int32)
        np.take(x, cells, out=d)
        d -= px
        np.abs(d, out=d)
        dy = _scratch(work, "dy", cells.shape, np.int32)
        np.take(y, cells, out=dy)
        dy -= py
        np.abs(dy, out=dy)
        d += dy
        if r.ndim == 0:
            return np.take(table[int(r)], d, out=out)
        d += (r * table.shape[1])[:, None]
        return np.take(table.ravel(), d, out=out)

    def _likelihood_by_reading(self, board: Board, zero_at: bool) -> np.ndarray:
        """``(R + 1, D + 1)``: ``P(reading | d)`` by reading, with a last all-zero row for
        readings the sensor never gives; ``zero_at`` zeroes distance 0."""

        def make() -> np.ndarray:
            t = self.table(board)
            out = np.zeros((t.shape[1] + 1, t.shape[0]))
            out[:-1] = t.T
            if zero_at:
                out[:, 0] = 0.0
            return out

        return board.tables.get(self._key(f"sensor-cells-{int(zero_at)}"), make)

    @staticmethod
    def _coordinates(board: Board) -> tuple[np.ndarray, np.ndarray]:
        """(n,) x and (n,) y of the cells as separate int32 arrays (gathers are cheaper)."""
        return board.columns()

    def _cdf(self, board: Board) -> np.ndarray:
        """The running sums of every row of the table (the native vector env's sampler)."""
        return board.tables.get(self._key("sensor-cdf"),
                                lambda: np.cumsum(self.table(board), axis=1))

    def sample(
        self, board: Board, ghosts: np.ndarray, at: int, rng: np.random.Generator
    ) -> np.ndarray:
        """(k,) readings taken at cell ``at`` of ghosts on ``ghosts``, each drawn from its row.

        On a large board only the ghosts' rows are summed: the same numbers as those rows of
        :meth:`_cdf`.
        """
        ghosts = np.asarray(ghosts)
        return self.sample_with(board, ghosts, at, rng.random(len(ghosts)))

    def sample_with(self, board: Board, ghosts: np.ndarray, at: int, u: np.ndarray) -> np.ndarray:
        """:meth:`sample` with the uniforms ``u`` (one per ghost) given: the game's draw."""
        if board.n < LARGE_BOARD:  # small tables: cheaper to gather from
            return pick(self._cdf(board)[board.manhattan(at)[ghosts]], u)
        d = board.manhattan_to(at, ghosts)
        return pick(np.cumsum(self.table(board)[d], axis=1), u)

    def format(self, reading: int | None) -> str:
        """A reading as a person reads it."""
        if reading is None:
            return "captured"
        return self.labels[reading] if self.labels else str(reading)

    def parse(self, text: str) -> int:
        """The reading that :meth:`format` writes as ``text``."""
        if self.labels:
            if text not in self.labels:
                raise GhostbustersError(f"{self.name}: unknown reading {text!r}")
            return self.labels.index(text)
        return int(text)


@dataclass(frozen=True)
class Sonar(Sensor):
    """The P4 noisy distance: ``max(0, d + e)`` with ``P(e)`` proportional to ``2 ** (w - |e|)``.

    ``d`` is the Manhattan distance from Pacman to the ghost and ``e = -w..w`` (``w = 7`` by
    default). Readings are integers ``0..d_max + w``. Unlike the CS188 code, the mass of
    ``d + e < 0`` is given to reading 0, so ``P(reading | d)`` sums to 1 for every ``d``.
    """

    name = "sonar"

    width: int = 7

    def __post_init__(self) -> None:
        object.__setattr__(self, "width", noise_width("sonar", self.width))

    def distance_table(self, max_distance: int) -> np.ndarray:
        return noisy_distance_table(max_distance, self.width)


@dataclass(frozen=True)
class Colour(Sensor):
    """The lecture's colour sensor: red means close, green far.

    A noisy distance ``r = max(0, d + e)`` as in :class:`Sonar` but with a narrower noise
    (``w = 2`` by default: ``P(e) = 1, 2, 4, 2, 1`` in tenths), then banded:

    ====== ==================
    colour noisy distance r
    ====== ==================
    red    0 - 1
    orange 2 - 3
    yellow 4 - 5
    green  6 and more
    ====== ==================
    """

    name = "colour"
    labels = ("red", "orange", "yellow", "green")
    #: The smallest noisy distance of each band after red.
    BANDS = (2, 4, 6)

    width: int = 2

    def __post_init__(self) -> None:
        object.__setattr__(self, "width", noise_width("colour", self.width))

    def distance_table(self, max_distance: int) -> np.ndarray:
        noisy = noisy_distance_table(max_distance, self.width)
        band = np.searchsorted(np.array(self.BANDS), np.arange(noisy.shape[1]), side="right")
        table = np.zeros((max_distance + 1, len(self.labels)))
        for b in range(len(self.labels)):
            table[:, b] = noisy[:, band == b].sum(axis=1)
        return table


#: The sensors by name (entry-point group ``ghostbusters.sensors``).
SENSORS = Registry("sensor", "ghostbusters.sensors", base=Sensor)
SENSORS.add(Sonar)
SENSORS.add(Colour, aliases=("color",))


def make_sensor(spec: str) -> Sensor:
    """A sensor from its registry name and parameters, e.g. ``sonar`` or ``colour:width=1``,
    or from ``path/to/file.py:Class[:options]`` / ``package.module:Class[:options]``."""

    return cast(Sensor, build(SENSORS, spec))  # the registry checks the class


def _scratch(work: Any, name: str, shape: tuple[int, ...], dtype: type) -> np.ndarray:
    return np.empty(shape, dtype=dtype) if work is None else work.get(name, shape, dtype)
