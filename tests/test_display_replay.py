"""Replaying a record on the pygame board, the stationary view, and play --record's game.json.

Dummy SDL driver throughout: pixels of off-screen Surfaces, keys as posted pygame events.
"""

from __future__ import annotations

import json

import numpy as np
import pygame
import pytest

from ghostbusters.analysis.stationary import stationary_distribution
from ghostbusters.board import load_layout
from ghostbusters.cli import main
from ghostbusters.display import colours as pal
from ghostbusters.display import shell as shell_mod
from ghostbusters.display.board_view import BoardView, default_cell_size
from ghostbusters.display.replay_view import ReplayData, ReplayWindow, render_replay, run_replay
from ghostbusters.display.stationary_view import StationaryWindow, render_stationary
from ghostbusters.display.window import PlaySetup, PlayWindow
from ghostbusters.game.agents import make_agent
from ghostbusters.game.loop import Hunter, play_game
from ghostbusters.game.record import Recorder, read_record
from ghostbusters.inference.spec import make_inference
from ghostbusters.models.ghosts import make_ghost_model
from ghostbusters.models.sensors import make_sensor
from ghostbusters.world import World

pytestmark = pytest.mark.usefixtures("pygame_display")


@pytest.fixture(scope="module")
def game_file(tmp_path_factory):
    board = load_layout("smallHunt")
    models = [make_ghost_model("clockwise")] * 2
    path = tmp_path_factory.mktemp("replay") / "game.json"
    hunter = Hunter(make_inference("exact"), make_agent("greedy"))
    play_game(World(board, tuple(models), make_sensor("sonar"), 40), hunter, seed=4,
              listeners=[Recorder(path, seed=4)])
    return path


@pytest.fixture(scope="module")
def data(game_file):
    return ReplayData(read_record(game_file))


def post_key(key: int, char: str = "") -> None:
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=key, unicode=char, mod=0))


def press(window, key: int, char: str = "") -> None:
    post_key(key, char)
    assert window.process_events()


def cell_pixels(surface, view: BoardView, cell: int) -> np.ndarray:
    r = view.cell_rect(cell)
    return pygame.surfarray.array3d(surface)[r.x:r.right, r.y:r.bottom].reshape(-1, 3)


def count_colour(surface, view: BoardView, cell: int, colour) -> int:
    return int(np.all(cell_pixels(surface, view, cell) == colour, axis=1).sum())


def centre(surface, view: BoardView, cell: int) -> tuple[int, int, int]:
    return tuple(surface.get_at(view.centre(cell)))[:3]


# -- the data behind the view ------------------------------------------------------------------

def test_replay_data_scores_and_facing_follow_the_record(data):
    rec = data.record
    assert data.filtered.shape == (rec.turns, 2, rec.board.n)
    assert data.scores[0] == 0 and data.scores[-1] == rec.result["score"]
    moved = np.flatnonzero(rec.pacman[1:] != rec.pacman[:-1]) + 1
    t = int(moved[0])
    assert rec.board.neighbours[rec.pacman[t - 1], data.facing[t]] == rec.pacman[t]


# -- stepping, views and overlays ---------------------------------------------------------------

def test_arrow_keys_step_the_shown_turn_and_pacman_moves_to_the_recorded_cell(data):
    rec = data.record
    w = ReplayWindow(data)
    view = w.view
    moved = np.flatnonzero(rec.pacman[1:] != rec.pacman[:-1]) + 1
    t = int(moved[0])
    for _ in range(t - 1):
        press(w, pygame.K_RIGHT)
    assert w.turn == t - 1
    before = w.draw().copy()
    old, new = int(rec.pacman[t - 1]), int(rec.pacman[t])
    press(w, pygame.K_RIGHT)
    assert w.turn == t and f"turn {t} of {rec.turns - 1}" in w.frame().title
    after = w.draw()
    assert count_colour(before, view, old, pal.PACMAN) > view.cell ** 2 // 4
    assert count_colour(after, view, new, pal.PACMAN) > view.cell ** 2 // 4
    assert count_colour(after, view, old, pal.PACMAN) == 0
    press(w, pygame.K_LEFT)
    assert w.turn == t - 1
    press(w, pygame.K_PERIOD, ".")
    press(w, pygame.K_PERIOD, ".")
    press(w, pygame.K_COMMA, ",")
    assert w.turn == t
    press(w, pygame.K_END)
    assert w.turn == rec.turns - 1
    press(w, pygame.K_RIGHT)  # the end of the record: stays
    assert w.turn == rec.turns - 1
    press(w, pygame.K_HOME)
    assert w.turn == 0
    press(w, pygame.K_LEFT)
    assert w.turn == 0
    post_key(pygame.K_q)
    assert not w.process_events()


