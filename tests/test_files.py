"""The one output writer (ghostbusters.files) and the commands that write through it."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ghostbusters import files
from ghostbusters.cli import main
from ghostbusters.errors import GhostbustersError


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _one_line(err: str) -> bool:
    return err.count("\n") == 1 and err.startswith("ghostbusters: error: ") and "Traceback" not in err


# -- the writer ---------------------------------------------------------------------------------

def test_writes_whole_and_refuses_to_replace_without_force(tmp_path):
    target = tmp_path / "a.json"
    files.write_text(target, "one")
    assert target.read_text() == "one"
    with pytest.raises(GhostbustersError, match="already exists; add --force"):
        files.write_text(target, "two")
    assert target.read_text() == "one"
    files.write_text(target, "two", force=True)
    assert target.read_text() == "two"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]  # no temporary file left


@pytest.mark.parametrize("force", [False, True])
def test_never_writes_through_a_link_at_the_destination(tmp_path, force):
    victim = tmp_path / "victim"
    victim.write_text("precious")
    (tmp_path / "out.json").symlink_to(victim)
    (tmp_path / "dangling.json").symlink_to(tmp_path / "nowhere")
    for name in ("out.json", "dangling.json"):
        with pytest.raises(GhostbustersError, match="symbolic link"):
            files.write_text(tmp_path / name, "evil", force=force)
    assert victim.read_text() == "precious"
    assert not (tmp_path / "nowhere").exists()


def test_pre_placed_temporary_links_are_never_followed(tmp_path):
    victim = tmp_path / "victim"
    victim.write_text("precious")
    for suffix in (".tmp", ".part"):  # the names the old writers used
        (tmp_path / f"out.json{suffix}").symlink_to(victim)
    files.write_text(tmp_path / "out.json", "data")
    assert victim.read_text() == "precious"
    assert (tmp_path / "out.json").read_text() == "data"


def test_the_temporary_file_is_opened_exclusively_without_following_links(tmp_path, monkeypatch):
    seen = []
    real_open = os.open

    def spy(path, flags, *rest):
        seen.append(flags)
        return real_open(path, flags, *rest)

    monkeypatch.setattr(files.os, "open", spy)
    files.write_bytes(tmp_path / "x.bin", b"123")
    need = os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW
    assert seen and (seen[0] & need) == need


@pytest.mark.parametrize("exc", [RuntimeError("boom"), KeyboardInterrupt(), files.Terminated(),
                                 BrokenPipeError()])
def test_no_partial_file_on_any_way_out(tmp_path, exc):
    def write(f):
        f.write(b"half")
        raise exc

    with pytest.raises((type(exc), GhostbustersError)):  # an OSError becomes one line
        files.write_with(tmp_path / "out.png", write)
    assert list(tmp_path.iterdir()) == []


def test_a_full_disk_is_one_line_and_leaves_nothing(tmp_path, monkeypatch):
    def full(f):
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(GhostbustersError, match="disk is full") as info:
        files.write_with(tmp_path / "plot.png", full)
    assert "\n" not in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_a_full_disk_is_refused_up_front(tmp_path, monkeypatch):
    class Full:
        f_bavail, f_frsize, f_blocks = 0, 4096, 1000

    monkeypatch.setattr(files.os, "statvfs", lambda _p: Full())
    with pytest.raises(GhostbustersError, match="disk is full"):
        files.check_output(tmp_path / "x.json")


def test_folders_are_created_only_when_asked(tmp_path):
    with pytest.raises(GhostbustersError, match="no folder"):
        files.write_text(tmp_path / "a" / "b.json", "x")
    assert not (tmp_path / "a").exists()
    files.write_text(tmp_path / "a" / "b" / "c.json", "x", make_parents=True)
    assert (tmp_path / "a" / "b" / "c.json").read_text() == "x"


def test_a_file_in_the_way_of_a_folder_is_one_line(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(GhostbustersError, match="not a folder"):
        files.check_output(tmp_path / "file" / "x.json", make_parents=True)


def test_an_unwritable_folder_is_refused_up_front(tmp_path, monkeypatch):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    monkeypatch.setattr(files.os, "access", lambda *_a, **_k: False)  # as for a non-root user
    with pytest.raises(GhostbustersError, match="permission denied"):
        files.check_output(locked / "sub" / "x.json", make_parents=True)


def test_sigterm_during_a_write_leaves_no_temporary_file(tmp_path):
    script = ("import sys, time\n"
              "from ghostbusters import files\n"
              "files.terminate_on_sigterm()\n"
              "def slow(f):\n"
              "    f.write(b'x' * 1000); print('writing', flush=True); time.sleep(30)\n"
              "files.write_with(sys.argv[1], slow)\n")
    proc = subprocess.Popen([sys.executable, "-c", script, str(tmp_path / "out.png")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "writing"
    assert any(p.name.endswith(".tmp") for p in tmp_path.iterdir())  # it was mid-write
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=20)
    assert proc.returncode == 143
    assert list(tmp_path.iterdir()) == []


def test_read_capped_never_reads_past_the_cap():
    # /proc/self/maps is a regular file whose size says 0: only the cap stops the read.
    assert os.stat("/proc/self/maps").st_size == 0
    with pytest.raises(GhostbustersError, match=r"larger than 100 bytes \(read no further\)"):
        files.read_capped("/proc/self/maps", 100, what="record")


# -- every command that writes ------------------------------------------------------------------

@pytest.fixture
def record(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "game.json"
    assert main(["run", "--seed", "3", "--max-moves", "30", "--record", str(path)]) == 0
    return path


def test_run_record_refuses_to_overwrite_before_playing(record, capsys):
    before = record.read_bytes()
    code, out, err = _run(capsys, "run", "--seed", "4", "--record", str(record))
    assert code == 2 and _one_line(err) and "--force" in err
    assert out == ""  # refused before any game was played
    assert record.read_bytes() == before
    code, _, _ = _run(capsys, "run", "--seed", "4", "--max-moves", "30", "--record", str(record),
                      "--force")
    assert code == 0 and json.loads(record.read_text())["seed"] == 4


def test_run_record_creates_the_folders_of_the_readme_example(tmp_path, capsys):
    code, _, _ = _run(capsys, "run", "-n", "3", "--max-moves", "20", "--record",
                      str(tmp_path / "games" / "g.json"))
    assert code == 0
    assert sorted(p.name for p in (tmp_path / "games").iterdir()) == \
        ["g-0.json", "g-1.json", "g-2.json"]


def test_run_record_into_head_still_writes_every_record(tmp_path):
    games = 120
    out = tmp_path / "games" / "g.json"
    shell = (f"{sys.executable} -m ghostbusters run -n {games} --max-moves 40 --record {out} "
             "| head -n 2")
    proc = subprocess.run(["bash", "-c", f"set -o pipefail; {shell}"], capture_output=True,
                          text=True, timeout=300)
    assert proc.stdout.count("\n") == 2
    assert "Traceback" not in proc.stderr and "Exception" not in proc.stderr
    assert proc.returncode == 0
    assert len(list(out.parent.glob("g-*.json"))) == games
    assert not list(out.parent.glob(".*"))


@pytest.mark.parametrize("option", ["--out", "--beliefs"])
def test_replay_outputs_refuse_to_overwrite(record, tmp_path, capsys, option):
    target = tmp_path / "x.json"
    target.write_text("keep")
    code, _, err = _run(capsys, "replay", str(record), option, str(target))
    assert code == 2 and _one_line(err) and "--force" in err
    assert target.read_text() == "keep"
    assert _run(capsys, "replay", str(record), option, str(target), "--force")[0] == 0
    assert json.loads(target.read_text())["turns"] > 0


def test_replay_out_to_stdout_is_pure_json(record, capsys):
    code, out, err = _run(capsys, "replay", str(record), "--smooth", "--out", "-")
    assert code == 0
    assert json.loads(out)["scores"]["smoothed"] is not None  # nothing but the JSON
    assert "mean P(true cell)" in err  # the table went to stderr


def test_replay_two_outputs_on_stdout_are_refused(record, capsys):
    code, _, err = _run(capsys, "replay", str(record), "--out", "-", "--beliefs", "-")
    assert code == 2 and _one_line(err) and "standard output" in err


def test_stationary_out_refuses_to_overwrite(tmp_path, capsys):
    target = tmp_path / "s.json"
    assert _run(capsys, "stationary", "-l", "ring", "--out", str(target))[0] == 0
    code, _, err = _run(capsys, "stationary", "-l", "ring", "--out", str(target))
    assert code == 2 and _one_line(err) and "--force" in err
    code, out, _ = _run(capsys, "stationary", "-l", "ring", "--out", "-")
    assert code == 0 and len(json.loads(out)["vector"]) > 0


def test_snapshot_refuses_to_overwrite_and_a_link(tmp_path, capsys):
    out = tmp_path / "f.png"
    assert _run(capsys, "snapshot", "--turn", "1", str(out))[0] == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    code, _, err = _run(capsys, "snapshot", "--turn", "1", str(out))
    assert code == 2 and _one_line(err) and "--force" in err
    victim = tmp_path / "victim.png"
    victim.write_bytes(b"keep")
    (tmp_path / "link.png").symlink_to(victim)
    code, _, err = _run(capsys, "snapshot", "--turn", "1", str(tmp_path / "link.png"), "--force")
    assert code == 2 and "symbolic link" in err
    assert victim.read_bytes() == b"keep"


def test_snapshot_on_a_full_disk_leaves_no_png(tmp_path, capsys, monkeypatch):
    real = files.os.fsync

    def full(fd):
        real(fd)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(files.os, "fsync", full)
    code, _, err = _run(capsys, "snapshot", "--turn", "1", str(tmp_path / "f.png"))
    assert code == 2 and _one_line(err) and "disk is full" in err
    assert list(tmp_path.iterdir()) == []


def test_play_record_refuses_an_earlier_recording(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    folder = tmp_path / "frames"
    folder.mkdir()
    (folder / "game.json").write_text("keep")
    code, _, err = _run(capsys, "play", "--record", str(folder), "--agent", "greedy",
                        "--max-moves", "3")
    assert code == 2 and _one_line(err) and "--force" in err
    assert (folder / "game.json").read_text() == "keep"


def test_compare_out_in_a_folder_that_cannot_be_made_fails_before_any_game(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    code, out, err = _run(capsys, "compare", "-i", "exact", "particle:50", "-n", "1",
                          "--out", str(tmp_path / "file" / "results"), "-q")
    assert code == 2 and _one_line(err) and out == ""


def test_starter_and_grade_json_go_through_the_writer(tmp_path, capsys):
    victim = tmp_path / "victim.py"
    victim.write_text("keep")
    (tmp_path / "hw").mkdir()
    (tmp_path / "hw" / "student_inference.py").symlink_to(victim)
    code, _, err = _run(capsys, "starter", str(tmp_path / "hw"), "--force")
    assert code == 2 and "symbolic link" in err and victim.read_text() == "keep"
    code, _, err = _run(capsys, "grade", str(victim), "--json", str(victim), "-q")
    assert code == 2 and "--force" in err and victim.read_text() == "keep"


def test_every_writing_command_offers_force():
    from ghostbusters.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name in ("run", "replay", "stationary", "snapshot", "play", "compare", "grade", "starter"):
        options = {o for a in sub.choices[name]._actions for o in a.option_strings}
        assert "--force" in options, name


def test_no_writer_is_left_outside_files_py():
    """Every file the package writes goes through ghostbusters.files (greps the source)."""
    root = Path(__file__).resolve().parent.parent / "ghostbusters"
    bad = []
    for path in root.rglob("*.py"):
        if path.name == "files.py":
            continue
        text = path.read_text(encoding="utf-8")
        for needle in (".write_text(", ".write_bytes(", "os.replace(", "savefig(path",
                       "image.save(surface, str", 'open(tmp, "w"', ".open(\"w\""):
            if needle in text:
                bad.append(f"{path.name}: {needle}")
    assert bad == []


def test_compare_plots_on_a_full_disk_leave_no_png(tmp_path, monkeypatch):
    from ghostbusters.board import load_layout
    from ghostbusters.experiments.compare import run_comparison
    from ghostbusters.experiments.plots import write_plots
    from ghostbusters.models.ghosts import make_ghost_model
    from ghostbusters.models.sensors import make_sensor
    from ghostbusters.world import World

    board = load_layout("oneHunt")
    world = World(board, (make_ghost_model("clockwise"),) * len(board.ghost_starts),
                  make_sensor("sonar"), max_moves=10)
    result = run_comparison(world, ["exact", "particle:20"], 1, 0)

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(files.os, "fsync", full)
    with pytest.raises(GhostbustersError, match="disk is full"):
        write_plots(result, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_kill_9_during_a_write_leaves_no_truncated_destination(tmp_path):
    script = ("import sys, time\n"
              "from ghostbusters import files\n"
              "def slow(f):\n"
              "    f.write(b'\\x89PNG' * 1000); f.flush(); print('writing', flush=True)\n"
              "    time.sleep(30)\n"
              "files.write_with(sys.argv[1], slow)\n")
    proc = subprocess.Popen([sys.executable, "-c", script, str(tmp_path / "frame.png")],
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "writing"
    proc.kill()
    proc.wait(timeout=20)
    assert not (tmp_path / "frame.png").exists()  # whole or absent, never truncated
    assert all(p.name.startswith(".frame.png.") for p in tmp_path.iterdir())  # only the temp


def test_compare_out_never_writes_through_a_link(tmp_path, capsys):
    out = tmp_path / "results"
    out.mkdir()
    victim = tmp_path / "victim.csv"
    victim.write_text("keep")
    (out / "compare.csv").symlink_to(victim)
    argv = ["compare", "-i", "exact", "-n", "1", "--max-moves", "5", "--out", str(out), "-q"]
    code, _, err = _run(capsys, *argv)
    assert code == 2 and "--force" in err
    code, printed, err = _run(capsys, *argv, "--force")
    assert code == 2 and _one_line(err) and "symbolic link" in err and printed == ""
    assert victim.read_text() == "keep"


# -- issue 22: one reader for every input file, one check for every path --------------------------

def _cli(argv: list[str], cwd: Path, timeout: float = 60) -> subprocess.CompletedProcess:
    """The command in its own process, at most 1 GiB of address space: reading a FIFO or
    /dev/zero (as the old code did) fails the test instead of hanging or eating memory."""
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))

    env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy"}
    return subprocess.run([sys.executable, "-m", "ghostbusters", *argv], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout, preexec_fn=limit)


def _refused(proc: subprocess.CompletedProcess, line: str) -> None:
    assert (proc.returncode, proc.stdout, proc.stderr) == (2, "", f"ghostbusters: error: {line}\n")


@pytest.mark.parametrize("command", [["play", "--mode", "bust", "--record", "o.gif"],
                                     ["snapshot", "--mode", "bust", "x.png"]])
def test_a_probe_script_that_is_a_device_is_refused_unread(tmp_path, command):
    """--probe-script /dev/zero once read 2.7 GB in 15 s."""
    start = time.perf_counter()
    proc = _cli([*command, "--probe-script", "/dev/zero"], tmp_path)
    _refused(proc, "/dev/zero: the probe script is a device, not a regular file (refused unread)")
    assert time.perf_counter() - start < 30 and list(tmp_path.iterdir()) == []


def test_a_case_file_linked_to_dev_zero_is_refused_unread(tmp_path):
    from ghostbusters.grading.starter import write_starter

    student = write_starter(tmp_path / "hw")
    cases = tmp_path / "cases"
    cases.mkdir()
    (cases / "q1.toml").symlink_to("/dev/zero")
    proc = _cli(["grade", str(student), "--cases", str(cases)], tmp_path)
    _refused(proc, f"{cases / 'q1.toml'}: the case file is a device, not a regular file "
                   "(refused unread)")


@pytest.mark.parametrize("command", [["replay"], ["play", "--replay"],
                                     ["snapshot", "--replay", "{fifo}", "x.png"]])
def test_a_record_fifo_with_no_writer_is_refused_without_blocking(tmp_path, command):
    """open() of a FIFO with no writer blocked forever; it is opened non-blocking now."""
    fifo = tmp_path / "game.json"
    os.mkfifo(fifo)
    argv = [a.replace("{fifo}", str(fifo)) for a in command]
    if "{fifo}" not in command:
        argv.append(str(fifo))
    proc = _cli(argv, tmp_path, timeout=30)
    _refused(proc, f"{fifo}: the record is a named pipe (FIFO), not a regular file "
                   "(refused unread)")


def test_read_capped_refuses_a_folder_by_type(tmp_path):
    with pytest.raises(GhostbustersError, match="the map is a folder, not a regular file"):
        files.read_capped(tmp_path, 100, what="map")


LONG = "n" * 300


@pytest.mark.parametrize("argv, what", [
    (["run", "-l", LONG], "--layout "),
    (["run", "-l", LONG + ".lay"], "--layout "),
    (["run", "--record", LONG], "--record "),
    (["compare", "--out", LONG, "-n", "1"], "--out "),
    (["starter", LONG], ""),
    (["grade", LONG], ""),
    (["grade", "x.py", "--cases", LONG], "--cases "),
    (["grade", "x.py", "--hide", LONG], "--hide "),
    (["play", "--agent", "greedy", "--record", LONG], "--record "),
    (["play", "--agent", "greedy", "--record", LONG + ".gif"], ""),
    (["replay", LONG], ""),
    (["run", "-i", LONG + ".py:Module"], "inference "),
])
def test_a_name_too_long_is_one_line_anywhere_a_path_goes(capsys, tmp_path, monkeypatch, argv,
                                                          what):
    """pathlib's exists/is_file raised ENAMETOOLONG (a traceback) in each of these."""
    monkeypatch.chdir(tmp_path)
    code, out, err = _run(capsys, *argv)
    assert code == 2 and _one_line(err) and out == ""
    assert err.startswith(f"ghostbusters: error: {what}")
    assert "the name is too long" in err and "characters)" in err and LONG not in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("make, words", [
    (lambda p: None, "no such folder"),
    (lambda p: p.write_text("x"), "is a file, not a folder"),
])
def test_grade_hide_must_be_an_existing_folder(capsys, tmp_path, make, words):
    """grade --hide FILE (or a missing path) was accepted, and nothing was hidden."""
    from ghostbusters.grading.starter import write_starter

    student = write_starter(tmp_path / "hw")
    hidden = tmp_path / "secret"
    make(hidden)
    code, out, err = _run(capsys, "grade", str(student), "--hide", str(hidden))
    assert (code, out) == (2, "") and err == f"ghostbusters: error: --hide {hidden}: {words}\n"


