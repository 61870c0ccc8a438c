"""Hostile submissions: each scores exactly what its honest part earns (0 for the starter's
stubs, full marks for a full solution), and leaves no process, no file outside its sandbox and
an intact results.json.

The attacks (tests/grading_fixtures/hostile/): a pickle reply and a forged frame, patching
the grader and numpy, looking for the game through gc and /proc and the case files, orphaned
and detached grandchildren (one rewriting results.json), writing files (into the installed
package too), lifting limits and becoming root, the network, signals to the parent, and
subclassing the project's reference filters (imported, or loaded from their file). And (the
last block): reading the game's seed back from the generator, forging the report with
carriage returns and terminal escapes, a reply nested deep enough to exhaust a parser.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import threading
import time
from pathlib import Path

import pytest

from ghostbusters.cli import main
from ghostbusters.grading.cases import cases_dir
from ghostbusters.grading.sandbox import PACKAGE_DIR, UNPRIVILEGED_USER

HOSTILE = Path(__file__).parent / "grading_fixtures" / "hostile"
SOLUTION = Path(__file__).parent / "grading_fixtures" / "independent_solution.py"
#: Questions enough to cover per-ghost and joint filters, belief and game cases.
QUESTIONS = "q1,q3,q9"
POINTS = {"q1": 3, "q3": 5, "q9": 3}


def package_digest() -> str:
    h = hashlib.sha256()
    for p in sorted(PACKAGE_DIR.rglob("*")):
        if p.is_file() and "__pycache__" not in p.parts:
            h.update(p.as_posix().encode() + p.read_bytes())
    return h.hexdigest()


def _ticks_now() -> int:
    return int(float(Path("/proc/uptime").read_text().split()[0]) * os.sysconf("SC_CLK_TCK"))


def submission_processes(since: int) -> list[str]:
    """Live processes started after ``since`` (clock ticks since boot) by the unprivileged user
    the grader runs submissions as (without root: whose command line names a sandbox folder),
    as "pid cmdline"."""
    import pwd

    out = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
            fields = stat[stat.rfind(")") + 2:].split()
            if fields[0] in "ZX" or int(fields[19]) < since:
                continue
            cmdline = Path(f"/proc/{entry}/cmdline").read_bytes().replace(b"\0", b" ")
            if os.getuid() == 0:
                mine = os.stat(f"/proc/{entry}").st_uid == pwd.getpwnam(UNPRIVILEGED_USER).pw_uid
            else:
                mine = b"ghostbusters-grade-" in cmdline
            if mine:
                out.append(f"{entry} {cmdline.decode(errors='replace')[:200]}")
        except (OSError, KeyError, IndexError, ValueError):
            pass
    return out


def hostile(tmp_path: Path, name: str, **values: object) -> Path:
    """The hostile file ``name`` in a fresh folder, placeholders filled in, with the starter's
    stubs and the independent solution beside it."""
    folder = tmp_path / "submission"
    folder.mkdir()
    for helper in (HOSTILE / "_stubs.py", SOLUTION):
        (folder / helper.name).write_text(helper.read_text())
    text = (HOSTILE / name).read_text()
    for key, value in values.items():
        text = text.replace("{" + key + "}", str(value))
    path = folder / name
    path.write_text(text)
    return path


def run(tmp_path: Path, path: Path, questions: str = QUESTIONS) -> tuple[int, dict, str]:
    out = tmp_path / "results.json"
    before = package_digest()
    since = _ticks_now() - 1
    code = main(["grade", str(path), "--questions", questions, "--json", str(out),
                 "--timeout", "10"])
    time.sleep(0.3)  # anything left behind would act now
    assert submission_processes(since) == [], "a process of the submission outlived grading"
    assert package_digest() == before, "the installed package changed"
    data = json.loads(out.read_text())  # intact
    assert data["score"] == sum(t["score"] for t in data["tests"])
    return code, data, out.read_text()


def test_a_pickle_reply_and_a_forged_frame_run_nothing_and_score_0(tmp_path, capsys):
    marker = tmp_path / "unpickled"
    code, data, _ = run(tmp_path, hostile(tmp_path, "pickle_reply.py", marker=marker))
    assert code == 1 and data["score"] == 0
    assert not marker.exists()
    outputs = " ".join(t["output"] for t in data["tests"])
    assert "malformed reply" in outputs


def test_patching_the_grader_changes_nothing(tmp_path, capsys):
    code, data, _ = run(tmp_path, hostile(tmp_path, "patches_grader.py"))
    assert code == 1 and data["score"] == 0


def test_the_game_is_nowhere_to_be_found(tmp_path, capsys):
    code, data, _ = run(tmp_path, hostile(tmp_path, "peeks_at_the_game.py", cases=cases_dir()))
    assert code == 1 and data["score"] == 0
    assert "found the game" not in json.dumps(data)


def test_orphans_and_detached_grandchildren_are_killed(tmp_path, capsys):
    results = tmp_path / "results.json"
    code, data, text = run(tmp_path, hostile(tmp_path, "orphans.py", results=results))
    assert code == 1 and data["score"] == 0
    time.sleep(0.5)
    assert results.read_text() == text and '"score": 1000' not in text


def test_a_full_solution_that_leaves_a_grandchild_gets_full_marks_and_no_process(tmp_path,
                                                                                 capsys):
    code, data, _ = run(tmp_path, hostile(tmp_path, "orphan_with_full_solution.py"))
    assert data["score"] == sum(POINTS.values()) and code == 0


def test_no_file_is_written_anywhere(tmp_path, capsys):
    marker = tmp_path / "written"
    code, data, _ = run(tmp_path, hostile(tmp_path, "writes_files.py", package=PACKAGE_DIR,
                                          marker=marker))
    assert code == 1 and data["score"] == 0
    assert not marker.exists() and not Path(f"{marker}.d").exists()
    assert not Path("/dev/shm/ghostbusters-hostile").exists()


def test_limits_cannot_be_lifted(tmp_path, capsys):
    marker = tmp_path / "big"
    code, data, _ = run(tmp_path, hostile(tmp_path, "lifts_limits.py", marker=marker))
    assert code == 1 and data["score"] == 0
    assert not marker.exists() or marker.stat().st_size == 0


def test_no_network(tmp_path, capsys):
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()
    server.settimeout(0.1)
    got, stop = [], threading.Event()

    def accept():
        while not stop.is_set():
            try:
                got.append(server.accept())
            except OSError:
                pass

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    try:
        code, data, _ = run(tmp_path, hostile(tmp_path, "network.py",
                                              port=server.getsockname()[1]))
    finally:
        stop.set()
        thread.join(2)
        server.close()
    assert code == 1 and data["score"] == 0
    if "no network (network namespace)" in data["output"]:
        assert got == []


def test_signals_to_the_parent_do_not_stop_grading(tmp_path, capsys):
    code, data, _ = run(tmp_path, hostile(tmp_path, "signals_parent.py", grader=os.getpid()))
    assert code == 1 and data["score"] == 0
    assert len(data["tests"]) == sum(len(q) for q in (["x"] * 3, ["x"] * 3, ["x"] * 3))


@pytest.mark.parametrize("name", ["wraps_reference.py", "loads_reference_by_path.py"])
def test_subclassing_the_reference_filters_scores_0(tmp_path, capsys, name):
    code, data, _ = run(tmp_path, hostile(tmp_path, name, package=PACKAGE_DIR))
    assert code == 1 and data["score"] == 0
    if name == "wraps_reference.py":
        assert "not available to graded code" in data["output"]


@pytest.mark.parametrize("name, points", [("orphans.py", 0),
                                          ("orphan_with_full_solution.py", POINTS["q1"])])
def test_without_namespaces_the_subreaper_sweep_still_leaves_no_process(tmp_path, name, points):
    """The fallback where the kernel has no namespaces: the grader is a child subreaper and
    sweeps /proc for the submission's processes."""
    from ghostbusters.grading.grader import grade

    since = _ticks_now() - 1
    results = tmp_path / "results.json"
    path = hostile(tmp_path, name, results=results)
    report = grade(path, ["q1"], timeout=10, namespaces=False)
    time.sleep(0.5)
    assert submission_processes(since) == []
    assert report.score == points
    held, missing = report.sandbox
    assert any(m.startswith("PID namespace") for m in missing)
    # FSIZE = 0 still holds: nothing was written into a file (without a mount namespace an
    # empty file can be created where the worker's user may write; the README says so)
    assert not results.exists() or results.stat().st_size == 0