def test_s_switches_to_smoothed_beliefs_and_the_cell_colours_change(data):
    rec = data.record
    # The cell (away from Pacman) where smoothed and filtered differ most, for ghost 1.
    diff = np.abs(data.smoothed - data.filtered)[:, 0, :]
    diff[np.arange(rec.turns), rec.pacman] = 0
    t, cell = (int(v) for v in np.unravel_index(np.argmax(diff), diff.shape))
    assert diff[t, cell] > 0.2
    w = ReplayWindow(data)
    w.numbers = False  # the cell's own colour, no marker on it
    w.seek(t)
    assert np.array_equal(w.frame().beliefs, data.filtered[t])
    assert w.frame().title.startswith("filtered (exact)")
    filtered_px = centre(w.draw(), w.view, cell)
    press(w, pygame.K_s)
    frame = w.frame()
    assert w.smoothed and np.array_equal(frame.beliefs, data.smoothed[t])
    assert frame.title.startswith("smoothed") and f"turn {t} of" in frame.title
    smoothed_px = centre(w.draw(), w.view, cell)
    assert smoothed_px != filtered_px
    # Both are drawn exactly as the palette blends those beliefs.
    assert smoothed_px == tuple(pal.blend(data.smoothed[t])[cell])
    assert filtered_px == tuple(pal.blend(data.filtered[t])[cell])
    press(w, pygame.K_s)
    assert np.array_equal(w.frame().beliefs, data.filtered[t])


def test_v_draws_the_viterbi_path_up_to_the_turn(data):
    rec = data.record
    g = rec.num_ghosts - 1  # drawn last, so its path is on top
    alive = np.flatnonzero(data.paths[:, g] >= 0)
    t = next(int(t) for t in alive[5:] if data.paths[t, g] != rec.pacman[t])
    end = int(data.paths[t, g])
    w = ReplayWindow(data)
    w.seek(t)
    w.show_beliefs = w.numbers = False  # the floor colour everywhere but the path
    assert centre(w.draw(), w.view, end) != pal.ghost_colour(g)
    press(w, pygame.K_v)
    frame = w.frame()
    assert frame.paths is not None and frame.paths[g] == data.paths[: t + 1, g].tolist()
    assert "Viterbi" in frame.note
    assert centre(w.draw(), w.view, end) == pal.ghost_colour(g)


def test_g_shows_the_recorded_true_ghosts(data):
    w = ReplayWindow(data)
    w.seek(3)
    assert w.frame().ghosts is None
    press(w, pygame.K_g)
    assert np.array_equal(w.frame().ghosts, data.record.truth[3])
    press(w, pygame.K_h)
    assert w.help
    w.draw()


def test_space_plays_at_fps_and_stops_at_the_end(data):
    w = ReplayWindow(data, fps=10)
    press(w, pygame.K_SPACE)
    assert w.playing and w.tick(0.35) == 3 and w.turn == 3
    assert "playing" in w.frame().note
    press(w, pygame.K_p)
    assert not w.playing and w.tick(5.0) == 0
    press(w, pygame.K_SPACE)
    w.tick(1000.0)
    assert w.turn == data.turns - 1 and not w.playing
    press(w, pygame.K_SPACE)  # at the end: plays again from the start
    assert w.playing and w.turn == 0


def test_render_replay_and_the_interactive_loop(data, monkeypatch):
    surf = render_replay(data, 10_000, smoothed=True, viterbi=True, show_ghosts=True)
    board = data.record.board
    assert surf.get_size() == BoardView(board, default_cell_size(board), 2).size
    monkeypatch.setattr(shell_mod, "open_screen", lambda size, hint=None:
                        pygame.display.set_mode(size))
    pygame.event.post(pygame.event.Event(pygame.QUIT))
    assert run_replay(data) == 0


# -- the stationary view -----------------------------------------------------------------------

def test_stationary_view_colours_the_distribution():
    board = load_layout("smallHunt")
    model = make_ghost_model("clockwise")
    vector = stationary_distribution(model, board).vector
    w = StationaryWindow(board, model)
    w.numbers = False  # the cell's own colour, no marker on it
    surface = w.draw()
    assert np.array_equal(w.frame().beliefs[0], vector) and w.frame().note == "unique"
    assert centre(surface, w.view, int(np.argmax(vector))) == pal.ghost_colour(0)
    low = int(np.argmin(np.where(vector > 0, vector, np.inf)))
    assert centre(surface, w.view, low) != pal.ghost_colour(0)
    assert render_stationary(board, model, numbers=True).get_size() == w.size


