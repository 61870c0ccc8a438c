"""The pygame board on the dummy driver: pixels, keys, compare panes, the CLI commands."""

from __future__ import annotations

import numpy as np
import pygame
import pytest

from ghostbusters.board import load_layout
from ghostbusters.cli import main
from ghostbusters.display import colours as pal
from ghostbusters.display.board_view import BoardView, Frame, default_cell_size, render_frame
from ghostbusters.display.window import Match, PlaySetup, PlayWindow, total_variation
from ghostbusters.errors import GhostbustersError
from ghostbusters.models.ghosts import make_ghost_model
from ghostbusters.models.sensors import make_sensor
from ghostbusters.world import World

CELL = 20


@pytest.fixture(scope="module")
def board():
    return load_layout("smallHunt")


pytestmark = pytest.mark.usefixtures("pygame_display")


def setup_for(board, specs=("exact",), agent=None, **kw) -> PlaySetup:
    models = (make_ghost_model("clockwise"),) * 2
    return PlaySetup(world=World(board, models, make_sensor("sonar")),
                     specs=list(specs), agent=agent, seed=3, **kw)


def pixel(surface, view: BoardView, cell: int) -> tuple[int, int, int]:
    return tuple(surface.get_at(view.centre(cell)))[:3]


# -- colours ---------------------------------------------------------------------------------

def test_the_log_scale_and_zero_only_for_zero():
    b = np.array([[1.0, 0.1, 1e-3, 1e-9, 0.0]])
    a = pal.intensity(b, "log")[0]
    assert a[0] == 1.0 and a[4] == 0.0
    assert 1.0 > a[1] > a[2] > 0 and a[3] == pytest.approx(pal.FLOOR_STRENGTH)
    # One decade below the peak loses a third of the range above the floor strength.
    assert a[1] == pytest.approx(pal.FLOOR_STRENGTH + (1 - pal.FLOOR_STRENGTH) * (2 / 3))
    assert not pal.intensity(np.zeros((1, 3)), "log").any()  # a captured ghost draws nothing


def test_the_default_scale_is_linear_with_a_floor_for_real_mass():
    assert pal.DEFAULT_SCALE == "linear"
    assert pal.LINEAR_CUTOFF == 0.1
    b = np.array([[2.0, 1.0, 0.5, 0.2, 0.1, 0.04, 2e-3, 0.0]])  # peak 2
    a = pal.intensity(b)[0]
    floor = pal.LINEAR_FLOOR
    assert a.tolist() == pytest.approx([1.0, floor + (1 - floor) * 0.5, floor + (1 - floor) * 0.25,
                                        floor + (1 - floor) * 0.1, 0.05, 0.02, 1e-3, 0.0])
    assert (np.diff(a) <= 0).all()  # brighter never means less likely
    assert not pal.intensity(np.zeros((1, 3))).any()
    with pytest.raises(GhostbustersError, match="unknown belief scale 'gamma'; choose from linear, log"):
        pal.intensity(b, "gamma")


def test_blend_takes_the_strongest_hue_and_outlines_the_runner_up():
    b = np.array([[1.0, 0.0, 1.0, 1e-4], [0.0, 0.0, 1.0, 1.0]])
    out = pal.blend(b)
    assert tuple(out[0]) == pal.ghost_colour(0)
    assert tuple(out[1]) == pal.FLOOR
    # Overlap: never a mixed shade; the tie goes to ghost 1, ghost 2 gets the outline.
    assert tuple(out[2]) == pal.ghost_colour(0)
    assert tuple(out[3]) == pal.ghost_colour(1)
    assert pal.second_ghost(b).tolist() == [-1, -1, 1, -1]  # cell 3: ghost 1 too faint
    okabe = pal.blend(b, palette="okabe-ito")
    assert tuple(okabe[0]) == pal.OKABE_ITO[0] and tuple(okabe[3]) == pal.OKABE_ITO[1]


# -- pixels ----------------------------------------------------------------------------------

