"""``compare --agents``: the statistics, determinism over workers, the files, the CLI's errors."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from ghostbusters.cli import main
from ghostbusters.experiments.agent_compare import FILES, run_agent_comparison
from ghostbusters.world import World


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _compare(workers=1, agents=("greedy", "planner", "clairvoyant"), games=6):
    world = World.from_spec("smallHunt", "clockwise")
    return run_agent_comparison(world, agents, games, seed=5, workers=workers)


def test_the_figures_follow_from_the_scores():
    result = _compare()
    rows = {a.spec: a for a in result.agents}
    greedy = np.array(result.scores["greedy"], dtype=float)
    assert result.baseline == "greedy" and result.bound == "clairvoyant"
    for spec, row in rows.items():
        scores = np.array(result.scores[spec], dtype=float)
        assert len(scores) == row.games == 6
        assert row.mean_score == pytest.approx(scores.mean())
        assert row.ci95 == pytest.approx(1.96 * scores.std(ddof=1) / np.sqrt(6), rel=1e-3)
        assert row.vs_baseline == pytest.approx((scores - greedy).mean())
    gap = rows["clairvoyant"].mean_score - rows["greedy"].mean_score
    assert rows["planner"].gap_closed == pytest.approx(
        (rows["planner"].mean_score - rows["greedy"].mean_score) / gap)
    assert rows["greedy"].gap_closed == 0 and rows["clairvoyant"].gap_closed == 1
    # The share's interval by the delta method: the sd of d - share * e over the seeds.
    d = np.array(result.scores["planner"], dtype=float) - greedy
    e = np.array(result.scores["clairvoyant"], dtype=float) - greedy
    share = d.mean() / e.mean()
    assert rows["planner"].gap_closed_ci95 == pytest.approx(
        1.959964 * (d - share * e).std(ddof=1) / np.sqrt(6) / e.mean())
    assert rows["clairvoyant"].gap_closed_ci95 == 0
    assert rows["clairvoyant"].sees_truth and not rows["planner"].sees_truth


def test_moves_to_capture_and_paired_wins_per_game():
    # Seeds 5-10 on smallHunt, every game won (exact, seeded): greedy 726 781 785 770 780 782,
    # planner 782 770 770 782 780 777, clairvoyant 785 778 779 782 780 779.
    rows = {a.spec: a for a in _compare().agents}
    planner = rows["planner"]
    assert planner.capture_moves == pytest.approx((18 + 30 + 30 + 18 + 20 + 23) / 6)
    assert planner.capture_moves == pytest.approx(800 - planner.mean_score)
    assert (planner.beats_baseline, planner.ties_baseline, planner.loses_to_baseline) == (
        pytest.approx(2 / 6), pytest.approx(1 / 6), pytest.approx(3 / 6))
    assert (planner.beats_bound, planner.ties_bound, planner.loses_to_bound) == (
        0.0, pytest.approx(2 / 6), pytest.approx(4 / 6))
    greedy = rows["greedy"]
    assert (greedy.beats_bound, greedy.ties_bound, greedy.loses_to_bound) == (
        0.5, pytest.approx(1 / 6), pytest.approx(2 / 6))
    assert (greedy.beats_baseline, greedy.ties_baseline) == (0.0, 1.0)
    assert rows["clairvoyant"].ties_bound == 1.0


def test_moves_to_capture_count_only_the_games_won():
    world = dataclasses.replace(World.from_spec("smallHunt", "clockwise"), max_moves=30)
    result = run_agent_comparison(world, ("greedy", "stop"), 4, seed=0)
    assert result.scores == {"greedy": [570, 370, 778, 785], "stop": [170] * 4}
    greedy, stop = result.agents
    assert greedy.win_rate == 0.5 and greedy.mean_moves == 24.25
    assert greedy.capture_moves == 18.5  # the two games won, 22 and 15 moves
    assert stop.win_rate == 0 and stop.capture_moves is None and stop.capture_moves_ci95 is None
    assert (stop.beats_baseline, stop.ties_baseline, stop.loses_to_baseline) == (0, 0, 1)
    assert stop.beats_bound is None and result.bound is None


def test_workers_change_nothing_but_the_timings():
    one, two = _compare(workers=1), _compare(workers=2)
    assert one.to_dict(timing=False) == two.to_dict(timing=False)
    assert _compare(agents=("planner", "greedy")).scores["planner"] == one.scores["planner"]


def test_no_baseline_or_bound_no_gap():
    result = _compare(agents=("planner", "lookahead"), games=3)
    assert result.baseline is None and result.bound is None
    assert all(a.gap_closed is None and a.vs_baseline is None for a in result.agents)


def test_cli_prints_the_table_and_writes_the_files(capsys, tmp_path):
    out_dir = tmp_path / "agents"
    argv = ["compare", "--agents", "greedy", "planner", "clairvoyant", "--layout", "smallHunt",
            "--games", "4", "--quiet", "--out", str(out_dir)]
    code, out, err = run(capsys, *argv)
    assert code == 0, err
    for word in ("greedy", "planner", "clairvoyant", "score (95% CI)", "gap closed",
                 "moves to capture", "games > = < greedy", "games > = < clairvoyant",
                 "ms/move", "exact beliefs"):
        assert word in out
    assert sorted(p.name for p in out_dir.iterdir()) == sorted(FILES)
    data = json.loads((out_dir / "agents.json").read_text())
    assert [a["spec"] for a in data["agents"]] == ["greedy", "planner", "clairvoyant"]
    assert len(data["scores"]["planner"]) == 4
    planner = data["agents"][1]
    for key in ("capture_moves", "beats_baseline", "ties_baseline", "loses_to_baseline",
                "beats_bound", "ties_bound", "loses_to_bound"):
        assert isinstance(planner[key], float)
    header = (out_dir / "agents.csv").read_text().splitlines()[0].split(",")
    assert {"capture_moves", "beats_bound", "loses_to_bound", "ms_per_move"} <= set(header)
    code, _, err = run(capsys, *argv)  # an earlier run's files are kept without --force
    assert code == 2 and "--force" in err and err.count("\n") == 1
    assert run(capsys, *argv, "--force")[0] == 0


@pytest.mark.parametrize("argv,message", [
    (["--agents", "greedy", "greedy"], "twice"),
    (["--agents", "nosuch"], "unknown agent"),
    (["--agents", "planner:bogus=1"], "no parameter"),
    (["--agents", "greedy", "--inference", "exact", "particle"], "one --inference"),
    (["--bust", "--inference", "exact", "particle"], "one --inference"),
    (["--bust", "--agents", "greedy"], "two different"),
    (["--agents", "greedy", "--workers", "0"], "at least 1"),
    (["--agent", "clairvoyant", "--inference", "exact"], "sees the true ghost cells"),
])
def test_cli_errors_are_one_line(capsys, argv, message):
    code, _, err = run(capsys, "compare", "--layout", "oneHunt", "--games", "2", "--quiet", *argv)
    assert code == 2 and message in err and err.count("\n") == 1 and "Traceback" not in err


def test_run_plays_planners_and_the_clairvoyant(capsys):
    for spec in ("planner:info=2", "lookahead", "clairvoyant"):
        code, out, err = run(capsys, "run", "-l", "smallHunt", "-n", "2", "--agent", spec)
        assert code == 0, err
        assert f"smallHunt: {spec} + exact" in out
    code, _, err = run(capsys, "run", "-l", "smallHunt", "--agent", "planner:tour=2")
    assert code == 2 and "tour must be" in err and err.count("\n") == 1


def test_a_bad_bust_threshold_is_an_argument_error(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["compare", "--bust", "--layout", "room", "--bust-at", "0"])
    assert exit_info.value.code == 2
    assert "--bust-at: '0' must be above 0 and at most 1" in capsys.readouterr().err
