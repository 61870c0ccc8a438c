"""ghostbusters: Pacman hunts ghosts he cannot see, by reasoning over time.

The public API, re-exported from the modules that define it::

    from ghostbusters import World, make_inference, Hunter, make_agent, play_game

    world = World.from_spec(layout="smallHunt", ghosts="clockwise", sensor="sonar")
    result = play_game(world, Hunter(make_inference("exact"), make_agent("greedy")), seed=0)
"""

from ghostbusters.board import MOVES, Board, generate_open, load_layout, parse_layout
from ghostbusters.errors import GhostbustersError, LayoutError
from ghostbusters.evidence import NO_READING, Evidence, GhostEvidence
from ghostbusters.game import (
    Agent,
    Game,
    GameResult,
    GameSession,
    Hunter,
    Listener,
    TurnEvent,
    Watcher,
    make_agent,
    play_game,
    streams,
)
from ghostbusters.game.check import check_inference
from ghostbusters.inference import GhostInference, InferenceModule, ModuleSpec, make_inference
from ghostbusters.models import GhostModel, Sensor, make_ghost_model, make_sensor
from ghostbusters.world import World


def show(session: GameSession, **options: object) -> object:
    """A session's current turn as an image a notebook displays
    (:func:`ghostbusters.display.notebook.show`; needs pygame and Pillow)."""
    from ghostbusters.display.notebook import show as _show

    return _show(session, **options)


__version__ = "0.1.0"

__all__ = [
    "MOVES",
    "NO_READING",
    "Agent",
    "Board",
    "Evidence",
    "Game",
    "GameResult",
    "GameSession",
    "GhostEvidence",
    "GhostInference",
    "GhostModel",
    "GhostbustersError",
    "Hunter",
    "InferenceModule",
    "LayoutError",
    "Listener",
    "ModuleSpec",
    "Sensor",
    "TurnEvent",
    "Watcher",
    "World",
    "check_inference",
    "generate_open",
    "load_layout",
    "make_agent",
    "make_ghost_model",
    "make_inference",
    "make_sensor",
    "parse_layout",
    "play_game",
    "show",
    "streams",
]
