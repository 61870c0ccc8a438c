"""What the engine does with a seed, for the web tests to compare a browser's game with."""

from __future__ import annotations

import hashlib

import numpy as np

from ghostbusters.game.agents import make_agent
from ghostbusters.game.loop import Hunter, Listener, play_game
from ghostbusters.inference.spec import make_inference
from ghostbusters.world import World

#: pygame key names of the moves (MOVE_KEYS: 1 up, 2 down, 3 right, 4 left, 0 stay).
MOVE_NAMES = {0: "space", 1: "up", 2: "down", 3: "right", 4: "left"}
#: The same keys as a browser names them (Playwright's keyboard.press).
MOVE_BROWSER = {0: "Space", 1: "ArrowUp", 2: "ArrowDown", 3: "ArrowRight", 4: "ArrowLeft"}


def digest(beliefs) -> str:
    """The web state's ``beliefs``: SHA-256 of the (G, n) float64 beliefs."""
    return hashlib.sha256(np.ascontiguousarray(beliefs, dtype=np.float64).tobytes()).hexdigest()


class _Moves(Listener):
    def __init__(self):
        self.moves, self.last = [], None

    def on_turn(self, event):
        if event.move is not None:
            self.moves.append(event.move)
        self.last = event


def greedy_game(seed: int, layout: str = "smallHunt"):
    """``ghostbusters run --seed SEED --layout LAYOUT`` (greedy, exact): its result, every move
    and the final beliefs' digest."""
    world = World.from_spec(layout, "clockwise", "sonar", None)
    heard = _Moves()
    result = play_game(world, Hunter(make_inference("exact"), make_agent("greedy")), seed=seed,
                       listeners=[heard])
    return result, heard.moves, digest(heard.last.beliefs)
