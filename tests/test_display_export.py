"""--record as animations and folders, bust mode headless, and the one file writer.

Every recording is played headless on the dummy driver; GIFs are opened with Pillow and their
frames counted against the game record written beside them.
"""

from __future__ import annotations

import sys

import numpy as np
import pygame
import pytest

from ghostbusters.board import load_layout
from ghostbusters.cli import main
from ghostbusters.display.bust import BustGame, BustWindow, read_probe_script
from ghostbusters.display.export import TurnRange, write_output
from ghostbusters.errors import GhostbustersError
from ghostbusters.game.record import read_record
from ghostbusters.inference.spec import make_inference
from ghostbusters.models.ghosts import make_ghost_model
from ghostbusters.models.sensors import make_sensor
from ghostbusters.world import World

Image = pytest.importorskip("PIL.Image")
pytestmark = pytest.mark.usefixtures("pygame_display")


def gif_frames(path) -> list[np.ndarray]:
    im = Image.open(path)
    frames = []
    for k in range(im.n_frames):
        im.seek(k)
        frames.append(np.asarray(im.convert("RGB")))
    return frames


def test_play_agent_record_gif_has_one_frame_per_turn(tmp_path, capsys):
    out = tmp_path / "game.gif"
    assert main(["play", "--agent", "greedy", "--record", str(out)]) == 0
    record = read_record(tmp_path / "game.json")
    frames = gif_frames(out)
    assert len(frames) == record.turns and record.turns > 5
    assert record.result is not None
    # Each frame is a different turn: consecutive frames differ (the turn counter at least).
    assert all((a != b).any() for a, b in zip(frames, frames[1:]))
    assert f"{record.turns} frame(s)" in capsys.readouterr().out


