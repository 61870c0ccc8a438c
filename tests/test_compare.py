"""``ghostbusters compare``: metrics, the engine's guarantees, and the command line."""

from __future__ import annotations

import csv
import json
import sys
from dataclasses import replace

import numpy as np
import pytest

from ghostbusters import (
    Hunter,
    World,
    load_layout,
    make_agent,
    make_ghost_model,
    make_sensor,
    play_game,
)
from ghostbusters.analysis.metrics import argmax_hit, percentile, prob_true, tv_distance
from ghostbusters.cli import main
from ghostbusters.errors import GhostbustersError
from ghostbusters.experiments.compare import run_comparison, stream_key
from ghostbusters.experiments.plots import FILES
from ghostbusters.inference.exact import ExactInference
from ghostbusters.inference.spec import INFERENCE


def particle_spec(n: int, family: str = "particle") -> str:
    """A spec for the ``family`` filter with ``n`` particles (skips while it does not exist)."""
    if family not in INFERENCE:
        pytest.skip(f"no {family} module yet")
    try:
        INFERENCE.get(family)
    except GhostbustersError:
        pytest.skip(f"the {family} module does not load")
    return f"{family}:{n}"


@pytest.fixture(scope="module")
def world():
    board = load_layout("smallHunt")
    model = make_ghost_model("clockwise")
    return World(board, (model,) * 2, make_sensor("sonar"))


def summary(c, spec):
    return next(m for m in c.modules if m.spec == spec)


# -- metrics ----------------------------------------------------------------------------------
def test_metrics_match_brute_force():
    rng = np.random.default_rng(1)
    p = rng.random((3, 4, 7))
    p /= p.sum(-1, keepdims=True)
    q = rng.random((4, 7))
    q /= q.sum(-1, keepdims=True)
    cells = rng.integers(7, size=(3, 4))
    tv = tv_distance(p, q[None])
    for i in range(3):
        for g in range(4):
            assert tv[i, g] == pytest.approx(sum(abs(a - b) for a, b in zip(p[i, g], q[g])) / 2)
            assert prob_true(p, cells)[i, g] == p[i, g, cells[i, g]]
            assert argmax_hit(p, cells)[i, g] == (max(range(7), key=lambda c: p[i, g, c])
                                                  == cells[i, g])
    assert tv_distance(q, q).tolist() == [0.0] * 4
    one_hot = np.eye(7)[[0, 1]]
    assert tv_distance(one_hot[0], one_hot[1]) == 1.0
    assert percentile(np.zeros(0), 95) == 0.0
    assert percentile(np.arange(101.0), 95) == 95.0
    with pytest.raises(ValueError):
        prob_true(p, cells[:2])


# -- the engine -------------------------------------------------------------------------------
def test_exact_against_itself_is_zero_and_games_are_unchanged(world):
    c = run_comparison(world, ["exact", "exact-ghost"], games=3, seed=5)
    assert [m.spec for m in c.modules] == ["exact", "exact-ghost"]
    exact, ghost = summary(c, "exact"), summary(c, "exact-ghost")
    assert exact.tv_mean == 0.0 and exact.tv_p95 == 0.0 and exact.samples > 0
    assert ghost.tv_p95 < 1e-12  # the same filter, one ghost at a time: rounding only
    assert (ghost.p_true, ghost.argmax_hit) == pytest.approx((exact.p_true, exact.argmax_hit))
    # Watchers change nothing in a game: the reference games are plain exact games.
    for k, game in enumerate(c.games):
        plain = play_game(world, Hunter(ExactInference(), make_agent("greedy")), seed=5 + k)
        assert (game["reference"]["won"], game["reference"]["score"],
                game["reference"]["moves"]) == (plain.won, plain.score, plain.moves)
        assert game["driving"]["exact-ghost"] == game["reference"]
    assert exact.win_rate == np.mean([g["reference"]["won"] for g in c.games])


def test_exact_is_always_the_reference(world):
    c = run_comparison(world, ["exact-ghost"], games=1)
    assert [m.spec for m in c.modules] == ["exact", "exact-ghost"]
    other = run_comparison(world, ["exact"], games=1, reference="exact-ghost")
    assert [m.spec for m in other.modules] == ["exact-ghost", "exact"]
    assert other.config["reference"] == "exact-ghost" and other.modules[1].tv_p95 < 1e-12
    assert stream_key("particle:300") == stream_key("particle:300") != stream_key("particle:25")


def test_a_module_does_not_depend_on_the_others(world):
    few, many = particle_spec(25), particle_spec(200)
    alone = run_comparison(world, [few], games=2, seed=3)
    crowd = run_comparison(world, [many, "exact-ghost", few], games=2, seed=3)
    a, b = summary(alone, few), summary(crowd, few)
    assert (a.tv_mean, a.tv_p95, a.p_true, a.argmax_hit, a.win_rate, a.mean_score) == \
        (b.tv_mean, b.tv_p95, b.p_true, b.argmax_hit, b.win_rate, b.mean_score)
    assert alone.error_by_turn[few] == crowd.error_by_turn[few]
    assert replace(summary(alone, "exact"), us_per_update=0) == \
        replace(summary(crowd, "exact"), us_per_update=0)
    assert [g["reference"] for g in alone.games] == [g["reference"] for g in crowd.games]


def error_ratios(world, family: str, n_few: int, n_many: int, seed: int = 0):
    """The comparison of ``n_few`` and ``n_many`` particles on six games from ``seed``: the
    summaries (exact, few, many) and the larger of the many/few ratios of mean and p95 TV."""
    few, many = particle_spec(n_few, family), particle_spec(n_many, family)
    c = run_comparison(world, [few, many], games=6, seed=seed)
    exact, small, big = summary(c, "exact"), summary(c, few), summary(c, many)
    ratio = max(big.tv_mean / small.tv_mean, big.tv_p95 / small.tv_p95)
    return (exact, small, big), ratio


