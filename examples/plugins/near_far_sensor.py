"""A sensor plug-in: a reading of ``near`` or ``far``, wrong with probability ``miss``.

Every sensor is a table ``P(reading | Manhattan distance)``; the game samples its rows and
the filters read its columns, so this is all a sensor writes. Its parameters are dataclass
fields (``near:radius=2,miss=0.2``):

    ghostbusters run --sensor examples/plugins/near_far_sensor.py:NearFar:radius=2
"""

from dataclasses import dataclass

import numpy as np

from ghostbusters.errors import GhostbustersError
from ghostbusters.models.sensors import SENSORS, Sensor


@SENSORS.add
@dataclass(frozen=True)
class NearFar(Sensor):
    """Says near within radius cells, far beyond, and is wrong with probability miss."""

    radius: int = 3
    miss: float = 0.1
    name = "nearfar"
    labels = ("near", "far")
    positional = "radius"

    def __post_init__(self):
        if not 0 <= self.miss <= 1:
            raise GhostbustersError(f"sensor nearfar: miss must be in [0, 1], got {self.miss}")

    def distance_table(self, max_distance):
        near = np.arange(max_distance + 1) <= self.radius
        p_near = np.where(near, 1 - self.miss, self.miss)
        return np.stack([p_near, 1 - p_near], axis=1)
