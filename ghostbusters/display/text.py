"""The text board: the map with Pacman and each ghost's most likely cell, one frame per turn."""

from __future__ import annotations

import sys
from typing import TextIO, cast

import numpy as np

from ghostbusters.board import MOVES, Board
from ghostbusters.game.loop import Listener, TurnEvent
from ghostbusters.game.rules import Game, Streams
from ghostbusters.models.sensors import Sensor


def render_text(
    board: Board,
    pacman: int,
    beliefs: np.ndarray,
    ghosts: np.ndarray | None = None,
) -> str:
    """The board as text: ``P`` Pacman, ``1``..``9`` each living ghost's most likely cell,
    and, when ``ghosts`` is given, ``G`` on the true cells (``*`` where a guess is right)."""
    marks: dict[int, str] = {}
    for g in np.flatnonzero(beliefs.sum(axis=1) > 0):
        marks[int(np.argmax(beliefs[g]))] = str((g + 1) % 10)
    if ghosts is not None:
        for cell in ghosts[ghosts >= 0].tolist():
            marks[cell] = "*" if cell in marks else "G"
    marks[pacman] = "P"
    return board.ascii(marks)


class TextDisplay(Listener):
    """Prints the board after every turn, with the readings and the score."""

    def __init__(self, show_ghosts: bool = False, out: TextIO | None = None) -> None:
        self.show_ghosts = show_ghosts
        self.out = out or sys.stdout

    def on_start(self, game: Game, streams: Streams) -> None:
        self.board: Board = game.board
        self.sensor: Sensor = game.sensor

    def on_turn(self, event: TurnEvent) -> None:
        obs = event.evidence
        readings = "  ".join(
            f"{g + 1}:{self.sensor.format(r)}" for g, r in enumerate(obs.reading_list())
        )
        move = MOVES[event.move] if event.move is not None else "-"
        caught = f"  captured {', '.join(str(g + 1) for g in event.captured)}" if event.captured else ""
        print(f"turn {obs.turn}  move {move}  score {event.score}  readings {readings}{caught}",
              file=self.out)
        ghosts = event.ghosts if self.show_ghosts else None
        print(render_text(self.board, cast(int, obs.pacman), event.beliefs, ghosts),  # a hunt's
              file=self.out)
        print(file=self.out)
