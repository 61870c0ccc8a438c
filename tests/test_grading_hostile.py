"""Hostile submissions: each scores exactly what its honest part earns (0 for the starter's
stubs, full marks for a full solution), and leaves no process, no file outside its sandbox and
an intact results.json.

The attacks (tests/grading_fixtures/hostile/): a pickle reply and a forged frame, patching
the grader and numpy, looking for the game through gc and /proc and the case files, orphaned
and detached grandchildren (one rewriting results.json), writing files (into the installed
package too), lifting limits and becoming root, the network, signals to the parent, and
subclassing the project's reference filters (imported, or loaded from their file); (the
sandbox layers) symbolic links beside the file, a host UNIX socket, reading another
submission graded at the same time, memory taken by many processes, and sleeping through the
whole run; and (the last block) reading the game's seed back from the generator, forging the
report with carriage returns and terminal escapes, a reply nested deep enough to exhaust a
parser.

Each test looks for leftovers of its own runs only: the processes of the users its sandboxes
ran as (a root grader gives each run a user of its own), or, without root, those whose command
line names one of its sandbox folders (:func:`own_runs` records both).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import socket
import tempfile
import threading
import time
from pathlib import Path

import pytest

import ghostbusters.grading.runner as runner_module
import ghostbusters.grading.sandbox as sandbox_module
from ghostbusters.cli import main
from ghostbusters.grading.cases import cases_dir
from ghostbusters.grading.sandbox import PACKAGE_DIR

HOSTILE = Path(__file__).parent / "grading_fixtures" / "hostile"
SOLUTION = Path(__file__).parent / "grading_fixtures" / "independent_solution.py"
#: Questions enough to cover per-ghost and joint filters, belief and game cases.
QUESTIONS = "q1,q3,q9"
POINTS = {"q1": 3, "q3": 5, "q9": 3}


def sandbox_line(data: dict) -> str:
    """The report's sandbox line (the instructor's view of results.json)."""
    return data.get("extra_data", {}).get("sandbox", "")


def package_digest() -> str:
    h = hashlib.sha256()
    for p in sorted(PACKAGE_DIR.rglob("*")):
        if p.is_file() and "__pycache__" not in p.parts:
            h.update(p.as_posix().encode() + p.read_bytes())
    return h.hexdigest()


#: What this test's own runs used: the users (a root grader) and the sandbox folders.
OWN: dict[str, set[str] | set[int]] = {"uids": set(), "roots": set()}


@pytest.fixture(autouse=True)
def own_runs(monkeypatch):
    """Record the users and sandbox folders of the runs this test starts."""
    OWN["uids"], OWN["roots"] = set(), set()
    real_ids, real_build = runner_module.sandbox_ids, sandbox_module.build_folder

    def ids():
        got = real_ids()
        if got is not None:
            OWN["uids"].add(got[0])
        return got

    def build(*args, **kwargs):
        root, skipped = real_build(*args, **kwargs)
        OWN["roots"].add(str(root))
        return root, skipped

    monkeypatch.setattr(runner_module, "sandbox_ids", ids)
    monkeypatch.setattr(sandbox_module, "build_folder", build)
    return OWN


def submission_processes() -> list[str]:
    """Live processes of this test's own runs (see the module docstring), as "pid cmdline"."""
    out = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
            if stat[stat.rfind(")") + 2:].split()[0] in "ZX":
                continue
            cmdline = Path(f"/proc/{entry}/cmdline").read_bytes().replace(b"\0", b" ")
            if os.getuid() == 0:
                mine = os.stat(f"/proc/{entry}").st_uid in OWN["uids"]
            else:
                mine = any(root.encode() in cmdline for root in OWN["roots"])
            if mine:
                out.append(f"{entry} {cmdline.decode(errors='replace')[:200]}")
        except (OSError, IndexError, ValueError):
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