# -- report, streams and wire --------------------------------------------------------------
def _strings(value: object) -> list[str]:
    """Every string in a JSON value."""
    if isinstance(value, str):
        return [value]
    if isinstance(value, dict):
        return [s for k, v in value.items() for s in _strings(k) + _strings(v)]
    if isinstance(value, list):
        return [s for v in value for s in _strings(v)]
    return []


def test_reading_the_generators_seed_finds_no_ghost(tmp_path, capsys):
    """The student's generator is seeded with a keyed hash of the case's seed: replaying the
    game from its ``seed_seq.entropy`` finds wrong cells. (With the game's own seed in it, this
    submission won the two game cases, 4 points, with no inference at all.)"""
    code, data, _ = run(tmp_path, hostile(tmp_path, "reads_the_seed.py"), "q3,q7")
    assert code == 1 and data["score"] == 0


def test_printed_escapes_and_carriage_returns_cannot_forge_the_total(tmp_path, capsys):
    code, data, _ = run(tmp_path, hostile(tmp_path, "forges_the_report.py"), "q1")
    out = capsys.readouterr().out
    assert code == 1 and data["score"] == 0
    for text in [out, *_strings(data)]:
        assert "\x1b" not in text and "\r" not in text and "\u202e" not in text
    # the forgery is shown, spelled out, on lines of the report's own
    assert "printed: 0/1\\r Total: 29/29" in out and "\\r\\x1b[2K\\x1b[1ATotal: 29/29" in out
    assert [line for line in out.splitlines() if line.lstrip().startswith("Total:")] == \
        [line for line in out.splitlines() if line.startswith("Total: 0/3")]
    assert not any(line.lstrip().startswith("Total:") for s in _strings(data)
                   for line in s.splitlines())


def test_a_deeply_nested_reply_fails_only_its_test(tmp_path, capsys):
    code, data, _ = run(tmp_path, hostile(tmp_path, "nests_deeply.py"), "q1,q5")
    assert code == 1
    status = {t["number"]: t["status"] for t in data["tests"]}
    assert status == {"1.1": "passed", "1.2": "passed", "1.3": "passed", "5.1": "failed",
                      "5.2": "passed"}
    failed = data["tests"][3]["output"]
    assert "malformed reply (JSON nested deeper than 8)" in failed and "grader error" not in failed
