"""``ghostbusters fingerprint``: the same checkout twice gives the same hashes, a deliberate
change is reported DIFFERENT with exit 1, timings are not hashed, bad input is one line and
exit 2, and ``--against`` leaves no worktree behind (on a throw-away repository, never this
one)."""

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from ghostbusters.cli import main
from ghostbusters.errors import GhostbustersError
from ghostbusters.experiments import fingerprint as fp
from ghostbusters.experiments.fingerprint_workloads import WORKLOADS

#: This checkout (the package may be installed elsewhere: CI installs it).
ROOT = Path(__file__).resolve().parents[1]

SHA = re.compile(r"[0-9a-f]{64}")


@pytest.fixture(scope="module")
def quick():
    return fp.fingerprint(quick=True)


def test_the_quick_workloads_hash_the_same_twice(quick):
    again = fp.fingerprint(quick=True)
    assert again == quick
    assert all(SHA.fullmatch(value) for value in quick.values()), quick
    # Every quick workload's every output is there: one record per game, the compare files...
    assert set(quick) == {
        "runs/run-exact-small/game-0.json", "runs/run-exact-small/game-1.json",
        "compare-bust/bust.json", "compare-bust/bust.csv",
        "replay-exact.json", "replay-exact-beliefs.json", "snapshot-big.png",
        "vector-small.steps", "single-exact.steps"}
    assert fp.report(quick, again) == (fp.report(quick, again)[0], 0)


def test_a_deliberate_change_is_reported_different_with_exit_1(quick):
    # The same record files with other contents (shorter games); the other outputs are missing.
    shorter = fp.fingerprint(only=["run-exact-small"],
                             extra_args={"run-exact-small": ["--max-moves", "5"]})
    text, code = fp.report(quick, shorter)
    status = {line.split()[0]: " ".join(line.split()[1:]) for line in text.splitlines()[1:-1]}
    assert code == 1
    assert status["runs/run-exact-small/game-0.json"] == "DIFFERENT"
    assert status["runs/run-exact-small/game-1.json"] == "DIFFERENT"
    assert status["snapshot-big.png"] == "DIFFERENT (only in A)"


def _write(path: Path, outputs: dict) -> str:
    path.write_text(json.dumps({"format": fp.FORMAT, "outputs": outputs}))
    return str(path)


def test_compare_two_files_one_entry_apart(tmp_path, capsys):
    a = _write(tmp_path / "a.json", {"x.json": "1" * 64, "y.png": "2" * 64})
    b = _write(tmp_path / "b.json", {"x.json": "1" * 64, "y.png": "3" * 64})
    assert main(["fingerprint", "--compare", a, a]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == "2 identical, 0 different"
    assert main(["fingerprint", "--compare", a, b]) == 1
    out = capsys.readouterr().out.splitlines()
    assert [line.split() for line in out[1:]] == [["x.json", "identical"], ["y.png", "DIFFERENT"],
                                                  ["1", "identical,", "1", "different"]]


def test_a_failed_workload_is_never_identical():
    failed = {"w": "failed: exit 2: ghostbusters: error: no such option"}
    assert fp.differences(failed, failed) == [("w", "DIFFERENT (failed: exit 2: ghostbusters: "
                                                    "error: no such option)")]
    assert fp.differences({"a": "1"}, {"b": "1"}) == [("a", "DIFFERENT (only in A)"),
                                                     ("b", "DIFFERENT (only in B)")]
    assert fp.report({}, {})[1] == 1  # nothing compared is no evidence


def test_timings_are_left_out_and_nothing_else(tmp_path):
    assert fp.TIMING_KEYS == {"seconds", "us_per_update", "ms_per_move", "ms_per_action"}
    rows = [{"spec": "exact", "tv_mean": 0.5, "us_per_update": t} for t in (80.1, 95.7)]
    for k, row in enumerate(rows):
        (tmp_path / f"{k}.json").write_text(json.dumps({"modules": [row], "seconds": k + 0.3}))
        (tmp_path / f"{k}.csv").write_text(f"spec,tv_mean,us_per_update\nexact,0.5,{row['us_per_update']}\n")
    assert fp.normalised(tmp_path / "0.json") == fp.normalised(tmp_path / "1.json")
    assert json.loads(fp.normalised(tmp_path / "0.json")) == {"modules": [{"spec": "exact",
                                                                            "tv_mean": 0.5}]}
    assert fp.normalised(tmp_path / "0.csv") == fp.normalised(tmp_path / "1.csv") == \
        b"spec,tv_mean\nexact,0.5\n"
    # A file without timings is hashed byte for byte: its formatting counts too.
    (tmp_path / "r.json").write_text('{"seed": 1}')
    assert fp.normalised(tmp_path / "r.json") == b'{"seed": 1}'
    (tmp_path / "broken.json").write_text('{"seconds": 1')
    assert fp.normalised(tmp_path / "broken.json") == b'{"seconds": 1'


def test_every_workload_writes_its_outputs_under_its_own_name():
    names = [w.name for w in WORKLOADS]
    assert len(set(names)) == len(names)
    for work in WORKLOADS:
        assert bool(work.cli) != bool(work.call)
        assert all(work.name in pattern for pattern in work.outputs), work


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["fingerprint", "--against", "no-such-revision-xyz"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown revision 'no-such-revision-xyz'" in err
    (tmp_path / "x.json").write_text("[]")
    assert main(["fingerprint", "--compare", str(tmp_path / "x.json"), str(tmp_path / "x.json")]) == 2
    assert capsys.readouterr().err == f"ghostbusters: error: {tmp_path / 'x.json'} is not a " \
                                      "fingerprint file (format 1)\n"
    with pytest.raises(GhostbustersError, match="is not a git checkout"):
        fp.against("HEAD", repo=tmp_path)


def _repository(tmp_path: Path) -> Path:
    """A throw-away git repository holding a copy of this checkout's package."""
    repo = tmp_path / "repo"
    repo.mkdir()
    shutil.copytree(ROOT / "ghostbusters", repo / "ghostbusters",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(ROOT / "layouts", repo / "layouts")
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@example.org"]
    subprocess.run([*git, "init", "-q"], cwd=repo, check=True)
    subprocess.run([*git, "add", "-A"], cwd=repo, check=True)
    subprocess.run([*git, "commit", "-qm", "copy"], cwd=repo, check=True)
    return repo


def _worktrees(repo: Path) -> list[str]:
    out = subprocess.run(["git", "worktree", "list", "--porcelain"], cwd=repo, check=True,
                         capture_output=True, text=True).stdout
    return [line for line in out.splitlines() if line.startswith("worktree ")]


def test_against_a_revision_runs_it_there_and_removes_the_worktree(tmp_path, monkeypatch):
    repo = _repository(tmp_path)
    theirs, ours = fp.against("HEAD", repo=repo, only=["run-exact-small"])
    assert theirs == ours and len(ours) == 2 and all(SHA.fullmatch(v) for v in ours.values())
    assert _worktrees(repo) == [f"worktree {repo}"]
    # A workload's failure inside the worktree still removes it.
    def boom(*args, **kwargs):
        raise GhostbustersError("boom")

    monkeypatch.setattr(fp, "fingerprint", boom)
    with pytest.raises(GhostbustersError, match="boom"):
        fp.against("HEAD", repo=repo)
    assert _worktrees(repo) == [f"worktree {repo}"]
