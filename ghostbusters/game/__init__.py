"""The game: its rules, its loop and listeners, and Pacman's agents."""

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
from ghostbusters.game.rules import Game, Streams, streams

__all__ = [
    "AGENTS",
    "Agent",
    "Game",
    "GameResult",
    "GameSession",
    "GreedyAgent",
    "Hunter",
    "Listener",
    "RandomAgent",
    "StopAgent",
    "Streams",
    "TurnEvent",
    "Watcher",
    "make_agent",
    "play_game",
    "streams",
]