def test_play_stationary_without_display_and_dispersing_are_one_line_exit_2(capsys):
    assert main(["play", "--stationary", "--layout", "smallHunt"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no display" in err[0] and "snapshot --stationary" in err[0]
    for argv in (["play", "--stationary", "--ghosts", "dispersing"],
                 ["snapshot", "--stationary", "--ghosts", "dispersing", "x.png"]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "depends on the other ghosts" in err[0]


def test_snapshot_stationary_writes_a_png(tmp_path, capsys):
    out = tmp_path / "st.png"
    assert main(["snapshot", "--stationary", "--layout", "room", "--ghosts", "random",
                 str(out)]) == 0
    assert pygame.image.load(str(out)).get_size()[0] > 0
    assert "stationary distribution" in capsys.readouterr().out


# -- the commands --------------------------------------------------------------------------------

def test_snapshot_replay_writes_the_frame(game_file, data, tmp_path, capsys):
    plain, fancy = tmp_path / "f.png", tmp_path / "s.png"
    assert main(["snapshot", "--replay", str(game_file), "--turn", "6", str(plain)]) == 0
    assert "turn 6, filtered (exact)" in capsys.readouterr().out
    assert main(["snapshot", "--replay", str(game_file), "--turn", "6", "--smoothed",
                 "--viterbi", str(fancy)]) == 0
    assert "smoothed, Viterbi path" in capsys.readouterr().out
    a = pygame.surfarray.array3d(pygame.image.load(str(plain)))
    b = pygame.surfarray.array3d(pygame.image.load(str(fancy)))
    assert a.shape == b.shape and (a != b).any()
    expected = pygame.surfarray.array3d(render_replay(data, 6, smoothed=True, viterbi=True))
    assert np.array_equal(b, expected)
    assert main(["snapshot", "--replay", str(game_file), "--turn", "9999", str(plain), "--force"]) == 0
    assert f"record ends at turn {data.turns - 1}" in capsys.readouterr().out


def test_play_record_writes_pngs_and_a_valid_game_record(tmp_path, capsys):
    folder = tmp_path / "rec"
    assert main(["play", "--layout", "smallHunt", "--record", str(folder), "--agent", "greedy",
                 "--max-moves", "6", "--seed", "2"]) == 0
    frames = sorted(folder.glob("*.png"))
    record = read_record(folder / "game.json")
    assert len(frames) == record.turns and record.seed == 2 and record.truth is not None
    assert record.meta["agent"] == "greedy" and record.result is not None
    assert "game.json" in capsys.readouterr().out


def test_a_left_game_is_saved_partial_and_a_restart_gets_its_own_file(tmp_path):
    board = load_layout("smallHunt")
    setup = PlaySetup(world=World(board, (make_ghost_model("clockwise"),) * 2,
                                  make_sensor("sonar")), seed=5, record=tmp_path)
    w = PlayWindow(setup)
    w.match.step(0)
    w.match.step(0)
    press(w, pygame.K_r)  # the first game is left after 2 moves
    first = read_record(tmp_path / "game.json")
    assert first.turns == 3 and first.result is None
    w.match.step(0)
    w.close()
    assert read_record(tmp_path / "game-6.json").turns == 2


@pytest.mark.parametrize("argv, message", [
    (["play", "--replay", "{bad}"], "bad game record"),
    (["play", "--replay", "{missing}"], "cannot read"),
    (["snapshot", "--replay", "{bad}", "x.png"], "bad game record"),
    (["play", "--replay", "{good}", "--compare", "exact", "exact"], "cannot be combined"),
    (["play", "--replay", "{good}", "--inference", "nosuch"], "unknown inference"),
    (["snapshot", "--smoothed", "x.png"], "without --replay"),
    (["play", "--replay", "{good}"], "snapshot --replay"),  # the dummy driver: no display
])
def test_bad_replays_are_one_line_exit_2(argv, message, game_file, tmp_path, capsys):
    bad = tmp_path / "bad.json"
    data = json.loads(game_file.read_text())
    data["turns"]["pacman"][1] = 10_000
    bad.write_text(json.dumps(data))
    names = {"{bad}": str(bad), "{missing}": str(tmp_path / "nope.json"), "{good}": str(game_file)}
    assert main([names.get(a, a) for a in argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