def test_record_refuses_to_overwrite_without_force(tmp_path, capsys):
    out = tmp_path / "game.gif"
    out.write_bytes(b"earlier")
    assert main(["play", "--agent", "greedy", "--record", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exists; add --force" in err[0]
    assert out.read_bytes() == b"earlier"  # nothing lost
    assert main(["play", "--agent", "greedy", "--record", str(out), "--force"]) == 0
    assert Image.open(out).n_frames > 1


def test_turn_range_and_frame_rate(tmp_path):
    out = tmp_path / "part.gif"
    assert main(["play", "--agent", "greedy", "--record", str(out), "--turns", "2:5",
                 "--fps", "5"]) == 0
    im = Image.open(out)
    assert im.n_frames == 4 and im.info["duration"] == 200
    assert TurnRange.parse("3:") == TurnRange(3, None) and 10**6 in TurnRange.parse("3:")
    assert 7 in TurnRange.parse("7") and 8 not in TurnRange.parse("7")


@pytest.mark.parametrize("bad", ["5:2", "x", "-1:3"])
def test_bad_turn_range_is_one_line(bad, tmp_path, capsys):
    assert main(["play", "--agent", "greedy", "--record", str(tmp_path / "a.gif"),
                 f"--turns={bad}"]) == 2
    assert "--turns" in capsys.readouterr().err


def test_mp4_through_imageio_ffmpeg(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "game.mp4"
    assert main(["play", "--agent", "greedy", "--record", str(out), "--turns", ":6"]) == 0
    head = out.read_bytes()[:12]
    assert head[4:8] == b"ftyp"  # an MP4 container


def test_missing_pillow_names_the_extra(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "PIL", None)
    assert main(["play", "--agent", "greedy", "--record", str(tmp_path / "g.gif")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "ghostbusters[anim]" in err[0]
    assert not list(tmp_path.iterdir())


def test_compare_view_and_replay_record(tmp_path, capsys):
    out = tmp_path / "cmp.gif"
    assert main(["play", "--compare", "exact", "particle:100", "--agent", "greedy",
                 "--record", str(out)]) == 0
    record = read_record(tmp_path / "cmp.json")
    frames = gif_frames(out)
    assert len(frames) == record.turns
    assert frames[0].shape[1] > 2 * 400  # two panes side by side
    replay = tmp_path / "replay.gif"
    assert main(["play", "--replay", str(tmp_path / "cmp.json"), "--record", str(replay)]) == 0
    assert Image.open(replay).n_frames == record.turns
    folder = tmp_path / "frames"
    assert main(["play", "--replay", str(tmp_path / "cmp.json"), "--record", str(folder),
                 "--turns", "0:2"]) == 0
    assert sorted(p.name for p in folder.iterdir()) == [
        "turn0000.png", "turn0001.png", "turn0002.png"]


def test_folder_record_refuses_an_earlier_run(tmp_path, capsys):
    folder = tmp_path / "frames"
    assert main(["play", "--agent", "greedy", "--record", str(folder)]) == 0
    assert main(["play", "--agent", "greedy", "--record", str(folder)]) == 2
    assert "already holds" in capsys.readouterr().err
    assert main(["play", "--agent", "greedy", "--record", str(folder), "--force"]) == 0


def test_snapshot_bust_with_probes(tmp_path, capsys):
    out = tmp_path / "out.png"
    assert main(["snapshot", "--mode", "bust", "--probe", "3,4", "--probe", "5,2", str(out)]) == 0
    said = capsys.readouterr().out
    assert "2 reading(s)" in said and "time step 3" in said
    image = pygame.image.load(str(out))
    # The same game rendered through the bust view: the probes are the script's.
    room = load_layout("room")
    game = BustGame(World(room, (make_ghost_model("clockwise"),), make_sensor("colour")),
                    make_inference("exact"), 0)
    game.probe(room.index(3, 4))
    game.probe(room.index(5, 2))
    w = BustWindow(lambda s: game, 0)
    expected = pygame.surfarray.array3d(w.draw())
    assert np.array_equal(pygame.surfarray.array3d(image), expected)


def test_bust_record_headless_and_probe_script(tmp_path, capsys):
    script = tmp_path / "lecture.txt"
    script.write_text("# the lecture's sequence\n3,4\nprobe 5,2\nwait\nbust 1,1\n")
    out = tmp_path / "bust.gif"
    assert main(["play", "--mode", "bust", "--probe", "2,2", "--probe-script", str(script),
                 "--record", str(out)]) == 0
    assert Image.open(out).n_frames == 6  # the start and five steps
    room = load_layout("room")
    steps = read_probe_script(room, str(script))
    assert [s.action for s in steps] == ["probe", "probe", "wait", "bust"]


@pytest.mark.parametrize("text, where", [
    ("3,4\nprobe 0,0\n", ":2:1:"),      # a wall
    ("3,4\n  bust\n", ":2:3:"),          # no cell
    ("wait 3,3\n", ":1:1:"),
    ("3;4\n", ":1:1:"),
])
def test_bad_probe_script_names_file_line_col(text, where, tmp_path, capsys):
    script = tmp_path / "s.txt"
    script.write_text(text)
    assert main(["snapshot", "--mode", "bust", "--probe-script", str(script),
                 str(tmp_path / "o.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"s.txt{where}" in err[0]


def test_bad_probe_option_is_one_line(tmp_path, capsys):
    assert main(["snapshot", "--mode", "bust", "--probe", "0,0", str(tmp_path / "o.png")]) == 2
    err = capsys.readouterr().err
    assert "--probe 0,0" in err and "not an open cell" in err
    assert main(["snapshot", "--probe", "3,4", str(tmp_path / "o.png")]) == 2


def test_bust_status_before_any_reading_is_not_captured():
    room = load_layout("room")
    w = BustWindow(lambda s: BustGame(World(room, (make_ghost_model("clockwise"),),
                                            make_sensor("colour")), make_inference("exact"), s), 0)
    w.draw()
    texts = {key[0] for key in w.view._texts}
    assert " 1: -" in texts and " 1: caught" not in texts


def test_write_output_is_atomic_and_refuses_symlinks(tmp_path):
    target = tmp_path / "a.bin"
    write_output(target, b"one")
    with pytest.raises(GhostbustersError, match="exists"):
        write_output(target, b"two")
    write_output(target, b"two", force=True)
    assert target.read_bytes() == b"two"
    link = tmp_path / "link.bin"
    link.symlink_to(tmp_path / "elsewhere.bin")
    with pytest.raises(GhostbustersError, match="symbolic link"):
        write_output(link, b"x", force=True)
    assert not (tmp_path / "elsewhere.bin").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bin", "link.bin"]  # no temp left


def test_png_encoder_round_trips_every_pixel(tmp_path):
    """The zlib-only PNG writer: Pillow and pygame both read back the very same pixels."""
    from ghostbusters.display.png import encode_rgb

    rng = np.random.default_rng(0)
    for h, w in ((1, 1), (7, 13), (64, 3)):
        rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        path = tmp_path / f"f{h}x{w}.png"
        path.write_bytes(encode_rgb(rgb))
        with Image.open(path) as im:
            assert im.mode == "RGB" and np.array_equal(np.asarray(im), rgb)
        back = pygame.surfarray.array3d(pygame.image.load(str(path))).swapaxes(0, 1)
        assert np.array_equal(back, rgb)
    with pytest.raises(ValueError):
        encode_rgb(np.zeros((2, 2), dtype=np.uint8))


# -- a failing encoder is one line ------------------------------------------------------------

def fake_ffmpeg(tmp_path, body: str) -> str:
    """An ffmpeg that is imageio-ffmpeg's own for its probes, but runs ``body`` (sh) for the
    recording's encode (the one writing ``frames.mp4``)."""
    import imageio_ffmpeg

    real = imageio_ffmpeg.get_ffmpeg_exe()
    path = tmp_path / "bin" / "ffmpeg"
    path.parent.mkdir()
    path.write_text(f'#!/bin/sh\ncase "$*" in *frames.mp4*) ;; *) exec "{real}" "$@";; esac\n'
                    f"{body}\n")
    path.chmod(0o755)
    return str(path)


@pytest.mark.parametrize("case, body, message", [
    ("missing", None, "ffmpeg '{exe}' is not an executable file"),
    ("not executable", "", "ffmpeg '{exe}' is not an executable file"),
    ("dies at once", "exit 1", "the MP4 encoder ({exe}) failed ("),
    ("broken pipe", "head -c 5000 >/dev/null; exit 1", "the MP4 encoder ({exe}) failed ("),
    ("fails at the end", "cat >/dev/null; exit 1", "the MP4 encoder ({exe}) failed ("),
])
def test_a_failing_mp4_encoder_is_one_line_exit_2_and_nothing_written(case, body, message,
                                                                       tmp_path, monkeypatch, capfd):
    pytest.importorskip("imageio_ffmpeg")
    if body is None:
        exe = str(tmp_path / "no-such-ffmpeg")
    else:
        exe = fake_ffmpeg(tmp_path, body)
        if case == "not executable":
            (tmp_path / "bin" / "ffmpeg").chmod(0o644)
    monkeypatch.setenv("IMAGEIO_FFMPEG_EXE", exe)
    out = tmp_path / "out" / "game.mp4"
    out.parent.mkdir()
    assert main(["play", "--agent", "greedy", "--record", str(out)]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1, err  # ffmpeg's own log is kept quiet too
    assert message.format(exe=exe) in err[0] and f"--record {out}" in err[0]
    assert "Traceback" not in err[0]
    # No MP4 and no temporary folder (the game record of a game played to its end stays).
    left = {p.name for p in out.parent.iterdir()}
    assert left == ({"game.json"} if case == "fails at the end" else set())


def test_a_failing_gif_encoder_is_one_line_exit_2_and_nothing_written(tmp_path, monkeypatch,
                                                                      capfd):
    from ghostbusters.display import export

    def full(self, image):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(export.GifStream, "add", full)
    out = tmp_path / "out" / "game.gif"
    out.parent.mkdir()
    assert main(["play", "--agent", "greedy", "--record", str(out)]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert err == [f"ghostbusters: error: --record {out}: the GIF encoder (Pillow) failed "
                   "([Errno 28] No space left on device); nothing was written"]
    assert not list(out.parent.iterdir())


def test_play_record_says_the_animation_is_written_when_the_window_closes(tmp_path,
                                                                          monkeypatch, capsys):
    from ghostbusters.display import window as window_module
    from ghostbusters.display.window import PlaySetup, run_window

    out = tmp_path / "game.gif"
    board = load_layout("smallHunt")

    def one_window(make, size, hint=None):  # the loop, with two key presses, then Q
        w = make(pygame.Surface(size))
        printed = capsys.readouterr().out
        assert printed == f"recording to {out}: written when the window closes (Q)\n"
        w.key("right")
        w.key("right")
        assert not out.exists()  # still playing: nothing written yet
        w.close()
        return 0

    monkeypatch.setattr(window_module, "run_loop", one_window)
    setup = PlaySetup(World(board, (make_ghost_model("clockwise"),) * 2, make_sensor("sonar")),
                      record=out)
    assert run_window(setup) == 0
    assert Image.open(out).n_frames == 3  # turns 0, 1 and 2
    assert f"recorded 3 frame(s) in {out}" in capsys.readouterr().out