def test_wall_peak_and_zero_cells(board):
    beliefs = np.zeros((2, board.n))
    peak, other = 5, 30
    beliefs[0, peak] = 0.9
    beliefs[0, other] = 0.1
    beliefs[1, other] = 1.0
    view = BoardView(board, CELL, 2)
    surface = pygame.Surface(view.size)
    view.draw(surface, Frame(beliefs=beliefs, pacman=board.pacman_start, readings=(3, 9)))
    wx, wy = 0, 0
    assert board.walls[wx, wy]
    centre = (wx * CELL + CELL // 2, (board.height - 1 - wy) * CELL + CELL // 2)
    assert tuple(surface.get_at(centre))[:3] == pal.WALL
    assert pixel(surface, view, peak) == pal.ghost_colour(0)
    empty = next(i for i in range(board.n) if beliefs[:, i].sum() == 0 and i != board.pacman_start)
    px = pixel(surface, view, empty)
    assert px == pal.FLOOR
    assert px != pal.ghost_colour(0) and px != pal.ghost_colour(1)


def test_beliefs_off_and_true_ghosts(board):
    beliefs = np.full((2, board.n), 1.0 / board.n)
    view = BoardView(board, CELL, 2)
    surface = pygame.Surface(view.size)
    ghost_cell = board.ghost_starts[0]
    view.draw(surface, Frame(beliefs=beliefs, pacman=board.pacman_start, show_beliefs=False,
                             ghosts=np.array([ghost_cell, -1])))
    assert pixel(surface, view, 40) == pal.FLOOR
    r = view.cell_rect(ghost_cell)
    colours = {tuple(surface.get_at((x, y)))[:3] for x in range(r.x, r.right)
               for y in range(r.y, r.bottom)}
    assert pal.ghost_colour(0) in colours and pal.ghost_colour(1) not in colours
    cx, cy = view.centre(board.pacman_start)
    assert tuple(surface.get_at((cx - CELL // 4, cy)))[:3] == pal.PACMAN  # behind the mouth


def test_status_bar_shows_each_reading_in_its_ghost_colour(board):
    beliefs = np.full((2, board.n), 1.0 / board.n)
    view = BoardView(board, CELL, 2, make_sensor("sonar"))
    surface = pygame.Surface(view.size)
    view.draw(surface, Frame(beliefs=beliefs, pacman=0, readings=(7, 12), turn=4, score=-4,
                             title="exact"))
    assert (" 2: 12", pal.ghost_colour(1), False) in view._texts
    assert (" 1: 7", pal.ghost_colour(0), False) in view._texts
    # The reading's line holds the swatch and the text in the ghost's colour: more pixels of
    # that exact colour than the swatch alone.
    top = view.board_size[1] + 4 + 2 * view.line
    line = pygame.surfarray.array3d(surface)[:, top: top + view.line]
    for g in range(2):
        hits = int(np.all(line == pal.ghost_colour(g), axis=2).sum())
        swatch = max(8, view.line - 8) ** 2
        assert hits > swatch


def test_path_overlay_and_cell_lookup(board):
    view = BoardView(board, CELL, 1)
    surface = pygame.Surface(view.size)
    path = [board.index(1, 4), board.index(2, 4), board.index(3, 4)]
    view.draw(surface, Frame(beliefs=np.zeros((1, board.n)), paths=[path]))
    assert pixel(surface, view, path[1]) == pal.ghost_colour(0)
    assert view.cell_at(view.centre(path[2])) == path[2]
    assert view.cell_at((CELL // 2, CELL // 2)) == -1  # the corner wall


def test_render_frame_has_the_view_size(board):
    surf = render_frame(board, Frame(beliefs=np.zeros((3, board.n))), 12)
    assert surf.get_size() == BoardView(board, 12, 3).size


# -- keys and the agent's clock ---------------------------------------------------------------

def post_key(key: int, char: str = "") -> None:
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=key, unicode=char, mod=0))


def test_keys_move_pause_ghosts_quit(board):
    w = PlayWindow(setup_for(board))
    start = w.match.event.evidence.pacman
    post_key(pygame.K_RIGHT)
    assert w.process_events()
    obs = w.match.event.evidence
    assert obs.turn == 1 and obs.pacman == board.neighbours[start, 3]
    post_key(pygame.K_UP)  # a wall above: no turn is played
    w.process_events()
    assert w.match.event.evidence.turn == 1
    post_key(pygame.K_d)
    w.process_events()
    assert w.match.event.evidence.turn == 2
    post_key(pygame.K_p)
    w.process_events()
    assert w.paused
    post_key(pygame.K_RIGHT)  # paused: no move
    w.process_events()
    assert w.match.event.evidence.turn == 2
    assert not w.show_ghosts
    post_key(pygame.K_g)
    post_key(pygame.K_b)
    post_key(pygame.K_n)
    post_key(pygame.K_h)
    w.process_events()
    assert w.show_ghosts and not w.show_beliefs and not w.numbers and w.help  # markers were on
    w.draw()
    post_key(pygame.K_q)
    assert not w.process_events()


def test_agent_plays_at_fps_and_restart_takes_next_seed(board):
    w = PlayWindow(setup_for(board, agent="greedy", fps=10))
    assert w.tick(0.35) == 3
    post_key(pygame.K_EQUALS, "+")
    w.process_events()
    assert w.fps == pytest.approx(15)
    post_key(pygame.K_MINUS, "-")
    w.process_events()
    assert w.fps == pytest.approx(10)
    w.paused = True
    assert w.tick(5.0) == 0
    w.paused = False
    w.tick(1000.0)
    assert w.match.over and w.match.result is not None
    w.draw()  # the result banner
    post_key(pygame.K_r)
    w.process_events()
    assert w.seed == 4 and w.match.event.evidence.turn == 0


def test_resize_scales_cells(board):
    w = PlayWindow(setup_for(board))
    w.handle(pygame.event.Event(pygame.VIDEORESIZE, w=board.width * 10,
                                h=board.height * 10 + 200, size=(0, 0)))
    assert w.cell == 10 and w.views[0].cell == 10


# -- compare panes -----------------------------------------------------------------------------

def test_compare_panes_see_identical_readings(board):
    m = Match(setup_for(board, specs=("exact-ghost", "exact-ghost", "exact"), agent="greedy"), 5)
    assert m.reference == 2
    for _ in range(6):
        m.step()
    obs = m.event.evidence
    assert all(w.last.evidence is obs for w in m.watchers)
    assert all(d < 1e-9 for d in m.distances())  # the same filter, three times


def test_compare_adds_a_hidden_exact_reference(board):
    m = Match(setup_for(board, specs=("exact-ghost", "exact-ghost")), 5)
    assert m.reference is not None and not isinstance(m.reference, int)
    m.step(0)
    assert m.reference.last.evidence is m.event.evidence
    assert len(m.distances()) == 2
    w = PlayWindow(setup_for(board, specs=("exact", "exact-ghost")))
    frames = w.frames()
    assert len(frames) == 2 and all(f.note.startswith("TV") for f in frames)
    assert w.draw().get_width() == w.size[0]


def test_total_variation():
    a = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    b = np.array([[0.0, 1.0, 0.0], [0.5, 0.5, 0.0]])
    assert total_variation(a, b) == pytest.approx((1.0 + 0.5) / 2)
    assert total_variation(b, a) == pytest.approx(1.0)  # only ghosts alive in the reference


# -- the commands -------------------------------------------------------------------------------

def test_snapshot_writes_a_png_of_the_frame_size(tmp_path, board, capsys):
    out = tmp_path / "frame.png"
    assert main(["snapshot", "--layout", "smallHunt", "--seed", "1", "--turn", "3", str(out)]) == 0
    image = pygame.image.load(str(out))
    assert image.get_size() == BoardView(board, default_cell_size(board), 4).size
    assert "turn 3" in capsys.readouterr().out


def test_play_record_writes_a_png_per_turn(tmp_path, capsys):
    folder = tmp_path / "rec"
    code = main(["play", "--layout", "smallHunt", "--record", str(folder), "--agent", "greedy",
                 "--max-moves", "5"])
    assert code == 0
    frames = sorted(folder.glob("*.png"))
    assert 2 <= len(frames) <= 6 and frames[0].name == "game0_turn0000.png"
    assert "off-screen" in capsys.readouterr().out


def test_the_clairvoyant_plays_in_play_and_snapshot(tmp_path, board, capsys):
    # The board shows the true ghosts when asked, so the display's commands allow the bound.
    out = tmp_path / "c.png"
    assert main(["snapshot", "--layout", "smallHunt", "--agent", "clairvoyant", "--turn", "6",
                 str(out)]) == 0
    assert out.is_file() and "turn 6" in capsys.readouterr().out
    folder = tmp_path / "rec"
    assert main(["play", "--layout", "smallHunt", "--agent", "clairvoyant", "--record",
                 str(folder), "--max-moves", "4"]) == 0
    assert '"agent":"clairvoyant"' in (folder / "game.json").read_text()
    # Elsewhere a play setup still refuses it unless told.
    with pytest.raises(GhostbustersError, match="sees the true ghost cells"):
        Match(setup_for(board, agent="clairvoyant"), seed=0)
    Match(setup_for(board, agent="clairvoyant", allow_truth=True), seed=0).step()


def test_no_display_is_one_line_and_exit_2(monkeypatch, capsys):
    def fail() -> None:
        raise pygame.error("No available video device")

    monkeypatch.setattr(pygame.display, "init", fail)
    assert main(["play", "--layout", "smallHunt"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no display" in err[0] and "run --text" in err[0]
    assert "--record" in err[0] and "No available video device" in err[0]


def test_dummy_driver_without_agent_is_no_display(capsys):
    assert main(["play", "--layout", "smallHunt", "--max-moves", "3"]) == 2
    assert "no display" in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["snapshot", "out.txt"], "PNG"),
    (["play", "--compare", "exact", "nosuch"], "unknown inference"),
    (["snapshot", "--layout", "nosuchmap", "x.png"], "nosuchmap"),
])
def test_bad_input_is_one_line(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_bad_zoom_is_an_argument_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["play", "--zoom", "0"])
    assert exc.value.code == 2


def test_bust_mode_without_a_display_says_it_needs_one(capsys):
    assert main(["play", "--mode", "bust"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no display" in err[0] and "bust mode is played with the mouse" in err[0]


def test_a_session_shows_in_a_notebook():
    import ghostbusters
    from ghostbusters.display.notebook import frame

    session = ghostbusters.GameSession(ghostbusters.World.from_spec("smallHunt"),
                                       ghostbusters.Hunter(ghostbusters.make_inference("exact"),
                                                           ghostbusters.make_agent("greedy")),
                                       seed=2)
    session.start()
    first = frame(session)
    assert first.dtype == np.uint8 and first.ndim == 3 and first.shape[2] == 3
    session.advance()
    image = ghostbusters.show(session, show_ghosts=True)
    assert image.size == (first.shape[1], first.shape[0])
    assert not np.array_equal(np.asarray(image), first)  # a new turn, the ghosts drawn


def test_a_camera_colours_only_the_cells_it_shows(monkeypatch):
    """A zoomed-in view of a large board colours its visible cells, each as the whole board's
    colours say (peaks over every cell), and a board seen at under a pixel a cell the cells
    under its pixels, never the rest."""
    big = load_layout("open:300x200")
    rng = np.random.default_rng(2)
    beliefs = rng.random((3, big.n)) ** 6
    beliefs /= beliefs.sum(axis=1, keepdims=True)
    whole = pal.blend(beliefs)
    coloured = []
    blend = pal.blend

    def counting(b, **kw):
        coloured.append(b.shape[1])
        return blend(b, **kw)

    monkeypatch.setattr(pal, "blend", counting)
    view = BoardView(big, 8, 3, viewport=(400, 240))
    view.pan(900, 500)
    surface = pygame.Surface(view.size)
    view.draw(surface, Frame(beliefs=beliefs))
    shown = view.visible_cells()
    assert sum(coloured) == shown.size < big.n // 10
    w, h = view.board_size
    inside = [c for c in shown.tolist()
              if 0 <= view.centre(c)[0] < w and 0 <= view.centre(c)[1] < h]  # not cut off
    assert len(inside) > shown.size // 2
    for cell in inside[:: max(1, len(inside) // 50)]:
        assert pixel(surface, view, cell) == tuple(whole[cell])
    coloured.clear()
    tiny = BoardView(big, 0.5, 3)  # 150x100 pixels for 60,000 cells
    tiny.draw(pygame.Surface(tiny.size), Frame(beliefs=beliefs))
    assert sum(coloured) == 150 * 100


@pytest.mark.skipif(not __import__("os").path.exists("/proc/self/status"),
                    reason="the child's own high-water mark is read from /proc")
def test_the_snapshot_bench_measures_the_child_not_the_bench():
    # Linux carries a parent's memory high-water mark across fork and exec, so wait4's
    # ru_maxrss of the child would be at least this test's 400 MB; the bench reads the
    # child's own mark instead.
    from ghostbusters.experiments.bench_snapshot import command_figures

    held = np.ones(50_000_000)  # 400 MB, touched
    ms, peak_mb = command_figures(0, repeats=1, layout="smallHunt")
    assert held[-1] == 1.0
    assert ms > 0 and 20 < peak_mb < 300
