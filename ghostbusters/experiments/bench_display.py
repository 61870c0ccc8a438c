"""The display's speed figures: frames of bigHunt, and of a million-cell board.

Registered with ``ghostbusters bench`` (listed in ``BENCH_MODULES``). Frames are drawn on
off-screen Surfaces, so the figures need no display:

- one frame of bigHunt with four ghosts' beliefs (the belief layer, walls, pieces, status bar,
  as the window draws them every turn);
- a snapshot of ``open:1000x1000`` (a new view, the beliefs coloured, the PNG encoded): its
  time and the peak memory it allocates (``tracemalloc``: numpy's buffers included). Building
  the board and playing to the turn are the board's and the game's costs, not measured here;
- a frame of ``open:1000x1000`` zoomed in and panned every frame (beliefs unchanged, as
  between turns): the interactive frame rate's cost, target 50 ms (20 frames a second);
- the same view with new beliefs every frame (a turn of play): the visible cells recoloured.
"""

from __future__ import annotations

import os
import time
import tracemalloc

import numpy as np

from ghostbusters.board import Board, load_layout
from ghostbusters.experiments.bench import benchmark, time_call
from ghostbusters.models.sensors import make_sensor

HUGE = "open:1000x1000"


def _beliefs(board: Board, ghosts: int) -> np.ndarray:
    rng = np.random.default_rng(0)
    beliefs = rng.random((ghosts, board.n)) ** 4
    return beliefs / beliefs.sum(axis=1, keepdims=True)


def frame_ms(layout: str = "bigHunt", ghosts: int = 4, quick: bool = False) -> float:
    """Median milliseconds to draw one frame of ``layout`` with ``ghosts`` ghosts' beliefs."""
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    from ghostbusters.display.board_view import BoardView, Frame, default_cell_size

    board = load_layout(layout)
    rng = np.random.default_rng(0)
    beliefs = _beliefs(board, ghosts)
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


def snapshot_figures(layout: str = HUGE, ghosts: int = 4, repeats: int = 3) -> tuple[float, float]:
    """(median ms, peak MB) of a snapshot of ``layout``: a new frame renderer fitted to the
    default window, the frame drawn, its PNG encoded."""
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    from ghostbusters.display.board_view import Frame, fit_scale, load_pygame
    from ghostbusters.display.export import encode_png
    from ghostbusters.display.render import Renderer

    load_pygame().font.init()
    board = load_layout(layout)
    beliefs = _beliefs(board, ghosts)
    frame = Frame(beliefs=beliefs, pacman=board.pacman_start, readings=(3,) * ghosts,
                  turn=10, score=-10, title="exact", ghosts=np.array(board.ghost_starts[:ghosts]))
    times, peaks = [], []
    for _ in range(repeats):
        tracemalloc.start()
        start = time.perf_counter()
        for table in ("paint", "jail"):  # nothing kept from the last snapshot
            board.tables.forget(("display", table))
        renderer = Renderer(board, fit_scale(board), ghosts, make_sensor("sonar"),
                            viewport=(1280, 760))
        encode_png(renderer.render([frame]))
        times.append(time.perf_counter() - start)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
    return float(np.median(times) * 1e3), float(max(peaks) / 1e6)


def pan_frame_ms(layout: str = HUGE, ghosts: int = 4, quick: bool = False) -> float:
    """Median ms of a frame of ``layout`` at 4 pixels a cell, the camera panned each frame."""
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    from ghostbusters.display.board_view import BoardView, Frame

    board = load_layout(layout)
    view = BoardView(board, 4, ghosts, make_sensor("sonar"), viewport=(1280, 760))
    surface = view.pg.Surface(view.size)
    frame = Frame(beliefs=_beliefs(board, ghosts), pacman=board.pacman_start,
                  readings=(3,) * ghosts, turn=10, score=-10, title="exact",
                  ghosts=np.array(board.ghost_starts[:ghosts]))
    view.draw(surface, frame)  # the beliefs' colours, once per turn
    step = [1]

    def draw() -> None:
        view.pan(37 * step[0], 23 * step[0])
        if view.offset[0] <= 0 or view.offset[0] >= board.width - 320:
            step[0] = -step[0]
        view.draw(surface, frame)

    return time_call(draw, 0.1 if quick else 0.5) * 1e3


def turn_frame_ms(layout: str = HUGE, ghosts: int = 4, quick: bool = False) -> float:
    """Median ms of a frame of ``layout`` at 4 pixels a cell whose beliefs are new every frame
    (a turn of play): the visible cells are coloured again, the rest of the board never."""
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    from ghostbusters.display.board_view import BoardView, Frame

    board = load_layout(layout)
    view = BoardView(board, 4, ghosts, make_sensor("sonar"), viewport=(1280, 760))
    surface = view.pg.Surface(view.size)
    beliefs = (_beliefs(board, ghosts), np.roll(_beliefs(board, ghosts), 7, axis=1))
    turn = [0]

    def draw() -> None:
        turn[0] += 1
        view.draw(surface, Frame(beliefs=beliefs[turn[0] % 2], pacman=board.pacman_start,
                                 readings=(3,) * ghosts, turn=turn[0], score=-turn[0],
                                 title="exact", ghosts=np.array(board.ghost_starts[:ghosts])))

    return time_call(draw, 0.1 if quick else 0.5) * 1e3


_snapshot: dict[bool, tuple[float, float]] = {}


def _snapshot_once(quick: bool) -> tuple[float, float]:
    if quick not in _snapshot:
        _snapshot[quick] = snapshot_figures(repeats=1 if quick else 3)
    return _snapshot[quick]


@benchmark("display frame, bigHunt, 4 ghosts' beliefs", "ms", 5)
def _bench_frame(quick: bool) -> float:
    return frame_ms("bigHunt", 4, quick)


@benchmark("display snapshot, open:1000x1000, 4 ghosts (render + PNG)", "ms", 1000)
def _bench_snapshot_time(quick: bool) -> float:
    return _snapshot_once(quick)[0]


@benchmark("display snapshot memory, open:1000x1000, 4 ghosts (peak)", "MB", 300)
def _bench_snapshot_memory(quick: bool) -> float:
    return _snapshot_once(quick)[1]


@benchmark("display frame, open:1000x1000 zoomed in, panning", "ms", 50)
def _bench_pan(quick: bool) -> float:
    return pan_frame_ms(HUGE, 4, quick)


@benchmark("display frame, open:1000x1000 zoomed in, new beliefs each turn", "ms", 50)
def _bench_turn(quick: bool) -> float:
    return turn_frame_ms(HUGE, 4, quick)
