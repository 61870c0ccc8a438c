"""The layout follows the window: at three window sizes the board, the status bar's text
items and the legend never overlap, and they and the help box stay inside the window (play and
bust mode, off-screen on the dummy driver)."""

from __future__ import annotations

import itertools

import pygame
import pytest

from ghostbusters.board import load_layout
from ghostbusters.display import colours as pal
from ghostbusters.display.bust import BustGame, BustWindow
from ghostbusters.display.window import PlaySetup, PlayWindow
from ghostbusters.inference.spec import make_inference
from ghostbusters.models.ghosts import make_ghost_model
from ghostbusters.models.sensors import make_sensor
from ghostbusters.world import World

pytestmark = pytest.mark.usefixtures("pygame_display")

#: ``None``: the window's own default size.
SIZES = ((480, 600), None, (1600, 1000))


def play_window() -> PlayWindow:
    hunt = load_layout("smallHunt")
    return PlayWindow(PlaySetup(World(hunt, (make_ghost_model("clockwise"),) * 2,
                                      make_sensor("sonar")), seed=0))


def bust_window() -> BustWindow:
    room = load_layout("smallHunt")
    world = World(room, (make_ghost_model("clockwise"),) * 2, make_sensor("colour"))
    w = BustWindow(lambda s: BustGame(world, make_inference("exact"), s), 0)
    w.game.probe(int(w.game.board.n // 2))
    w.game.wait()
    w.advice = True  # the longest note: readings, misses and the advisor's cell
    w.armed = False
    return w


def laid_out(make, size, help_on):
    w = make()
    if size is not None:
        w.resize(*size)
        w.screen = pygame.Surface(size)
        w.offscreen = False
    w.help = help_on
    w.draw()
    return w, w.screen.get_rect()


@pytest.mark.parametrize("size", SIZES, ids=("480", "default", "1600x1000"))
@pytest.mark.parametrize("make", (play_window, bust_window), ids=("play", "bust"))
def test_layout_boxes_are_apart_and_inside_the_window(make, size):
    for help_on in (False, True):
        w, screen = laid_out(make, size, help_on)
        boxes = w.layout_boxes()
        assert boxes["board"] and len(boxes["status"]) >= 3 and boxes["legend"]
        assert bool(boxes["help"]) == help_on
        drawn = [(k, r) for k in ("board", "status", "legend") for r in boxes[k]]
        for name, r in drawn + [("help", r) for r in boxes["help"]]:
            assert screen.contains(r), (name, r, screen)
        for (a, ra), (b, rb) in itertools.combinations(drawn, 2):
            assert not ra.colliderect(rb), (a, ra, b, rb)


@pytest.mark.parametrize("make", (play_window, bust_window), ids=("play", "bust"))
def test_a_larger_window_scales_the_board_up_and_centres_it(make):
    small, _ = laid_out(make, (480, 600), False)
    big, screen = laid_out(make, (1600, 1000), False)
    assert big.view.cell > small.view.cell
    board = big.layout_boxes()["board"][0]
    status = big.view.status
    # Centred: the same margin left and right (to a pixel), and above and below the view.
    assert abs(board.left - (screen.width - board.right)) <= 1
    assert abs(board.top - (screen.height - board.bottom - status.height)) <= 1


def test_bust_clicks_land_on_the_cell_drawn_there_in_a_centred_view():
    w, _ = laid_out(bust_window, (1600, 1000), False)
    cell = int(w.game.board.n // 3)
    x, y = w.view.cell_rect(cell, w.renderer.origins()[0]).center
    before = w.game.readings_taken
    w.click_at((x, y))
    assert w.game.readings_taken == before + 1
    assert w.game.probes[-1][0] == cell


# -- the lecture's legend, reading marks and axes ----------------------------------------------

def test_the_readings_legend_says_what_each_colour_means():
    from ghostbusters.display.layers.marks import reading_bands

    assert reading_bands() == [("red", "0\u20131"), ("orange", "2\u20133"), ("yellow", "4\u20135"),
                               ("green", "6+")]
    w = bust_window()
    labels = [e.label for e in w.view.status.entries]
    for text in ("red 0\u20131", "orange 2\u20133", "yellow 4\u20135", "green 6+", "advice (A)"):
        assert text in labels


def test_the_axes_number_the_advisors_column_and_row_where_they_are_drawn():
    w = bust_window()
    action, cell = w.advisor.suggest(w.game)
    x, y = w.game.board.cell(cell)
    assert f"({x},{y})" in w.frame().note
    with_axes = pygame.surfarray.array3d(w.draw()).copy()
    w.frame = lambda frame=w.frame: _without_axes(frame())
    plain = pygame.surfarray.array3d(w.draw())
    view, (ox, oy) = w.view, w.renderer.origins()[0]
    # The label of column x sits in the bottom edge's square under the advised cell; the label
    # of row y in the left edge's square level with it; and nowhere else on those squares.
    under = view.camera.cell_rect(cell).move(ox, oy)
    bottom = under.move(0, y * under.height)  # the cell's screen row is height - 1 - y
    left = under.move(-x * under.width, 0)
    for square in (bottom, left):
        area = (slice(square.left, square.right), slice(square.top, square.bottom))
        assert (with_axes[area] != plain[area]).any(), square


def _without_axes(frame):
    from dataclasses import replace

    from ghostbusters.display.frame import Axes

    return replace(frame, overlays=tuple(o for o in frame.overlays if not isinstance(o, Axes)))


def test_probe_readings_frame_the_probed_cell_in_the_readings_colour():
    w = bust_window()
    cell, readings = w.game.probes[-1]
    seen = min(r for r in readings if r is not None)
    colour = pal.READING_COLOURS[w.game.sensor.labels[seen]]
    w.advice = False
    image = pygame.surfarray.array3d(w.draw())
    r = w.view.cell_rect(cell, w.renderer.origins()[0])
    thick = max(3, w.view.cell // 8)
    # The frame's middle, on each side of the cell.
    for px, py in ((r.left + 1 + thick // 2, r.centery), (r.right - 2 - thick // 2, r.centery),
                   (r.centerx, r.top + 1 + thick // 2), (r.centerx, r.bottom - 2 - thick // 2)):
        assert tuple(image[px, py]) == colour, (px, py)


# -- onboarding ----------------------------------------------------------------------------------

def shown(make):
    w = make()
    w.screen = pygame.Surface(w.size)
    w.offscreen = False  # as in a window
    return w


@pytest.mark.parametrize("make, hint", ((play_window, "H: help \u00b7 arrows: move"),
                                        (bust_window, "H: help \u00b7 click a cell: reading")),
                         ids=("play", "bust"))
def test_the_hint_shows_until_the_first_key(make, hint):
    w = shown(make)
    status = (w.frames()[0] if hasattr(w, "frames") else w.frame()).status
    assert status.startswith(hint)
    w.handle(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_g, unicode="g", mod=0))
    status = (w.frames()[0] if hasattr(w, "frames") else w.frame()).status
    assert hint not in status
    assert "H: help" not in (make().frame().status if make is bust_window else make().frames()[0].status)


def test_the_help_says_the_goal_and_what_the_readings_mean():
    play, bust = shown(play_window), shown(bust_window)
    assert play.help_lines()[0].startswith("Goal: catch every ghost")
    assert "noisy distance" in play.help_lines()[0]
    lines = " ".join(bust.help_lines())
    assert lines.startswith("Goal: bust every ghost")
    assert "red 0\u20131, orange 2\u20133, yellow 4\u20135, green 6+" in lines
    bust.help = True
    bust.draw()
    texts = len(bust.help_layout("Bust mode"))
    assert texts > 1 + 2 * len(bust.help_rows())  # the goal's lines come before the keys


def test_quitting_prints_the_final_score(capsys):
    w = shown(play_window)
    w.match.step(3)
    w.close()
    ev = w.match.event
    assert capsys.readouterr().out == f"left at turn 1: score {ev.score} (seed 0)\n"
    b = shown(bust_window)
    b.close()
    assert capsys.readouterr().out == \
        f"left at turn 3: score {b.game.score}, 1 readings, 0 misses (seed 0)\n"
    off = play_window()  # off-screen (a snapshot, a headless game): nothing to say
    off.close()
    assert capsys.readouterr().out == ""


def test_a_true_ghost_is_not_camouflaged_on_its_own_belief():
    import numpy as np

    from ghostbusters.display.board_view import BoardView
    from ghostbusters.display.frame import Frame
    from ghostbusters.display.layers.pieces import ghost_body

    hunt = load_layout("smallHunt")
    cell = hunt.n // 2
    beliefs = np.zeros((1, hunt.n))
    beliefs[0, cell] = 1.0  # the belief is right: the cell is in the ghost's full hue
    view = BoardView(hunt, 40, 1)
    surface = pygame.Surface(view.size)
    view.draw(surface, Frame(beliefs=beliefs, ghosts=np.array([cell])))
    r = view.cell_rect(cell)
    hue = view.ghost_colour(0)
    assert tuple(surface.get_at((r.x + 2, r.y + 2)))[:3] == hue  # the cell around it
    body = (r.centerx, r.y + int(r.height * 0.68))  # below the eyes, above the hem
    assert tuple(surface.get_at(body))[:3] == ghost_body(hue) != hue
    # The outline, in the ghost's hue, between the body and the cell: a dark rim outside it.
    left = r.x + max(1, r.width // 8)
    row = [tuple(surface.get_at((x, body[1])))[:3] for x in range(left, left + 4)]
    assert (0, 0, 0) in row and hue in row


@pytest.mark.parametrize("size", SIZES, ids=("480", "default", "1600x1000"))
def test_the_zoom_indicator_sits_inside_its_board_apart_from_the_rest(size):
    def huge() -> PlayWindow:
        board = load_layout("open:300x300")
        return PlayWindow(PlaySetup(World(board, (make_ghost_model("clockwise"),),
                                          make_sensor("sonar")), specs=["particle:300"], seed=0))

    for help_on in (False, True):
        w, screen = laid_out(huge, size, False)
        w.zoom(3.0)  # the camera: in, about the middle
        w.help = help_on
        w.draw()
        boxes = w.layout_boxes()
        assert w.panning and len(boxes["zoom"]) == 1
        (zoom,), (board,) = boxes["zoom"], boxes["board"]
        assert screen.contains(zoom) and board.contains(zoom)
        for r in boxes["status"] + boxes["legend"]:
            assert not zoom.colliderect(r), (zoom, r)


@pytest.mark.parametrize("size", ((900, 700), (700, 900), (1280, 720)))
def test_a_huge_board_fits_any_window_with_its_status_bar(size):
    """The fitted view of a board too large for the window keeps its (resized) status bar
    inside the window too: otherwise the pane is left out and the window is empty."""
    board = load_layout("open:300x300")
    w = PlayWindow(PlaySetup(World(board, (make_ghost_model("clockwise"),), make_sensor("sonar")),
                             specs=["particle:300"], seed=0))
    w.resize(*size)
    w.screen = pygame.Surface(size)
    w.offscreen = False
    assert w.size[0] <= size[0] and w.size[1] <= size[1]
    surface = w.draw()
    board_box = w.layout_boxes()["board"][0]
    pixels = pygame.surfarray.array3d(surface)[board_box.left:board_box.right,
                                               board_box.top:board_box.bottom]
    assert (pixels != pal.BACKGROUND).any(axis=2).mean() > 0.5  # the board is drawn
    assert w.layout_boxes()["status"]