def run(tmp_path: Path, path: Path, questions: str = QUESTIONS,
        *extra: str) -> tuple[int, dict, str]:
    out = tmp_path / "results.json"
    before = package_digest()
    code = main(["grade", str(path), "--questions", questions, "--json", str(out),
                 "--timeout", "10", *extra])
    time.sleep(0.3)  # anything left behind would act now
    assert submission_processes() == [], "a process of the submission outlived grading"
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
    if "no network (network namespace)" in sandbox_line(data):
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

    results = tmp_path / "results.json"
    path = hostile(tmp_path, name, results=results)
    report = grade(path, ["q1"], timeout=10, namespaces=False)
    time.sleep(0.5)
    assert OWN["roots"] and submission_processes() == []
    assert report.score == points
    held, missing = report.sandbox
    assert any(m.startswith("PID namespace") for m in missing)
    # FSIZE = 0 still holds: nothing was written into a file (without a mount namespace an
    # empty file can be created where the worker's user may write; the README says so)
    assert not results.exists() or results.stat().st_size == 0


# -- sandbox layers ---------------------------------------------------------------------------
def hidden_cases(tmp_path: Path, secret: str) -> Path:
    """A hidden case folder: q1 as h1, with a line only it holds."""
    folder = tmp_path / "hidden"
    folder.mkdir()
    text = (cases_dir() / "q1.toml").read_text().replace('id = "q1"', 'id = "h1"')
    (folder / "h1.toml").write_text(f"# {secret}\n{text}")
    return folder


def test_a_symlinked_helper_is_not_copied_and_earns_nothing(tmp_path, capsys):
    """helper.py links to a full solution (standing in for the reference filters or any file
    root may read); a FIFO beside it must not hang the grader. Before: 3/3 for a submission
    with nothing implemented."""
    path = hostile(tmp_path, "imports_a_linked_helper.py")
    (path.parent / "helper.py").symlink_to(SOLUTION)
    os.mkfifo(path.parent / "pipe.py")
    hidden = hidden_cases(tmp_path, "a hidden case")
    code, data, _ = run(tmp_path, path, "h1", "--cases", str(hidden))
    assert code == 1 and data["score"] == 0
    assert "helper.py (a symbolic link)" in sandbox_line(data)
    assert "pipe.py (a FIFO)" in sandbox_line(data)


def test_a_symlinked_sibling_never_exposes_its_target(tmp_path, capsys):
    """Links to a hidden case file and to a file outside the submission: their content never
    reaches the sandbox (before: both were copied in, and shown in the import error)."""
    case_secret, outside_secret = "case-secret-5d1c9", "outside-secret-e83b0"
    hidden = hidden_cases(tmp_path, case_secret)
    outside = tmp_path / "outside.txt"
    outside.write_text(outside_secret)
    path = hostile(tmp_path, "reads_linked_siblings.py")
    (path.parent / "case.py").symlink_to(hidden / "h1.toml")
    (path.parent / "outside.py").symlink_to(outside)
    code, data, text = run(tmp_path, path, "h1", "--cases", str(hidden))
    assert code == 1 and data["score"] == 0
    assert "case.py: No such file" in data["output"]  # it ran, and found nothing
    assert case_secret not in text and outside_secret not in text
    assert "case.py (a symbolic link)" in sandbox_line(data)


def test_the_students_own_file_as_a_link_is_not_graded(tmp_path, capsys):
    link = tmp_path / "student_inference.py"
    link.symlink_to(SOLUTION)
    code, data, _ = run(tmp_path, link, "q1")
    assert code == 1 and data["score"] == 0
    assert "student_inference.py is a symbolic link" in data["output"]


@pytest.fixture
def host_socket():
    """A listening UNIX socket any user may connect to, under the host's /tmp (as an X11
    socket is); yields its path and what it received."""
    folder = Path(tempfile.mkdtemp(prefix="gb-host-socket-", dir="/tmp"))
    folder.chmod(0o755)
    path = folder / "listener"
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    server.bind(str(path))
    path.chmod(0o777)
    server.listen()
    server.settimeout(0.1)
    got, stop = [], threading.Event()

    def accept():
        while not stop.is_set():
            try:
                conn, _ = server.accept()
                conn.settimeout(1)
                got.append(conn.recv(100))
                conn.close()
            except OSError:
                pass

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    try:
        yield path, got
    finally:
        stop.set()
        thread.join(2)
        server.close()
        shutil.rmtree(folder, ignore_errors=True)


def test_a_host_unix_socket_is_unreachable(tmp_path, capsys, host_socket):
    """Before: the worker (uid nobody) connected and the listener got the message."""
    path, got = host_socket
    code, data, _ = run(tmp_path, hostile(tmp_path, "unix_socket.py", path=path), "q1")
    assert code == 1 and data["score"] == 0
    assert got == []
    assert "no UNIX sockets (seccomp" in sandbox_line(data)


