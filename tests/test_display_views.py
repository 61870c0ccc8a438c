"""The registered views and their key tables, the live controls, and the board's drawing:
the jail, overlapping ghosts, particles, the legend, text that scales, large boards.

Everything is drawn off-screen on the dummy driver and checked by its pixels.
"""

from __future__ import annotations

import numpy as np
import pygame
import pytest

from ghostbusters.board import load_layout
from ghostbusters.display import colours as pal
from ghostbusters.display.board_view import BoardView, Frame, fit_scale, jail_squares
from ghostbusters.display.bust import BustGame, BustWindow
from ghostbusters.display.render import FrameSpec, render_frame
from ghostbusters.display.replay_view import ReplayData, ReplayWindow
from ghostbusters.display.shell import VIEWS, key_table, views
from ghostbusters.display.stationary_view import StationaryWindow
from ghostbusters.display.window import PlaySetup, make_play_window
from ghostbusters.game.agents import make_agent
from ghostbusters.game.loop import Hunter, play_game
from ghostbusters.game.record import Recorder, read_record
from ghostbusters.inference.spec import make_inference
from ghostbusters.models.ghosts import make_ghost_model
from ghostbusters.models.sensors import make_sensor
from ghostbusters.world import World

pytestmark = pytest.mark.usefixtures("pygame_display")
KINDS = ("play", "compare", "bust", "replay", "stationary")


@pytest.fixture(scope="module")
def hunt():
    return load_layout("smallHunt")


@pytest.fixture(scope="module")
def data(hunt, tmp_path_factory):
    path = tmp_path_factory.mktemp("views") / "game.json"
    hunter = Hunter(make_inference("exact"), make_agent("greedy"))
    play_game(World(hunt, (make_ghost_model("clockwise"),) * 2, make_sensor("sonar"), 12), hunter,
              seed=1, listeners=[Recorder(path, seed=1)])
    return ReplayData(read_record(path))


def setup_for(board, specs=("exact",), agent=None, **kw) -> PlaySetup:
    return PlaySetup(World(board, (make_ghost_model("clockwise"),) * 2, make_sensor("sonar")),
                     specs=list(specs), agent=agent, seed=2, **kw)


def make_window(kind, hunt, data):
    if kind in ("play", "compare"):
        specs = ("exact", "particle:200") if kind == "compare" else ("exact",)
        return make_play_window(setup_for(hunt, specs))
    if kind == "replay":
        return ReplayWindow(data)
    if kind == "stationary":
        return StationaryWindow(hunt, make_ghost_model("clockwise"))
    room = load_layout("room")
    return BustWindow(lambda s: BustGame(World(room, (make_ghost_model("clockwise"),),
                                               make_sensor("colour")), make_inference("exact"), s), 0)


# -- the views and their key tables -----------------------------------------------------------

def test_every_view_is_registered():
    assert {k for k in views() if VIEWS.builtin(k)} == set(KINDS)  # and plug-ins, if loaded
    assert all(views()[k].name == k for k in KINDS)


@pytest.mark.parametrize("kind", KINDS)
def test_each_views_key_table_drives_it_and_generates_its_help(kind, hunt, data):
    w = make_window(kind, hunt, data)
    assert type(w).name == kind
    for binding in w.KEYS:
        assert callable(getattr(w, binding.method)), binding
    rows = key_table(kind)
    assert rows == w.help_rows() or w.panning
    assert ("H", "this help") in rows and rows[-1] == ("Q / Esc", "quit")
    # Every key of the table does something without failing (quit last).
    for binding in w.KEYS:
        if binding.method == "quit":
            continue
        for name in binding.names[:1] or ("",):
            w.key(name, binding.chars[0] if binding.chars else "")
        w.draw()
    w.help = True
    plain_help = w.draw().copy()
    placed = w.help_layout("Keys")
    # Two aligned columns: every action starts at one x, right of the widest keys (a long
    # action wraps onto lines of its own in the second column).
    left = placed[0][1][0]
    acts = [p for p in placed[1:] if p[1][0] != left]
    keys = [p for p in placed[1:] if p[1][0] == left and p[1][1] >= acts[0][1][1]]  # after the goal
    assert len(keys) == len(rows) <= len(acts)
    assert len({x for _, (x, _) in acts}) == 1
    assert acts[0][1][0] > max(x + s.get_width() for s, (x, _) in keys)
    w.help = False
    assert (pygame.surfarray.array3d(plain_help) != pygame.surfarray.array3d(w.draw())).any()
    w.key("q")
    assert not w.running


