"""What every pygame window shares (display/window_base.py): quit, help, resize, speed keys.

Each window (play, replay, stationary, bust) is built off-screen on the dummy driver and fed
posted pygame events, so the whole path event -> handle -> key/resize is exercised.
"""

from __future__ import annotations

import pygame
import pytest

from ghostbusters.board import load_layout
from ghostbusters.display.bust import BustGame, BustWindow
from ghostbusters.display.replay_view import ReplayData, ReplayWindow
from ghostbusters.display.stationary_view import StationaryWindow
from ghostbusters.display.window import PANE_GAP, PlaySetup, PlayWindow
from ghostbusters.display.window_base import MAX_FPS, MIN_CELL, MIN_FPS, fit_cell
from ghostbusters.game.agents import make_agent
from ghostbusters.game.loop import Hunter, play_game
from ghostbusters.game.record import Recorder, read_record
from ghostbusters.inference.spec import make_inference
from ghostbusters.models.ghosts import make_ghost_model
from ghostbusters.models.sensors import make_sensor
from ghostbusters.world import World

KINDS = ("play", "compare", "replay", "stationary", "bust")


pytestmark = pytest.mark.usefixtures("pygame_display")


@pytest.fixture(scope="module")
def hunt():
    return load_layout("smallHunt")


@pytest.fixture(scope="module")
def data(hunt, tmp_path_factory):
    path = tmp_path_factory.mktemp("windows") / "game.json"
    hunter = Hunter(make_inference("exact"), make_agent("greedy"))
    play_game(World(hunt, (make_ghost_model("clockwise"),) * 2, make_sensor("sonar"), 12),
              hunter, seed=1, listeners=[Recorder(path, seed=1)])
    return ReplayData(read_record(path))


def make_window(kind: str, hunt, data):
    models = (make_ghost_model("clockwise"),) * 2
    if kind in ("play", "compare"):
        specs = ("exact", "exact-ghost") if kind == "compare" else ("exact",)
        return PlayWindow(PlaySetup(World(hunt, models, make_sensor("sonar")), specs=specs,
                                    seed=2))
    if kind == "replay":
        return ReplayWindow(data)
    if kind == "stationary":
        return StationaryWindow(hunt, make_ghost_model("clockwise"))
    room = load_layout("room")
    return BustWindow(lambda s: BustGame(World(room, models[:1], make_sensor("colour")),
                                         make_inference("exact"), s), 0)


def first_view(w):
    return w.views[0] if hasattr(w, "views") else w.view


def post(event_type: int, **kw) -> None:
    pygame.event.post(pygame.event.Event(event_type, **kw))


def post_key(key: int, char: str = "") -> None:
    post(pygame.KEYDOWN, key=key, unicode=char, mod=0)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("how", ("q", "escape", "close"))
def test_every_window_quits_on_q_escape_and_the_close_button(kind, how, hunt, data):
    w = make_window(kind, hunt, data)
    assert w.process_events()  # nothing queued: still running
    if how == "close":
        post(pygame.QUIT)
    else:
        post_key(pygame.K_q if how == "q" else pygame.K_ESCAPE)
    assert not w.process_events() and not w.running


@pytest.mark.parametrize("kind", KINDS)
def test_every_window_toggles_help_on_h_and_draws_it_over_the_board(kind, hunt, data):
    w = make_window(kind, hunt, data)
    plain = pygame.surfarray.array3d(w.draw()).copy()
    post_key(pygame.K_h, "h")
    assert w.process_events() and w.help
    shown = pygame.surfarray.array3d(w.draw()).copy()
    assert (shown != plain).any()
    post_key(pygame.K_h, "h")
    assert w.process_events() and not w.help
    assert (pygame.surfarray.array3d(w.draw()) == plain).all()


@pytest.mark.parametrize("kind", ("play", "compare", "replay", "stationary"))
def test_every_resizable_window_refits_its_cells_to_the_new_size(kind, hunt, data):
    w = make_window(kind, hunt, data)
    panes = len(w.views) if kind in ("play", "compare") else 1
    gap = PANE_GAP if panes > 1 else 0
    view = first_view(w)
    # The status bar of 9-pixel cells (its text and legend follow the cell size).
    status = type(view)(view.board, 9, view.num_ghosts, view.sensor).status_height
    # Room for exactly 9-pixel cells, one pixel short of 10 in both directions.
    width = panes * hunt.width * 10 + (panes - 1) * gap - 1
    height = hunt.height * 10 + status - 1
    post(pygame.VIDEORESIZE, w=width, h=height, size=(width, height))
    assert w.process_events()
    assert w.cell == 9 and first_view(w).cell == 9
    assert w.size[0] <= width and w.size[1] <= height
    post(pygame.VIDEORESIZE, w=10, h=10, size=(10, 10))  # far too small: the floor holds
    w.process_events()
    assert w.cell == MIN_CELL


def test_bust_window_fits_its_cells_to_a_resized_window(hunt, data):
    w = make_window("bust", hunt, data)
    before = w.view.cell
    post(pygame.VIDEORESIZE, w=1600, h=1000, size=(1600, 1000))
    assert w.process_events()
    assert w.view.cell > before and w.size[0] <= 1600 and w.size[1] <= 1000


@pytest.mark.parametrize("kind", ("play", "replay"))
def test_speed_keys_scale_fps_by_half_again_within_the_range(kind, hunt, data):
    w = make_window(kind, hunt, data)
    start = w.fps
    post_key(pygame.K_EQUALS, "+")
    w.process_events()
    assert w.fps == pytest.approx(start * 1.5)
    post_key(pygame.K_KP_MINUS, "-")
    w.process_events()
    assert w.fps == pytest.approx(start)
    for _ in range(40):
        post_key(pygame.K_EQUALS, "+")
    w.process_events()
    assert w.fps == MAX_FPS
    for _ in range(60):
        post_key(pygame.K_MINUS, "-")
    w.process_events()
    assert w.fps == MIN_FPS


def test_fit_cell_is_the_largest_cell_that_fits(hunt):
    for width, height, panes in [(800, 400, 1), (1300, 420, 2), (2000, 300, 3), (50, 50, 2)]:
        cell = fit_cell(hunt, width, height, 60, panes, PANE_GAP)
        fits = [c for c in range(1, 200) if panes * hunt.width * c + (panes - 1) * PANE_GAP
                <= width and hunt.height * c + 60 <= height]
        assert cell == max(fits + [MIN_CELL])
