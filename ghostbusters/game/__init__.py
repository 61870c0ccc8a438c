"""The game: its rules (for a batch of games; one game is the batch of one), its loop and
listeners, many games per call, and Pacman's agents."""

from ghostbusters.game.agents import AGENTS, Agent, GreedyAgent, RandomAgent, StopAgent, make_agent
from ghostbusters.game.loop import (
    GameResult,
    GameSession,
    Hunter,
    Listener,
    TurnEvent,
    Watcher,
    play_game,
)
from ghostbusters.game.rules import Game, Hunts, Streams, streams

__all__ = [
    "AGENTS",
    "Agent",
    "Game",
    "GameResult",
    "GameSession",
    "GreedyAgent",
    "Hunter",
    "Hunts",
    "Listener",
    "RandomAgent",
    "StopAgent",
    "Streams",
    "TurnEvent",
    "Watcher",
    "make_agent",
    "play_game",
    "play_games",
    "streams",
]


def __getattr__(name: str) -> object:
    """``play_games``, loaded when first asked for: many games per call (and the agents' batch
    code it brings) is start-up time every command would pay otherwise."""
    if name == "play_games":
        from ghostbusters.game.batch import play_games

        return play_games
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