@pytest.mark.parametrize("argv, option", [
    (["run", "--record", ""], "--record"),
    (["compare", "--out", "", "-n", "1"], "--out/-o"),
    (["grade", "x.py", "--cases", ""], "--cases"),
    (["grade", "x.py", "--hide", " "], "--hide"),
    (["run", "--layout", ""], "--layout/-l"),
    (["replay", ""], "record"),
])
def test_an_empty_value_is_refused_not_ignored(capsys, tmp_path, monkeypatch, argv, option):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        main(argv)
    out, err = capsys.readouterr()
    assert exc.value.code == 2 and out == ""
    assert err == (f"ghostbusters {argv[0]}: error: argument {option}: an empty value; give one "
                   f"or leave the option out (see 'ghostbusters {argv[0]} -h')\n")
    assert list(tmp_path.iterdir()) == []


def test_no_reader_is_left_outside_files_py():
    """Every input file goes through ghostbusters.files (greps the source): files the package
    writes itself (a temporary MP4) and /proc are the only other reads."""
    root = Path(__file__).resolve().parent.parent / "ghostbusters"
    allowed = {"sandbox.py", "launch.py", "export.py", "starter.py", "fingerprint.py",
               "checkouts.py",  # is this folder a git checkout with the package in it
               "files.py", "budget.py", "bundle.py"}  # /proc, its own outputs, its own files
    bad = []
    for path in root.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        for needle in (".read_text(", ".read_bytes(", ".is_file()", ".exists()", "open(path",
                       "tomllib.load("):
            if needle in text and path.name not in allowed:
                bad.append(f"{path.name}: {needle}")
    assert bad == []
