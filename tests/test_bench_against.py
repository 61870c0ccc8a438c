"""``ghostbusters bench --against REV``: each figure in fresh processes of both checkouts, in
alternating pairs, judged by the median of the pairs' ratios.

Two stand-in checkouts whose bench reports fixed values (and keeps a log of the order it was
run in) make the verdicts exact; one real comparison of this checkout with itself shows the
command end to end.
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest

from ghostbusters.cli import main
from ghostbusters.errors import GhostbustersError
from ghostbusters.experiments import bench_against as ab

#: A stand-in checkout: its `bench` has the figures of FIGURES.json, each reporting its fixed
#: value (a "fail" value raises), and every measurement appends "TAG NAME" to LOG.
FAKE_BENCH = '''
import json, os
from dataclasses import dataclass
from typing import Callable
BENCH_MODULES = []
HERE = os.path.dirname(os.path.abspath(__file__))

@dataclass(frozen=True)
class Benchmark:
    name: str
    unit: str
    target: object
    higher_is_better: bool
    measure: Callable

def _fixed(name, value):
    def measure(quick):
        with open(os.environ["FAKE_LOG"], "a") as log:
            log.write(f"{TAG} {name} {'quick' if quick else 'full'}\\n")
        if value == "fail":
            raise RuntimeError(f"{name} broke")
        if value == "exit":
            raise SystemExit(0)  # ends the child cleanly before it writes the figure
        return (value, "a note") if name.startswith("noted") else value
    return measure

with open(os.path.join(HERE, "figures.json")) as f:
    TAG, FIGURES = json.load(f)
BENCHMARKS = [Benchmark(n, u, None, h, _fixed(n, v)) for n, u, h, v in FIGURES]

def run_benchmarks(quick=False, only=None):
    for b in BENCHMARKS:
        if not only or only in b.name:
            b.measure(quick)
    return 0
'''

FAKE_CLI = '''
from ghostbusters.experiments import bench
def main(argv):
    return bench.run_benchmarks(quick="--quick" in argv)
'''


def _checkout(folder: Path, tag: str, figures: list) -> Path:
    package = folder / "ghostbusters"
    (package / "experiments").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "experiments" / "__init__.py").write_text("")
    (package / "experiments" / "bench.py").write_text(FAKE_BENCH)
    (package / "experiments" / "figures.json").write_text(json.dumps([tag, figures]))
    (package / "cli.py").write_text(FAKE_CLI)
    return folder


@pytest.fixture
def log(tmp_path, monkeypatch):
    path = tmp_path / "log.txt"
    monkeypatch.setenv("FAKE_LOG", str(path))
    return path


def test_a_slower_time_a_slower_rate_and_a_same_figure_get_their_verdicts(tmp_path, log):
    theirs = _checkout(tmp_path / "a", "A", [["update", "ms", False, 2.0],
                                              ["games/s", "games/s", True, 100.0],
                                              ["frame", "ms", False, 4.0],
                                              ["gone", "ms", False, 1.0]])
    ours = _checkout(tmp_path / "b", "B", [["update", "ms", False, 3.0],
                                            ["games/s", "games/s", True, 80.0],
                                            ["frame", "ms", False, 4.1],
                                            ["new", "ms", False, 1.0]])
    results, only_theirs, only_ours = ab.compare(theirs, ours, pairs=3)
    by_name = {r.figure.name: r for r in results}
    assert list(by_name) == ["update", "games/s", "frame"]
    assert by_name["update"].theirs == [2.0] * 3 and by_name["update"].ours == [3.0] * 3
    assert by_name["update"].slowdown() == pytest.approx(1.5)
    assert by_name["games/s"].slowdown() == pytest.approx(100 / 80)  # a rate: REV / this
    assert by_name["frame"].slowdown() == pytest.approx(4.1 / 4.0)
    assert (only_theirs, only_ours) == (["gone"], ["new"])
    text, code = ab.report(results, only_theirs, only_ours, label="v1",
                           load=((0.5, 0.4, 0.3), (1.0, 0.9, 0.8)))
    assert code == 1
    rows = {line.split("  ")[0]: line for line in text.splitlines()}
    assert "+50.0%" in rows["update"] and rows["update"].rstrip().endswith("SLOWER")
    assert "+25.0%" in rows["games/s"] and rows["games/s"].rstrip().endswith("SLOWER")
    assert "+2.5%" in rows["frame"] and rows["frame"].rstrip().endswith("same")
    assert "only in v1: gone" in text and "only here: new" in text
    assert "0.50 0.40 0.30 before, 1.00 0.90 0.80 after" in text
    # Under a tolerance of 60% nothing is slower.
    assert ab.report(results, [], [], tolerance=0.6)[1] == 0


def test_each_figure_runs_in_its_own_process_the_order_swapped_pair_by_pair(tmp_path, log):
    theirs = _checkout(tmp_path / "a", "A", [["x", "ms", False, 1.0], ["y", "ms", False, 1.0]])
    ours = _checkout(tmp_path / "b", "B", [["x", "ms", False, 1.0], ["y", "ms", False, 1.0]])
    ab.compare(theirs, ours, pairs=2, quick=True)
    # One measurement per process: the stand-in's bench would log every figure otherwise.
    assert log.read_text().splitlines() == [
        "A x quick", "B x quick", "B y quick", "A y quick",   # pair 1: x A first, y B first
        "B x quick", "A x quick", "A y quick", "B y quick"]   # pair 2: swapped
    assert ab.report(ab.compare(theirs, ours, pairs=1, only="y")[0], [], [])[1] == 0


def test_a_figure_that_fails_is_reported_and_fails_the_comparison(tmp_path, log):
    theirs = _checkout(tmp_path / "a", "A", [["ok", "ms", False, 1.0],
                                              ["noted", "ms", False, 1.0],
                                              ["broken", "ms", False, 1.0],
                                              ["quits", "ms", False, 1.0]])
    ours = _checkout(tmp_path / "b", "B", [["ok", "ms", False, 1.0],
                                            ["noted", "ms", False, 0.5],
                                            ["broken", "ms", False, "fail"],
                                            ["quits", "ms", False, "exit"]])
    results, _, _ = ab.compare(theirs, ours, pairs=1)
    by_name = {r.figure.name: r for r in results}
    assert by_name["noted"].slowdown() == pytest.approx(0.5)  # a (value, note) figure
    assert by_name["broken"].ours == [None] and "broken broke" in by_name["broken"].error
    assert by_name["quits"].ours == [None] and "no figure came back" in by_name["quits"].error
    text, code = ab.report(results, [], [])
    assert code == 1
    assert "failed: RuntimeError: broken broke" in text
    assert "faster" in text


def test_nothing_in_common_or_a_bad_checkout_is_a_clear_error(tmp_path, log):
    theirs = _checkout(tmp_path / "a", "A", [["x", "ms", False, 1.0]])
    ours = _checkout(tmp_path / "b", "B", [["y", "ms", False, 1.0]])
    with pytest.raises(GhostbustersError, match="share no figure"):
        ab.compare(theirs, ours)
    with pytest.raises(GhostbustersError, match="has 'z' in its name"):
        ab.compare(theirs, theirs, only="z")
    with pytest.raises(GhostbustersError, match="at least 1"):
        ab.compare(theirs, theirs, pairs=0)
    (tmp_path / "empty").mkdir()
    with pytest.raises(GhostbustersError, match="does not provide the ghostbusters package"):
        ab.compare(tmp_path / "empty", theirs)


def test_slowdowns_skip_incomplete_pairs():
    pairs = ab.Pairs(ab.Figure("x", "ms", False), theirs=[1.0, None, 2.0], ours=[1.1, 1.0, None])
    assert pairs.slowdowns() == [pytest.approx(1.1)]
    assert ab.Pairs(ab.Figure("x", "ms", False)).slowdown() is None
    text, code = ab.report([pairs], [], [])
    assert code == 1 and "failed" in text


def _is_git_checkout() -> bool:
    from ghostbusters.experiments.checkouts import checkout
    return subprocess.run(["git", "rev-parse", "HEAD"], cwd=checkout(),
                          capture_output=True).returncode == 0


@pytest.mark.skipif(not _is_git_checkout(), reason="needs this checkout's git history")
def test_the_command_compares_head_with_this_checkout(capsys):
    code = main(["bench", "--against", "HEAD", "--only", "planner move, bigHunt", "--pairs", "1",
                 "--quick", "--tolerance", "1000"])
    out, err = capsys.readouterr()
    assert code == 0, out + err
    (row,) = [line for line in out.splitlines() if line.startswith("planner move, bigHunt")]
    fields = row.split("  ms  ")[1].split()  # HEAD's median, this one's, slower by, range, verdict
    times = [float(x) for x in fields[:2]]
    assert all(t > 0 and math.isfinite(t) for t in times), row
    assert fields[2].endswith("%") and fields[4] in ("same", "faster", "SLOWER"), row
    assert "1 figures, 1 pair(s) each" in out
    assert "bench: HEAD (" in err and "pair 1/1: planner move, bigHunt" in err


def test_bad_uses_of_the_command_are_one_line_and_exit_2(capsys):
    assert main(["bench", "--pairs", "3"]) == 2
    assert "--pairs and --tolerance compare with --against REV" in capsys.readouterr().err
    assert main(["bench", "--against", "no-such-revision-here", "--pairs", "1"]) == 2
    assert "unknown revision 'no-such-revision-here'" in capsys.readouterr().err
    with pytest.raises(SystemExit) as stop:
        main(["bench", "--against", "HEAD", "--pairs", "0"])
    assert stop.value.code == 2
    assert "at least 1" in capsys.readouterr().err