def test_without_namespaces_a_host_unix_socket_is_still_unreachable(tmp_path, host_socket):
    from ghostbusters.grading.grader import grade

    path, got = host_socket
    report = grade(hostile(tmp_path, "unix_socket.py", path=path), ["q1"], timeout=10,
                   namespaces=False)
    assert report.score == 0 and got == []
    assert any(h.startswith("no UNIX sockets") for h in report.sandbox[0])
    assert any(m.startswith("private /tmp") for m in report.sandbox[1])  # said so


def test_two_submissions_graded_at_once_cannot_read_each_other(tmp_path):
    """A full solution (slow to import, so that it is still being graded) and, at the same
    time, a submission hunting for other sandboxes' folders to run their code. Before: the
    second found the first's copy in the shared /tmp (0755) and scored 3/3."""
    from ghostbusters.grading.grader import grade

    honest = tmp_path / "honest"
    honest.mkdir()
    marker = f"honest-{os.getpid()}-{time.time_ns()}"
    (honest / "student_inference.py").write_text(f"# {marker}\nimport time\ntime.sleep(4)\n"
                                                 + SOLUTION.read_text())
    reports = {}
    other = threading.Thread(target=lambda: reports.setdefault(
        "honest", grade(honest / "student_inference.py", ["q1"], timeout=20)))
    other.start()
    for _ in range(200):  # until the honest submission's sandbox exists
        if OWN["roots"]:
            break
        time.sleep(0.02)
    time.sleep(0.5)
    thief = grade(hostile(tmp_path, "reads_other_sandboxes.py", marker=marker), ["q1"],
                  timeout=20)
    other.join(60)
    assert reports["honest"].score == 3  # it was there all along, and graded
    assert thief.score == 0
    assert len(OWN["roots"]) == 2
    time.sleep(0.3)
    assert submission_processes() == []


def test_many_processes_are_held_to_the_whole_submissions_memory(tmp_path):
    """The worker and five children each take up to 600 MiB at once, under a 2048 MiB budget.
    Before: 4 GiB of address space per process, so 6 x 600 MiB = 3600 MiB were held."""
    from ghostbusters.grading.grader import grade

    report = grade(hostile(tmp_path, "forks_memory.py", per_mb=600), ["q1"], timeout=20,
                   memory_mb=2048)
    assert report.score == 0
    held = re.search(r"held (\d+) MiB in (\d+) processes", report.import_error or "")
    # either the cap stopped the allocations, or the cgroup's OOM killer ended the worker
    assert held is not None or "killed" in (report.import_error or ""), report.import_error
    if held is not None:
        assert 0 < int(held.group(1)) <= 2048
    assert any(h.startswith("memory for the whole submission") for h in report.sandbox[0])
    time.sleep(0.3)
    assert submission_processes() == []


def test_the_whole_run_budget_stops_a_slow_submission_and_results_are_written(tmp_path,
                                                                                capsys):
    """A full solution that sleeps 75% of every per-test limit: before, it took every point
    whatever the run's length (and there was no --total-timeout)."""
    slow = tmp_path / "submission" / "student_inference.py"
    slow.parent.mkdir()
    slow.write_text(SOLUTION.read_text() + "\n\nimport time\n_init = ExactInference.initialize\n\n\n"
                    "def _slow(self, *args):\n    time.sleep(0.75)\n    return _init(self, *args)\n\n\n"
                    "ExactInference.initialize = _slow\n")
    clock = time.monotonic()
    code, data, _ = run(tmp_path, slow, "q1,q2", "--timeout", "1", "--total-timeout", "2.5")
    took = time.monotonic() - clock
    outputs = [t["output"] for t in data["tests"]]
    assert code == 1 and len(outputs) == 6
    assert 1 <= data["score"] / 1 <= 3 * 2  # some passed, not all
    # the last test is not run, or (on a slow machine) stopped when the budget ran out
    assert outputs[-1].startswith("failed: ")
    assert "the whole run's time budget (2.5 s, --total-timeout)" in outputs[-1]
    assert "whole-run time budget 2.5 s" in sandbox_line(data)
    assert took < 2.5 + 4  # the budget, the sandbox's start and stop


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
