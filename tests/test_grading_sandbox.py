"""The grader's machinery: the wire format, the worker's stub package, results.json on every
way out (signals, grader errors), hidden cases, --calibrate and the Gradescope bundle."""

from __future__ import annotations

import ast
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from ghostbusters.cli import main
from ghostbusters.grading.calibration import rewrite_case
from ghostbusters.grading.cases import cases_dir, load_file
from ghostbusters.grading.protocol import (
    HEADER,
    ProtocolError,
    beliefs_blob,
    decode_json,
    encode,
    read_frame,
)
from ghostbusters.grading.sandbox import PACKAGE_DIR, STUB_MODULES

FIXTURES = Path(__file__).parent / "grading_fixtures"
SOLUTION = FIXTURES / "independent_solution.py"


def frames(*chunks: bytes) -> int:
    r, w = os.pipe()
    os.write(w, b"".join(chunks))
    os.close(w)
    return r


def test_a_frame_round_trips_json_and_raw_float64():
    beliefs = np.arange(6, dtype=float).reshape(2, 3) / 15
    fd = frames(encode({"status": "ok", "beliefs": {"shape": [2, 3]}}, beliefs_blob(beliefs)))
    message, blob = read_frame(fd, time.monotonic() + 1, max_blob=48)
    assert message["beliefs"]["shape"] == [2, 3]
    assert np.array_equal(np.frombuffer(blob, "<f8").reshape(2, 3), beliefs)


@pytest.mark.parametrize("data, reason", [
    (HEADER.pack(1 << 20, 0), "at most"),                       # JSON over the cap
    (HEADER.pack(2, 1 << 27) + b"{}", "at most"),               # blob over the cap
    (HEADER.pack(5, 0) + b"[1,2]", "JSON object"),              # not an object
    (HEADER.pack(11, 0) + b'{"x": NaN }', "not a JSON"),        # NaN literal
    (b"\x80\x04\x95", "ended"),                                 # a pickle: a short header
    (HEADER.pack(2, 0) + b"\xff\xfe", "not a JSON"),            # not UTF-8
])
def test_bad_frames_are_refused(data, reason):
    with pytest.raises(ProtocolError, match=reason):
        read_frame(frames(data), time.monotonic() + 1, max_blob=1 << 26)


def test_a_silent_peer_times_out():
    r, w = os.pipe()
    with pytest.raises(TimeoutError):
        read_frame(r, time.monotonic() + 0.1)
    os.close(w)


def test_json_refuses_nan_both_ways():
    with pytest.raises(ValueError):
        encode({"x": float("nan")})
    with pytest.raises(ProtocolError):
        decode_json(b'{"x": Infinity}')


