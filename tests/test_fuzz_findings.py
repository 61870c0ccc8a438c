"""Regressions for what the fuzz harness and the audit of issue 22's reproducers found: each
test failed before its fix."""

from __future__ import annotations

import subprocess
import sys

import pytest
from fuzzing import REPO, process_env

import ghostbusters
from ghostbusters import files
from ghostbusters.cli import main


@pytest.fixture(scope="module")
def short_record(tmp_path_factory):
    path = tmp_path_factory.mktemp("findings") / "game.json"
    assert main(["run", "--seed", "3", "--max-moves", "8", "--record", str(path)]) == 0
    return path


@pytest.mark.parametrize("target", ["r.gif", "frames"])
@pytest.mark.parametrize("source", ["replay", "live"])
def test_a_turn_range_past_the_game_is_refused_not_written_as_0_frames(tmp_path, capsys, monkeypatch,
                                                                       short_record, source, target):
    """``play --replay g.json --record r.gif --turns 100:200`` on a shorter game said "wrote 0
    frame(s)" and exited 0, with no file."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "frames").mkdir()
    game = (["--replay", str(short_record)] if source == "replay"
            else ["--agent", "greedy", "--max-moves", "5"])
    code = main(["play", *game, "--record", target, "--turns", "100:200"])
    err = capsys.readouterr().err
    assert code == 2 and err.splitlines()[-1] == (
        f"ghostbusters: error: --record {target}: no frame was recorded (no turn of --turns "
        "100:200 was played); nothing was written")
    assert not (tmp_path / "r.gif").exists() and list((tmp_path / "frames").glob("*.png")) == []


def test_a_turn_range_inside_the_game_still_records(tmp_path, capsys, short_record):
    out = tmp_path / "r.gif"
    assert main(["play", "--replay", str(short_record), "--record", str(out), "--turns", "3:200"]) == 0
    assert capsys.readouterr().out.startswith(f"wrote 6 frame(s) in {out}") and out.exists()


def test_importing_the_package_loads_none_of_its_modules(tmp_path):
    """Ctrl-C during start-up printed a traceback: ``import ghostbusters`` loaded the whole
    package (numpy, every model) before ``__main__`` could set any handler."""
    code = ("import sys, ghostbusters\n"
            "print(sorted(m for m in sys.modules if m.startswith(('numpy', 'ghostbusters.'))))")
    done = subprocess.run([sys.executable, "-c", code], env=process_env(tmp_path), cwd=tmp_path,
                          capture_output=True, text=True, timeout=60)
    assert done.stdout == "[]\n", done.stderr


def test_the_public_api_is_still_there_when_asked_for():
    table = {name for names in ghostbusters._API.values() for name in names}
    assert table | {"show"} == set(ghostbusters.__all__)
    for name in ghostbusters.__all__:
        assert getattr(ghostbusters, name) is not None
    from ghostbusters.world import World

    assert ghostbusters.World is World
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        ghostbusters.nothing  # noqa: B018


def test_the_console_script_is_the_guarded_entry_point():
    text = (REPO / "pyproject.toml").read_text()
    assert 'ghostbusters = "ghostbusters.__main__:run"' in text


@pytest.mark.parametrize("exc, code, line", [(KeyboardInterrupt(), 130, "ghostbusters: interrupted"),
                                             (files.Terminated(), 143, "ghostbusters: terminated")])
def test_a_stop_is_one_line_and_its_exit_code(capsys, exc, code, line):
    assert files.stopped(exc) == code and capsys.readouterr().err == line + "\n"


def test_an_mp4_recording_writes_nothing_outside_its_folder(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    from fuzzing import invoke, problems

    outcome = invoke(["play", "--agent", "greedy", "--max-moves", "3", "--record", "out.mp4"],
                     tmp_path)
    assert outcome.code == 0 and problems(outcome, {0}) == [] and (tmp_path / "out.mp4").exists()