def test_shift_d_draws_particles_as_dots(hunt):
    w = make_play_window(setup_for(hunt, ("particle:400",)))
    module = w.match.hunter.inference
    before = pygame.surfarray.array3d(w.draw()).copy()
    w.key("d", "D")  # Shift+D (a plain d moves East)
    assert w.show_particles and w.match.event.evidence.turn == 0
    after = pygame.surfarray.array3d(w.draw())
    view = w.view
    cells = np.unique(module.particles[0])
    hits = 0
    for cell in cells[:20].tolist():
        x, y = view._px(view._col[cell] + 0.3, view._row[cell] + 0.3)  # ghost 1's spot
        hits += tuple(after[x, y]) == view.ghost_colour(0)
    assert hits >= 15
    assert (before != after).any()


# -- live controls ---------------------------------------------------------------------------

def test_live_controls_change_the_models_and_are_recorded(hunt, tmp_path):
    w = make_play_window(setup_for(hunt, ("particle:300",), record=tmp_path / "rec"))
    game = w.match.session.game
    for _ in range(3):
        w.key("right")
    w.key("]", "]")
    assert game.sensor.spec() == "sonar:width=8" and w.sensor is game.sensor
    w.key(".", ">")
    assert [m.spec() for m in game.ghost_models] == ["clockwise:p=0.9"] * 2
    assert game.ghost_models[0] is game.ghost_models[1]  # one model, shared as before
    w.key("]", "}")
    module = w.match.hunter.inference
    assert module.particles.shape == (2, 600) and w.specs == ["particle:particles=600"]
    assert np.allclose(module.beliefs.sum(axis=1), 1.0)
    w.draw()
    status = {key[0] for key in w.view._texts}
    assert any("sonar width 8" in s and "p 0.9" in s and "particles 600" in s for s in status)
    for _ in range(2):
        w.key("left")
    w.close()
    record = read_record(tmp_path / "rec" / "game.json")
    changes = record.meta["changes"]
    assert [c["turn"] for c in changes] == [3, 3, 3]
    assert changes[-1]["sensor"] == "sonar:width=8" and changes[-1]["particles"] == 600
    assert changes[1]["ghosts"] == ["clockwise:p=0.9"] * 2


def test_live_changes_are_deterministic(hunt):
    def played():
        w = make_play_window(setup_for(hunt, ("particle:200", "exact"), agent="greedy"))
        for k in range(12):
            w.match.step()
            if k == 3:
                w.key("[", "[")
            if k == 6:
                w.key("[", "{")
        return [b.copy() for b in w.match.pane_beliefs()], w.match.session.game.ghosts.copy()

    (a, ga), (b, gb) = played(), played()
    assert all(np.array_equal(x, y) for x, y in zip(a, b)) and np.array_equal(ga, gb)


def test_a_setting_the_game_lacks_says_so(hunt):
    w = make_play_window(setup_for(hunt, ("exact",)))
    w.key("]", "}")
    assert w.message == "no particle filter here"
    assert w.specs == ["exact"]


# -- the board -------------------------------------------------------------------------------

def test_captured_ghosts_sit_in_the_jail(hunt):
    view = BoardView(hunt, 20, 4)
    jail = jail_squares(hunt)
    assert len(jail) >= 4  # the CS188 jail strip

    def jail_colours(surface, k):
        x, y = jail[k].tolist()
        row = hunt.height - 1 - y
        block = pygame.surfarray.array3d(surface)[x * 20: x * 20 + 20, row * 20: row * 20 + 20]
        return {tuple(c) for c in block.reshape(-1, 3)}

    beliefs = np.full((4, hunt.n), 1.0 / hunt.n)
    surface = pygame.Surface(view.size)
    view.draw(surface, Frame(beliefs=beliefs, pacman=0, readings=(3, 4, 5, 6)))
    assert all(view.ghost_colour(g) not in jail_colours(surface, g) for g in range(4))
    beliefs[2] = 0.0
    view.draw(surface, Frame(beliefs=beliefs, pacman=0, readings=(3, 4, None, 6)))
    assert view.ghost_colour(2) in jail_colours(surface, 2)  # ghost 3 caught: in box 3
    assert all(view.ghost_colour(g) not in jail_colours(surface, g) for g in (0, 1, 3))