def test_the_stub_package_imports_only_itself_and_no_filter():
    """The worker's copy of the package must be closed under its own imports (a merge that
    makes base.py import a new module has to add it to STUB_MODULES), and hold no filter."""
    stub = {"ghostbusters." + m[:-3].replace("/", ".").removesuffix(".__init__")
            for m in STUB_MODULES} | {"ghostbusters", "ghostbusters.inference",
                                      "ghostbusters.grading"}
    for rel in STUB_MODULES:
        tree = ast.parse((PACKAGE_DIR / rel).read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("ghostbusters"):
                assert node.module in stub, f"{rel} imports {node.module}, not in the stub"
                if node.module == "ghostbusters":  # from ghostbusters import budget
                    for alias in node.names:
                        assert f"ghostbusters.{alias.name}" in stub, f"{rel}: {alias.name}"
    for name in ("exact", "particle", "joint", "exact_joint"):
        assert f"inference/{name}.py" not in STUB_MODULES


def grade_process(path: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "ghostbusters", "grade", str(path), "--json",
                             str(out), "--quiet", *extra], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_a_signal_still_writes_results_json_and_exits_130(tmp_path, sig):
    hang = tmp_path / "student.py"
    hang.write_text(SOLUTION.read_text() + "\n\ndef _spin(self, *args):\n    while True:\n"
                    "        pass\n\n\nExactInference.observe = _spin\n")
    out = tmp_path / "results.json"
    proc = grade_process(hang, out, "--questions", "q1,q2", "--timeout", "60")
    assert proc.stdout.readline().startswith(b"Grading")  # it has started
    time.sleep(0.8)  # into the first case, which hangs
    proc.send_signal(sig)
    stdout, _ = proc.communicate(timeout=30)
    assert proc.returncode == 130
    data = json.loads(out.read_text())
    assert data["score"] == 0 and len(data["tests"]) == 6
    assert all("interrupted" in t["output"] for t in data["tests"])
    assert b"interrupted" in stdout


def test_a_signal_before_the_first_case_still_writes_results_json(tmp_path):
    out = tmp_path / "results.json"
    proc = grade_process(SOLUTION, out, "--questions", "q1", "--timeout", "60")
    assert proc.stdout.readline().startswith(b"Grading")
    proc.send_signal(signal.SIGTERM)  # at once: the sandbox may not even have started
    proc.communicate(timeout=30)
    data = json.loads(out.read_text())
    assert len(data["tests"]) == 3
    assert proc.returncode == 130 or data["score"] == 3  # or it was done before the signal


def test_a_grader_error_still_writes_results_json(tmp_path, monkeypatch, capsys):
    import ghostbusters.grading.grader as grader

    def broken(case, runner, *rest):
        raise RuntimeError("the sandbox did not start (no /proc)")

    monkeypatch.setattr(grader, "run_case", broken)
    out = tmp_path / "results.json"
    assert main(["grade", str(SOLUTION), "--questions", "q1", "--json", str(out)]) == 1
    data = json.loads(out.read_text())
    assert data["score"] == 0 and len(data["tests"]) == 3
    assert all("grader error" in t["output"] for t in data["tests"])


def test_hidden_cases_from_a_folder(tmp_path, capsys):
    hidden = tmp_path / "hidden"
    hidden.mkdir()
    text = (cases_dir() / "q2.toml").read_text().replace('id = "q2"', 'id = "h1"')
    text = text.replace("moves = 12", "moves = 150")  # longer than one batch to the worker
    (hidden / "h1.toml").write_text(text)
    out = tmp_path / "r.json"
    assert main(["grade", str(SOLUTION), "--cases", str(hidden), "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "h1  " in printed and "Total: 3/3" in printed
    assert main(["grade", str(SOLUTION), "--cases", str(tmp_path / "none")]) == 2


def test_rewrite_case_changes_only_the_bounds_of_that_case():
    text = (cases_dir() / "q6.toml").read_text()
    new = rewrite_case(text, 2, {"tv_step": "0.5", "tv_mean": "0.25", "calibration": '"x"'})
    changed = [(a, b) for a, b in zip(text.splitlines(), new.splitlines()) if a != b]
    assert len(changed) == 3 and len(text.splitlines()) == len(new.splitlines())
    assert all(b.split(" = ")[0] in ("tv_step", "tv_mean", "calibration") for _, b in changed)


def test_calibrate_writes_the_bounds_into_the_case_file(tmp_path, capsys):
    folder = tmp_path / "cases"
    folder.mkdir()
    source = cases_dir() / "q6.toml"
    (folder / "q6.toml").write_text(source.read_text())
    assert main(["grade", "--calibrate", "q6.1", "--cases", str(folder), "--runs", "20"]) == 0
    assert "q6.1 two ghosts going south: tv_step" in capsys.readouterr().out
    case = load_file(folder / "q6.toml").cases[0]
    assert case.calibration.startswith("20 runs of the lecture's filter")
    assert load_file(folder / "q6.toml").cases[1] == load_file(source).cases[1]
    assert main(["grade", "--calibrate", "q6.9", "--cases", str(folder)]) == 2
    with pytest.raises(SystemExit) as exc:  # refused where --runs is parsed: at least 10
        main(["grade", "--calibrate", "q6.1", "--cases", str(folder), "--runs", "3"])
    assert exc.value.code == 2


def test_the_gradescope_bundle_grades_a_submission_locally(tmp_path, capsys):
    cases = tmp_path / "cases"
    cases.mkdir()
    (cases / "q1.toml").write_text((cases_dir() / "q1.toml").read_text())
    bundle = tmp_path / "autograder.zip"
    assert main(["gradescope-bundle", str(bundle), "--cases", str(cases)]) == 0
    assert main(["gradescope-bundle", str(bundle), "--cases", str(cases)]) == 2  # no --force
    root = tmp_path / "autograder"
    with zipfile.ZipFile(bundle) as z:
        names = set(z.namelist())
        assert {"setup.sh", "run_autograder", "cases/q1.toml",
                "ghostbusters/grading/worker.py"} <= names
        z.extractall(root / "source")
    (root / "submission").mkdir()
    (root / "submission" / "student_inference.py").write_text(SOLUTION.read_text())
    env = dict(os.environ, GHOSTBUSTERS_AUTOGRADER_ROOT=str(root),
               GHOSTBUSTERS_PYTHON=sys.executable)
    done = subprocess.run(["bash", str(root / "source" / "run_autograder")], env=env,
                          capture_output=True, timeout=120)
    assert done.returncode == 0, done.stderr.decode()[-2000:]
    data = json.loads((root / "results" / "results.json").read_text())
    assert data["score"] == 3 and [t["status"] for t in data["tests"]] == ["passed"] * 3
    sandbox = data["extra_data"]["sandbox"]  # the instructor's view only
    assert "sandbox" not in data["output"] and "/autograder/" not in data["output"]
    if "read-only filesystem" in sandbox:  # a mount namespace: the source is hidden too
        assert "package source and cases hidden" in sandbox
    # no submission at all: still a results.json
    (root / "submission" / "student_inference.py").unlink()
    done = subprocess.run(["bash", str(root / "source" / "run_autograder")], env=env,
                          capture_output=True, timeout=60)
    assert done.returncode == 0
    assert json.loads((root / "results" / "results.json").read_text())["score"] == 0


# -- sandbox layers: the folder, the file names -------------------------------------------------
@pytest.mark.parametrize("name, helper", [("json.py", None), ("student_inference.py", "struct.py"),
                                          ("random.py", "queue.py")])
def test_any_file_name_gets_full_marks(tmp_path, capsys, name, helper):
    """The submission is imported under a private name, its folder after the standard library:
    before, a correct json.py, or one beside a struct.py helper, scored 0 (the worker's own
    ``import json`` / ``import struct`` found the student's file)."""
    folder = tmp_path / "submission"
    folder.mkdir()
    # a helper of its own that it imports, beside one named like the standard library's
    (folder / "my_helpers.py").write_text("VALUE = 7\n")
    if helper is not None:
        (folder / helper).write_text('"""A student\'s helper."""\n\ndef normalise(x):\n'
                                     '    return x / x.sum()\n')
    (folder / name).write_text("import my_helpers\n\nassert my_helpers.VALUE == 7\n"
                               + SOLUTION.read_text())
    questions = [] if name != "random.py" else ["--questions", "q1,q9"]
    assert main(["grade", str(folder / name), "--quiet", *questions]) == 0
    assert ("Total: 30/30" if not questions else "Total: 6/6") in capsys.readouterr().out


def test_the_sandbox_folder_holds_regular_files_only_and_is_closed_to_others(tmp_path):
    from ghostbusters.grading.sandbox import build_folder

    student = tmp_path / "student_inference.py"
    student.write_text("x = 1\n")
    (tmp_path / "helper.py").write_text("y = 2\n")
    (tmp_path / "linked.py").symlink_to(student)
    (tmp_path / "dangling.py").symlink_to(tmp_path / "nowhere")
    os.mkfifo(tmp_path / "pipe.py")
    (tmp_path / "folder.py").mkdir()
    (tmp_path / "big.py").write_bytes(b"#" * ((1 << 20) + 1))
    gid = 1_500_000_123 if os.getuid() == 0 else None
    root, skipped = build_folder(student, gid)
    try:
        assert sorted(p.name for p in (root / "student").iterdir()) == ["helper.py",
                                                                        "student_inference.py"]
        assert all(not p.is_symlink() for p in (root / "student").iterdir())
        assert skipped == ["big.py (larger than 1 MiB)", "dangling.py (a symbolic link)",
                           "folder.py (a folder)", "linked.py (a symbolic link)",
                           "pipe.py (a FIFO)"]
        st = root.stat()
        if gid is None:
            assert st.st_mode & 0o777 == 0o700
        else:
            assert (st.st_mode & 0o777, st.st_uid, st.st_gid) == (0o750, 0, gid)
    finally:
        shutil.rmtree(root)


def test_the_memory_budget_is_address_space_times_processes_without_a_cgroup():
    from ghostbusters.grading.sandbox import Limits

    limits = Limits(memory_mb=2048, processes=8)
    config = limits.as_config(cgroup=False)
    assert config["as"] * config["nproc"] == 2048 << 20
    assert limits.as_config(cgroup=True)["as"] == 2048 << 20  # the cgroup caps the sum


def test_a_whole_run_budget_is_refused_when_not_positive(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["grade", str(SOLUTION), "--total-timeout", "0"])
    assert stop.value.code == 2
    assert "argument --total-timeout: '0' must be more than 0" in capsys.readouterr().err


def test_a_cgroup_is_made_with_the_budget_or_not_at_all():
    """Where the grader may make a cgroup v2 with the memory controller, it holds memory.max;
    elsewhere (cgroup v1, not delegated) there is none and the fallback is used."""
    from ghostbusters.grading.sandbox import make_cgroup, remove_cgroup

    path = make_cgroup(300 << 20)
    if path is None:
        return
    try:
        assert (path / "memory.max").read_text().strip() == str(300 << 20)
    finally:
        remove_cgroup(path)
    assert not path.exists()