@pytest.mark.parametrize("family, n_few, n_many", [("particle", 25, 1000), ("joint", 50, 2000)])
def test_more_particles_give_smaller_error(world, family, n_few, n_many):
    """Sampling error falls like 1/sqrt(N): 40x the particles cut the error to about a sixth.
    The larger of the many/few ratios of mean and p95 TV, calibrated over 60 disjoint sets of
    six games (seeds 6,000 on, ``tests/calibrate.py compare-particle,compare-joint 60``):
    particle mean 0.144, sd 0.026, max 0.23 (1e-4 points: log-normal 0.27, exponential tail
    0.31); joint mean 0.22, sd 0.040, max 0.37 (0.41, 0.59). The bound 0.6 lies beyond all
    of them; a filter whose error did not fall with N (ratio 1) fails it."""
    (exact, small, big), ratio = error_ratios(world, family, n_few, n_many)
    assert small.particles == n_few and big.particles == n_many
    assert ratio < 0.6
    # |p(x) - q(x)| <= TV(p, q) cell by cell, so the mean P(true) is within the mean TV.
    for m in (small, big):
        assert abs(m.p_true - exact.p_true) <= m.tv_mean + 1e-12


def test_workers_give_identical_results(world):
    specs = ["exact", particle_spec(40)]
    if "joint" in INFERENCE:
        specs.append(particle_spec(100, "joint"))
    one = run_comparison(world, specs, games=3, seed=11, workers=1)
    seen = []
    two = run_comparison(world, specs, games=3, seed=11, workers=2,
                         on_game=lambda r: seen.append(r.seed))
    assert sorted(seen) == [11, 12, 13]
    assert one.to_dict(timing=False) == two.to_dict(timing=False)
    assert summary(two, specs[1]).tv_mean > 0


def test_engine_rejects_bad_input(world):
    for specs, kwargs in ((["nope"], {}), (["exact", "exact"], {}), ([""], {}),
                          (["exact"], {"workers": 0}), (["exact"], {"games": 0})):
        with pytest.raises(GhostbustersError):
            run_comparison(world, specs, **{"games": 1, **kwargs})


def test_module_errors_name_the_module(tmp_path, world):
    bad = tmp_path / "bad.py"
    bad.write_text(
        "from ghostbusters.inference.exact import ExactInference\n"
        "class Broken(ExactInference):\n"
        "    def elapse(self, evidence):\n"
        "        raise RuntimeError('boom')\n"
    )
    with pytest.raises(GhostbustersError, match=r"Broken.*elapse raised RuntimeError: boom"):
        run_comparison(world, [f"{bad}:Broken"], games=1)


# -- the command line -------------------------------------------------------------------------
def test_cli_writes_table_csv_json_and_plots(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "out"
    code = main(["compare", "--layout", "smallHunt", "-k", "2", "--inference", "exact",
                 particle_spec(30), "--games", "2", "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 0
    assert captured.err == ""  # no progress bar when stderr is not a terminal
    assert "TV mean" in captured.out and "µs/update" in captured.out
    rows = list(csv.DictReader((out / "compare.csv").open()))
    assert [r["spec"] for r in rows] == ["exact", particle_spec(30)]
    assert float(rows[0]["tv_mean"]) == 0.0 and float(rows[1]["tv_mean"]) > 0
    data = json.loads((out / "compare.json").read_text())
    assert data["config"]["games"] == 2 and len(data["games"]) == 2
    assert set(data["error_by_turn"]) == {"exact", particle_spec(30)}
    for name in FILES:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_without_matplotlib_warns_once_and_writes_data(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib -> ImportError
    out = tmp_path / "out"
    code = main(["compare", "--layout", "oneHunt", "-i", "exact", "--games", "1",
                 "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 0
    assert len(err) == 1 and "plots" in err[0] and "warning" in err[0]
    assert (out / "compare.csv").exists() and (out / "compare.json").exists()
    assert not any((out / name).exists() for name in FILES)


def test_cli_out_never_replaces_an_earlier_run_unasked(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "compare.csv").write_text("earlier\n")
    args = ["compare", "--layout", "oneHunt", "-i", "exact", "--games", "1", "--out", str(out),
            "--quiet"]
    assert main(args) == 2
    captured = capsys.readouterr()
    assert "compare.csv" in captured.err and "--force" in captured.err and captured.out == ""
    assert (out / "compare.csv").read_text() == "earlier\n"
    assert main([*args, "--force"]) == 0
    assert (out / "compare.csv").read_text().startswith("spec,")


@pytest.mark.parametrize("args", [
    ["-i", "nope"],
    ["-i", "exact", "exact"],
    ["-i", "exact:bogus=1"],
    ["-i", "exact", "--workers", "0"],
    ["-i", "exact", "--workers", "two"],
    ["-i", "exact", "--layout", "no-such-map"],
])
def test_cli_bad_input_is_one_line_and_exit_2(args, capsys):
    code = main(["compare", "--games", "1", *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith("ghostbusters: error:")


def test_exact_joint_agrees_with_exact_for_independent_ghosts(world):
    spec = "exact-joint"
    if spec not in INFERENCE:
        pytest.skip("no exact-joint module yet")
    c = run_comparison(world, ["exact"], games=2, reference=spec)
    assert [m.spec for m in c.modules] == [spec, "exact"]
    # Clockwise ghosts ignore each other: the joint posterior's marginals are exact's beliefs.
    assert summary(c, "exact").tv_p95 < 1e-9