def test_overlapping_ghosts_keep_their_own_hues(hunt):
    cell = hunt.index(5, 4)
    beliefs = np.zeros((2, hunt.n))
    beliefs[:, cell] = 0.6
    beliefs[0, 0] = beliefs[1, 1] = 0.4
    view = BoardView(hunt, 24, 2)
    surface = pygame.Surface(view.size)
    view.draw(surface, Frame(beliefs=beliefs))
    r = view.cell_rect(cell)
    assert tuple(surface.get_at(r.center))[:3] == view.ghost_colour(0)
    assert tuple(surface.get_at((r.x + 1, r.centery)))[:3] == view.ghost_colour(1)  # outline
    # Where only ghost 1 is, no outline.
    r0 = view.cell_rect(0)
    assert tuple(surface.get_at((r0.x + 1, r0.centery)))[:3] != view.ghost_colour(1)
    okabe = BoardView(hunt, 24, 2, palette="okabe-ito")
    okabe.draw(surface, Frame(beliefs=beliefs))
    assert tuple(surface.get_at(r.center))[:3] == pal.OKABE_ITO[0]
    assert tuple(surface.get_at((r.x + 1, r.centery)))[:3] == pal.OKABE_ITO[1]


def status_pixels(surface, view) -> np.ndarray:
    return pygame.surfarray.array3d(surface)[:, view.board_size[1]:]


def test_the_legend_explains_icons_and_markers(hunt):
    beliefs = np.full((2, hunt.n), 1.0 / hunt.n)
    frame = Frame(beliefs=beliefs, pacman=0, readings=(3, 4))
    with_legend, without = BoardView(hunt, 24, 2), BoardView(hunt, 24, 2, legend=())
    a, b = pygame.Surface(with_legend.size), pygame.Surface(without.size)
    with_legend.draw(a, frame)
    without.draw(b, frame)
    assert with_legend.status_height > without.status_height
    legend = status_pixels(a, with_legend)
    assert np.all(legend == pal.PACMAN, axis=2).sum() > 20  # the Pacman icon
    assert not np.all(status_pixels(b, without) == pal.PACMAN, axis=2).any()
    labels = {key[0] for key in with_legend._texts}
    assert {"true ghost (G)", "most likely cell (N)", "caught", "peak (linear, L)"} <= labels
    # The strength scale is neutral grey (every ghost's hue follows it), not ghost 1's red.
    px = legend.astype(int)
    greyish = (np.abs(px[:, :, 0] - px[:, :, 1]) <= 12) & (np.abs(px[:, :, 1] - px[:, :, 2]) <= 12)
    assert (greyish & (px[:, :, 0] > 120)).sum() > 100


def text_height(view, frame) -> int:
    surface = pygame.Surface(view.size)
    view.draw(surface, frame)
    top = view.board_size[1] + 4 + view.line  # the turn/score line
    band = pygame.surfarray.array3d(surface)[:, top: top + view.line]
    rows = np.flatnonzero(np.all(band == pal.DIM_TEXT, axis=2).any(axis=0))
    return int(rows.max() - rows.min() + 1)


def test_status_text_scales_with_the_cells(hunt):
    frame = Frame(beliefs=np.zeros((1, hunt.n)), turn=12, score=-12, title="exact")
    small, big = BoardView(hunt, 20, 1), BoardView(hunt, 60, 1)
    assert big.font.get_height() >= 2 * small.font.get_height() - 4
    assert text_height(big, frame) >= 1.6 * text_height(small, frame)


def test_render_frame_returns_rgb_of_the_window(hunt):
    beliefs = np.full((2, hunt.n), 1.0 / hunt.n)
    frame = Frame(beliefs=beliefs, pacman=hunt.pacman_start, readings=(3, 4))
    rgb = render_frame(FrameSpec(hunt, frame, cell=20))
    view = BoardView(hunt, 20, 2)
    assert rgb.shape == (view.size[1], view.size[0], 3) and rgb.dtype == np.uint8
    surface = pygame.Surface(view.size)
    surface.fill(pal.BACKGROUND)
    view.draw(surface, frame)
    assert np.array_equal(rgb, np.swapaxes(pygame.surfarray.array3d(surface), 0, 1))
    two = render_frame(FrameSpec(hunt, [frame, frame], cell=20))
    assert two.shape[1] > 2 * rgb.shape[1]


# -- large boards ----------------------------------------------------------------------------

