"""The models shared by the simulator and inference: how ghosts move and what Pacman senses."""

from ghostbusters.models.ghosts import (
    GHOST_MODELS,
    Clockwise,
    Dispersing,
    GhostModel,
    GoSouth,
    RandomWalk,
    Stationary,
    Transition,
    make_ghost_model,
)
from ghostbusters.models.sensors import SENSORS, Colour, Sensor, Sonar, make_sensor

__all__ = [
    "GHOST_MODELS",
    "SENSORS",
    "Clockwise",
    "Colour",
    "Dispersing",
    "GhostModel",
    "GoSouth",
    "RandomWalk",
    "Sensor",
    "Sonar",
    "Stationary",
    "Transition",
    "make_ghost_model",
    "make_sensor",
]
