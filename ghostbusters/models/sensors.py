"""Sensors: Pacman's noisy readings of each ghost, sampled and read as likelihoods from one table.

The map of this module
----------------------
- :class:`Sensor` -- the shared interface. Every sensor is a table ``P(reading | d)`` over the
  Manhattan distance ``d`` from Pacman to the ghost, built once per board; ``sample`` draws
  from its rows and ``likelihood`` reads its columns, so the likelihood is exactly the
  distribution the sampler draws from, and each row sums to 1 over the readings.
- :class:`Sonar` -- the P4 noisy distance (the default).
- :class:`Colour` -- the lecture's red / orange / yellow / green sensor.
- :data:`SENSORS` and :func:`make_sensor` -- the registry, by name (``sonar:width=3``).

A captured ghost gives no reading (``None``); that is the game's rule, not a sensor's.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from ghostbusters.board import Board
from ghostbusters.errors import GhostbustersError
from ghostbusters.models.ghosts import construct, format_spec, parse_spec


def noise_pmf(width: int) -> np.ndarray:
    """``P(e)`` for ``e = -width..width``, proportional to ``2 ** (width - |e|)``."""
    e = np.arange(-width, width + 1)
    w = 2.0 ** (width - np.abs(e))
    return w / w.sum()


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
    if not (0 <= width <= 64 and width == int(width)):  # NaN fails the first test
        raise GhostbustersError(
            f"sensor {sensor}: width must be a whole number 0..64, got {width:g}"
        )
    return int(width)


class Sensor(ABC):
    """A noisy reading of one ghost, as a function of its Manhattan distance from Pacman."""

    name: ClassVar[str]
    #: Names of the readings for categorical sensors; ``None`` for numeric readings.
    labels: ClassVar[tuple[str, ...] | None] = None

    def params(self) -> dict[str, float]:
        """The sensor's parameters (for records and reports)."""
        return {}

    def _key(self, what: str) -> tuple:
        """The key of this sensor's tables in a board's cache (parameters fixed at creation)."""
        keys = self.__dict__.setdefault("_keys", {})
        if what not in keys:
            keys[what] = (what, self.name, tuple(self.params().items()))
        return keys[what]

    def spec(self) -> str:
        """A string that :func:`make_sensor` turns back into this sensor."""
        return format_spec(self.name, self.params())

    @abstractmethod
    def distance_table(self, max_distance: int) -> np.ndarray:
        """``(max_distance + 1, R)``: ``P(reading | d)`` for readings ``0..R-1``."""

    def table(self, board: Board) -> np.ndarray:
        """:meth:`distance_table` for every distance on ``board``, built once per board."""
        key = self._key("sensor")
        if key not in board._cache:
            t = self.distance_table(board.width + board.height)
            t.flags.writeable = False
            board._cache[key] = t
        return board._cache[key]

    def likelihood(self, board: Board, reading: int, pacman: int) -> np.ndarray:
        """(n,) ``P(reading, ghost alive | ghost cell)`` with Pacman at ``pacman``.

        The ghost's cell would have been captured if it were Pacman's, so that entry is 0. A
        reading the sensor can never give makes the whole vector 0.
        """
        table = self.table(board)
        if not 0 <= reading < table.shape[1]:
            return np.zeros(board.n)
        like = table[board.manhattan(pacman), reading]
        like[pacman] = 0.0
        return like

    def likelihoods(self, board: Board, readings: np.ndarray, pacman: int) -> np.ndarray:
        """(k, n): :meth:`likelihood` for ``k`` readings at once."""
        by_reading = self._by_reading(board)
        readings = np.asarray(readings)
        valid = (readings >= 0) & (readings < by_reading.shape[0])
        if valid.all():
            like = by_reading[readings].take(board.manhattan(pacman), axis=1)
        else:
            like = by_reading[np.where(valid, readings, 0)].take(board.manhattan(pacman), axis=1)
            like[~valid] = 0.0
        like[:, pacman] = 0.0
        return like

    def _by_reading(self, board: Board) -> np.ndarray:
        """The table transposed, ``(R, D + 1)``: one contiguous row per reading."""
        key = self._key("sensor-by-reading")
        if key not in board._cache:
            board._cache[key] = np.ascontiguousarray(self.table(board).T)
        return board._cache[key]

    def _cdf(self, board: Board) -> np.ndarray:
        key = self._key("sensor-cdf")
        if key not in board._cache:
            board._cache[key] = np.cumsum(self.table(board), axis=1)
        return board._cache[key]

    def sample(
        self, board: Board, ghosts: np.ndarray, pacman: int, rng: np.random.Generator
    ) -> np.ndarray:
        """(k,) readings for ghosts at ``ghosts``, each drawn from its row of the table."""
        cdf = self._cdf(board)[board.manhattan(pacman)[np.asarray(ghosts)]]
        u = rng.random(cdf.shape[0]) * cdf[:, -1]
        # The first reading whose cumulative probability exceeds u has positive probability.
        return np.argmax(cdf > u[:, None], axis=1)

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


class Sonar(Sensor):
    """The P4 noisy distance: ``max(0, d + e)`` with ``P(e)`` proportional to ``2 ** (w - |e|)``.

    ``d`` is the Manhattan distance from Pacman to the ghost and ``e = -w..w`` (``w = 7`` by
    default). Readings are integers ``0..d_max + w``. Unlike the CS188 code, the mass of
    ``d + e < 0`` is given to reading 0, so ``P(reading | d)`` sums to 1 for every ``d``.
    """

    name = "sonar"

    def __init__(self, width: float = 7) -> None:
        self.width = noise_width("sonar", width)

    def params(self) -> dict[str, float]:
        return {"width": self.width}

    def distance_table(self, max_distance: int) -> np.ndarray:
        return noisy_distance_table(max_distance, self.width)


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

    def __init__(self, width: float = 2) -> None:
        self.width = noise_width("colour", width)

    def params(self) -> dict[str, float]:
        return {"width": self.width}

    def distance_table(self, max_distance: int) -> np.ndarray:
        noisy = noisy_distance_table(max_distance, self.width)
        band = np.searchsorted(np.array(self.BANDS), np.arange(noisy.shape[1]), side="right")
        table = np.zeros((max_distance + 1, len(self.labels)))
        for b in range(len(self.labels)):
            table[:, b] = noisy[:, band == b].sum(axis=1)
        return table


SENSORS: dict[str, type[Sensor]] = {s.name: s for s in (Sonar, Colour)}
SENSORS["color"] = Colour


def make_sensor(spec: str) -> Sensor:
    """A sensor from its registry name and parameters, e.g. ``sonar`` or ``colour:width=1``."""
    name, params = parse_spec(spec, "sensor")
    if name not in SENSORS:
        raise GhostbustersError(f"unknown sensor {name!r}; choose from sonar, colour")
    return construct("sensor", name, SENSORS[name], params, spec)