def test_a_large_board_opens_fitted_and_pans_and_zooms():
    board = load_layout("open:300x300")
    w = make_play_window(PlaySetup(World(board, (make_ghost_model("clockwise"),),
                                         make_sensor("sonar")), seed=0))
    view = w.view
    assert view.whole and view.scale < 4 and max(view.board_size) <= 760  # fits the screen
    assert not w.panning
    w.handle(pygame.event.Event(pygame.MOUSEWHEEL, x=0, y=4))
    assert w.panning and view.scale > 5 and view.board_size == (view.board_size[0], 760)
    assert view.board_size[0] <= 760
    w.handle(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_LEFT, mod=pygame.KMOD_SHIFT,
                                unicode=""))
    assert w.match.event.evidence.turn == 0  # Shift+arrow pans, it is not a move
    before = view.offset
    w.pan(200, 100)
    assert view.offset[0] > before[0] and view.offset[1] > before[1]
    # A drag pans the other way; a click without a drag is not a pan.
    start = view.offset
    w.handle(pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1, pos=(300, 300)))
    w.handle(pygame.event.Event(pygame.MOUSEMOTION, pos=(400, 350), buttons=(1, 0, 0)))
    w.handle(pygame.event.Event(pygame.MOUSEBUTTONUP, button=1, pos=(400, 350)))
    assert view.offset[0] < start[0] and view.offset[1] < start[1]
    # Only the visible cells are drawn, and the cell under a pixel follows the camera.
    c0, c1, r0, r1 = view.visible()
    assert (c1 - c0) * (r1 - r0) < board.n / 4
    cell = view.cell_at((10, 10))
    assert cell >= 0 and view.cell_rect(cell).collidepoint(10, 10)
    w.draw()


def test_resizing_refits_small_and_huge_boards(hunt):
    w = make_play_window(setup_for(hunt))
    w.resize(1500, 1000)
    assert w.view.whole and w.size[0] <= 1500 and w.size[1] <= 1000
    assert w.view.cell > 40 and w.view._walls is not None  # rims and grid at the larger cells
    board = load_layout("open:300x300")
    big = make_play_window(PlaySetup(World(board, (make_ghost_model("clockwise"),),
                                           make_sensor("sonar")), seed=0))
    big.resize(500, 500)
    assert big.view.whole and big.size[0] <= 500 and big.size[1] <= 500
    assert big.view.scale < 2


def test_particle_keys_keep_the_panes_counts_apart(hunt):
    w = make_play_window(setup_for(hunt, ("exact", "particle:300", "particle:25,ess=0.5")))
    w.key("]", "}")
    assert w.specs == ["exact", "particle:particles=600", "particle:particles=50,ess=0.5"]
    assert [m.particles.shape[1] for m in w.match.pane_modules()[1:]] == [600, 50]
    w.key("[", "{")
    w.key("[", "{")
    assert w.specs[1:] == ["particle:particles=150", "particle:particles=12,ess=0.5"]


