"""ghostbusters: Pacman hunts ghosts he cannot see, by reasoning over time.

The public API, re-exported from the modules that define it::

    from ghostbusters import load_layout, make_ghost_model, make_sensor, make_inference
    from ghostbusters import Hunter, make_agent, play_game
"""

from ghostbusters.board import MOVES, Board, generate_open, load_layout, parse_layout
from ghostbusters.errors import GhostbustersError, LayoutError
from ghostbusters.game import (
    Agent,
    Game,
    GameResult,
    Hunter,
    Listener,
    TurnEvent,
    make_agent,
    play_game,
    streams,
)
from ghostbusters.inference import (
    GhostInference,
    InferenceModule,
    Observation,
    make_inference,
)
from ghostbusters.models import GhostModel, Sensor, make_ghost_model, make_sensor

__version__ = "0.1.0"

__all__ = [
    "MOVES",
    "Agent",
    "Board",
    "Game",
    "GameResult",
    "GhostInference",
    "GhostModel",
    "GhostbustersError",
    "Hunter",
    "InferenceModule",
    "LayoutError",
    "Listener",
    "Observation",
    "Sensor",
    "TurnEvent",
    "generate_open",
    "load_layout",
    "make_agent",
    "make_ghost_model",
    "make_inference",
    "make_sensor",
    "parse_layout",
    "play_game",
    "streams",
]
