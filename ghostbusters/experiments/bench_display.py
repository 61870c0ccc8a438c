"""The display's speed figure: one frame of bigHunt with four ghosts' beliefs.

Registered with ``ghostbusters bench`` (listed in ``BENCH_MODULES``). The frame is drawn on an
off-screen Surface, so the figure needs no display; it covers the belief layer, the walls, the
pieces and the status bar, as the window draws them every frame.
"""

from __future__ import annotations

import os

import numpy as np

from ghostbusters.board import load_layout
from ghostbusters.experiments.bench import benchmark, time_call
from ghostbusters.models.sensors import make_sensor


def frame_ms(layout: str = "bigHunt", ghosts: int = 4, quick: bool = False) -> float:
    """Median milliseconds to draw one frame of ``layout`` with ``ghosts`` ghosts' beliefs."""
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    from ghostbusters.display.board_view import BoardView, Frame, default_cell_size

    board = load_layout(layout)
    rng = np.random.default_rng(0)
    beliefs = rng.random((ghosts, board.n)) ** 4
    beliefs /= beliefs.sum(axis=1, keepdims=True)
    view = BoardView(board, default_cell_size(board), ghosts, make_sensor("sonar"))
    surface = view.pg.Surface(view.size)
    ghost_cells = np.array(board.ghost_starts[:ghosts])
    turn = [0]

    def draw() -> None:
        # Beliefs and readings change every frame, as they do in play.
        turn[0] += 1
        b = np.roll(beliefs, turn[0], axis=1)
        readings = tuple(int(r) for r in rng.integers(0, 30, ghosts))
        view.draw(surface, Frame(beliefs=b, pacman=board.pacman_start, readings=readings,
                                 turn=turn[0], score=-turn[0], title="exact",
                                 ghosts=ghost_cells, facing=3))

    return time_call(draw, 0.1 if quick else 0.5) * 1e3


@benchmark("display frame, bigHunt, 4 ghosts' beliefs", "ms", 5)
def _bench_frame(quick: bool) -> float:
    return frame_ms("bigHunt", 4, quick)