def test_a_zoomed_in_view_draws_no_piece_whose_cell_it_does_not_show():
    # On a huge board pieces are drawn larger than their cells, kept whole inside the view on
    # a corner cell; zoomed in elsewhere, Pacman's corner is out of view and so is he.
    board = load_layout("open:1000x1000")
    view = BoardView(board, fit_scale(board), 1, viewport=(760, 760))
    area = pygame.Rect((0, 0), view.board_size)
    corner = board.pacman_start  # the bottom-left cell
    assert view.whole and area.contains(view.piece_rect(corner))
    w, h = view.board_size
    view.zoom_by(4.0, at=(w - 1, 0))  # towards the top-right corner
    assert not area.colliderect(view.cell_rect(corner))
    assert not area.colliderect(view.piece_rect(corner))
    shown = view.cell_at((w // 2, h // 2))
    assert area.contains(view.piece_rect(shown))


def zoomed_in_window(layout="open:300x300"):
    board = load_layout(layout)
    w = make_play_window(PlaySetup(World(board, (make_ghost_model("clockwise"),),
                                         make_sensor("sonar")), specs=["particle:500"], seed=0))
    w.handle(pygame.event.Event(pygame.MOUSEWHEEL, x=0, y=6))  # in, about the middle
    assert w.panning
    return w


def test_c_centres_on_pacman_and_m_on_the_strongest_belief():
    w = zoomed_in_window()
    view, board = w.view, w.view.board
    pacman = w.match.event.evidence.pacman
    w_px, h_px = view.board_size
    assert not pygame.Rect(0, 0, w_px, h_px).collidepoint(view.centre(pacman))  # out of view
    w.key("c")
    x, y = view.centre(pacman)
    # Pacman's corner cell: clamped to the board's edge, it is in view, at the corner.
    assert 0 <= x < w_px and 0 <= y < h_px and view.offset == (0.0, board.height - h_px / view.scale)
    beliefs = w.match.event.beliefs
    best = int(np.argmax(beliefs.max(axis=0)))
    w.key("m")
    bx, by = view.centre(best)
    clamped = view.offset[0] in (0.0, board.width - w_px / view.scale)
    assert abs(bx - w_px / 2) <= view.scale or clamped
    assert view.cell_at((bx, by)) == best and w.match.event.evidence.turn == 0  # no move made
    help_rows = w.help_rows()
    assert ("C", "centre on Pacman") in help_rows and ("M", "centre on the strongest belief") \
        in help_rows and help_rows[-1] == ("Q / Esc", "quit")
    # On a board seen whole the keys move nothing and the help leaves them out.
    small = make_play_window(setup_for(load_layout("smallHunt")))
    small.key("c")
    small.key("m")
    assert small.view.offset == (0.0, 0.0) and ("C", "centre on Pacman") not in small.help_rows()


def test_the_zoom_indicator_says_how_far_in_and_how_much_is_shown():
    from ghostbusters.display.layers.marks import zoom_text

    assert zoom_text(4.0, 0.0625) == "zoom 4x \u00b7 6.2% of the board"
    assert zoom_text(12.3, 0.2) == "zoom 12x \u00b7 20% of the board"
    assert zoom_text(1.5, 0.0004) == "zoom 1.5x \u00b7 <0.1% of the board"
    w = zoomed_in_window()
    w.draw()
    (box,) = w.layout_boxes()["zoom"]
    zoom, shown = w.view.camera.zoom_level()
    assert zoom > 2 and 0 < shown < 0.25
    assert zoom_text(zoom, shown) in {key[0] for key in w.view._texts}
    board = w.layout_boxes()["board"][0]
    assert board.contains(box) and box.right > board.centerx and box.bottom < board.centery
    # Seen whole (a snapshot, the fitted window): no indicator.
    fitted = make_play_window(PlaySetup(World(load_layout("open:300x300"),
                                              (make_ghost_model("clockwise"),),
                                              make_sensor("sonar")), seed=0))
    fitted.draw()
    assert fitted.view.whole and fitted.layout_boxes()["zoom"] == []


def test_q_closes_a_huge_board_at_once_with_no_per_cell_work(monkeypatch, capsys):
    """The loop's last drawing is the frame before Q: after the key nothing is drawn, no cell
    coloured, no belief read; the window is gone before close() writes what it has."""
    from ghostbusters.display import colours, shell
    from ghostbusters.display.layers.beliefs import BeliefLayer
    from ghostbusters.display.layers.marks import MarkerLayer
    from ghostbusters.display.render import Renderer

    w = zoomed_in_window("open:1000x1000")
    w.draw()
    w.offscreen = False  # shown in the loop's window from here: it prints the score
    events: list[str] = []
    monkeypatch.setattr(shell, "open_screen", lambda size, hint=None: pygame.Surface(size))
    real_quit = pygame.display.quit
    monkeypatch.setattr(pygame.display, "quit", lambda: (events.append("window closed"),
                                                         real_quit()))
    monkeypatch.setattr(pygame.display, "get_surface", lambda: w.screen)
    monkeypatch.setattr(pygame.display, "flip", lambda: None)
    real_close = type(w).close
    monkeypatch.setattr(type(w), "close", lambda self: (events.append("close"), real_close(self)))

    def no_cells(*args, **kw):
        raise AssertionError("per-cell work after Q")

    for owner, name in ((colours, "blend"), (BeliefLayer, "draw"), (MarkerLayer, "draw"),
                        (Renderer, "draw"), (type(w), "frames")):
        monkeypatch.setattr(owner, name, no_cells)
    pygame.event.clear()
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_q, mod=0, unicode="q"))
    assert shell.run_loop(lambda screen: w, (800, 600)) == 0
    assert events == ["window closed", "close"]
    assert "left at turn 0" in capsys.readouterr().out


def test_the_markers_search_the_beliefs_once_per_turn(hunt):
    from ghostbusters.display.layers.marks import MarkerLayer

    view = BoardView(hunt, 20, 2)
    (layer,) = [x for x in view.layers if isinstance(x, MarkerLayer)]
    beliefs = np.zeros((2, hunt.n))
    beliefs[0, 7], beliefs[1, 30] = 1.0, 1.0
    frame = Frame(beliefs=beliefs, turn=3, numbers="argmax")
    first = layer.most_likely(frame)
    assert first == [(0, 7), (1, 30)] and layer.most_likely(frame) is first  # kept
    moved = beliefs.copy()
    moved[1, 30], moved[1, 31] = 0.0, 1.0
    assert layer.most_likely(Frame(beliefs=moved, turn=4, numbers="argmax")) == [(0, 7), (1, 31)]
    caught = moved.copy()
    caught[0] = 0.0  # a caught ghost has no marker
    assert layer.most_likely(Frame(beliefs=caught, turn=5, numbers="argmax")) == [(1, 31)]
