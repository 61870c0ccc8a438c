"""ghostbusters: Pacman hunts ghosts he cannot see, by reasoning over time.

The public API, re-exported from the modules that define it::

    from ghostbusters import World, make_inference, Hunter, make_agent, play_game

    world = World.from_spec(layout="smallHunt", ghosts="clockwise", sensor="sonar")
    result = play_game(world, Hunter(make_inference("exact"), make_agent("greedy")), seed=0)
"""

from __future__ import annotations

TYPE_CHECKING = False  # not typing's: its import is start-up time a Ctrl-C is not yet handled in
if TYPE_CHECKING:  # what the names below are; loaded when first used (see __getattr__)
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

#: Where each name of the public API is defined. Importing the package loads none of them:
#: ``python -m ghostbusters`` sets its Ctrl-C handling before the first heavy import.
_API = {
    "ghostbusters.board": ("MOVES", "Board", "generate_open", "load_layout", "parse_layout"),
    "ghostbusters.errors": ("GhostbustersError", "LayoutError"),
    "ghostbusters.evidence": ("NO_READING", "Evidence", "GhostEvidence"),
    "ghostbusters.game": ("Agent", "Game", "GameResult", "GameSession", "Hunter", "Listener",
                          "TurnEvent", "Watcher", "make_agent", "play_game", "streams"),
    "ghostbusters.game.check": ("check_inference",),
    "ghostbusters.inference": ("GhostInference", "InferenceModule", "ModuleSpec", "make_inference"),
    "ghostbusters.models": ("GhostModel", "Sensor", "make_ghost_model", "make_sensor"),
    "ghostbusters.world": ("World",),
}
_HOME = {name: module for module, names in _API.items() for name in names}


def __getattr__(name: str) -> object:
    """A name of the public API, imported from its module when first asked for."""
    module = _HOME.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def show(session: GameSession, **options: object) -> object:
    """A session's current turn as an image a notebook displays
    (:func:`ghostbusters.display.notebook.show`; needs pygame and Pillow).

    ``options``, each defaulting to what the ``play`` window opens with
    (:data:`ghostbusters.display.defaults.DEFAULTS`): ``show_ghosts`` (False), ``zoom`` (1.0),
    ``palette`` ("default", Okabe-Ito), ``belief_scale`` ("linear"; or "log") and ``numbers``
    (True: each ghost's number on its most likely cell)."""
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
