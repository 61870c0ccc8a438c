"""The engine's contract: evidence, frozen tables, the registry, the checker and the guard."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ghostbusters import Evidence, World, make_inference
from ghostbusters.analysis.metrics import tv_distance
from ghostbusters.cli import main
from ghostbusters.game.bust import BustGame
from ghostbusters.game.check import check_inference
from ghostbusters.models.ghosts import GHOST_MODELS
from ghostbusters.models.sensors import SENSORS
from ghostbusters.registry import Registry

BAD = Path(__file__).parent / "inference_fixtures" / "bad_modules.py"


@pytest.fixture(scope="module")
def hunt() -> World:
    return World.from_spec("smallHunt", "clockwise", "sonar", num_ghosts=3)


# -- evidence -------------------------------------------------------------------------------
def test_hunt_evidence_rules_out_pacmans_cell_and_zeroes_captured_rows(hunt):
    board, sensor = hunt.board, hunt.sensor
    pacman = board.pacman_start
    ev = Evidence.hunt(board, sensor, 4, pacman, [3, -1, 7], [False, True, False])
    assert ev.ruled_out_before == (pacman,) and ev.ruled_out == (pacman,)
    assert ev.reading_list() == [3, None, 7] and ev.captured.tolist() == [False, True, False]
    like = ev.likelihoods()
    d = np.abs(board.xy - board.xy[pacman]).sum(axis=1)
    table = sensor.table(board)
    for g, r in ((0, 3), (2, 7)):
        expected = table[d, r].copy()
        expected[pacman] = 0.0  # a living ghost is never on Pacman's cell
        assert np.array_equal(like[g], expected)
    assert not like[1].any()
    # Per particle: the same numbers, O(particles).
    cells = np.random.default_rng(0).integers(board.n, size=500)
    for g in range(3):
        assert np.array_equal(ev.likelihood_at(g, cells), like[g][cells])
    both = ev.likelihood_at(np.array([0, 2]), np.stack([cells, cells]))
    assert np.array_equal(both, like[[0, 2]][:, cells])
    # Turn 0 has no move before it; the reset belief leaves Pacman's cell out.
    first = Evidence.hunt(board, sensor, 0, pacman, [1, 2, 3], [False] * 3)
    assert first.ruled_out_before == ()
    u = first.uniform()
    assert u[pacman] == 0 and np.isclose(u.sum(), 1) and np.allclose(u[u > 0], 1 / (board.n - 1))


def test_bust_evidence_keeps_the_probed_cell_and_rules_out_a_miss(hunt):
    board, sensor = hunt.board, hunt.sensor
    probe = Evidence.probe(board, sensor, 1, 5, [0, 1, 2], [False] * 3)
    assert probe.pacman is None and probe.ruled_out == () and probe.ruled_out_before == ()
    assert probe.likelihoods()[0, 5] == sensor.table(board)[0, 0] > 0
    miss = Evidence.busted(board, sensor, 1, 9, [False, True, False])
    like = miss.likelihoods()
    assert (like[[0, 2], 9] == 0).all() and (np.delete(like[[0, 2]], 9, axis=1) == 1).all()
    assert not like[1].any() and miss.reading_list() == [None, None, None]


def test_evidence_is_immutable_and_round_trips_as_plain_data(hunt):
    ev = Evidence.hunt(hunt.board, hunt.sensor, 2, hunt.board.pacman_start, [1, 2, 3],
                       [False] * 3)
    with pytest.raises(AttributeError):
        ev.turn = 3
    with pytest.raises(ValueError):
        ev.readings[0] = 9
    back = Evidence.from_plain(hunt.board, hunt.sensor, ev.to_plain())
    assert back.to_plain() == ev.to_plain()
    assert np.array_equal(back.likelihoods(), ev.likelihoods())


# -- frozen tables --------------------------------------------------------------------------
def test_tables_handed_to_modules_cannot_be_made_writeable_again(hunt):
    board = hunt.board
    model = hunt.ghost_models[0]
    for table in (board.neighbours, board.xy, board.walls, model.table(board).probs,
                  model.table(board).pred, hunt.sensor.table(board)):
        with pytest.raises(ValueError):
            table.setflags(write=True)
        with pytest.raises(ValueError):
            table.view().setflags(write=True)


# -- registries -----------------------------------------------------------------------------
def test_registries_name_their_choices_and_load_entry_points(tmp_path, monkeypatch):
    with pytest.raises(Exception, match="choose from clockwise, random, stationary"):
        GHOST_MODELS.get("widdershins")
    assert {"sonar", "colour"} <= set(SENSORS.names())
    dist = tmp_path / "fake_plugins-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: fake-plugins\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(
        "[ghostbusters.ghosts]\nlazy = ghostbusters.models.ghosts:Stationary\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    fresh = Registry("ghost model", "ghostbusters.ghosts")
    assert "lazy" in fresh and fresh.get("lazy").name == "stationary"
    assert not fresh.builtin("lazy")


def test_help_is_generated_from_the_registries(capsys):
    with pytest.raises(SystemExit):
        main(["run", "-h"])
    text = " ".join(capsys.readouterr().out.split())
    for name in (*GHOST_MODELS.names(), *SENSORS.names(), "exact-joint", "particle-ghost"):
        assert name in text


# -- the checker ----------------------------------------------------------------------------
# Every registered module by its name is checked by tests/test_plugins.py (which iterates the
# registry); these are the options that take other paths, and a module loaded by path.
@pytest.mark.parametrize("spec", ["particle:300", "joint:1000", "particle:200,proposal=optimal",
                                  "joint:500,proposal=optimal", f"{BAD}:Honest"])
def test_modules_with_options_and_by_path_keep_the_contract(spec):
    report = check_inference(spec)
    assert report.ok, report.violations
    assert report.steps > 100


@pytest.mark.parametrize("cls, expected", [
    ("NaNBeliefs", "NaN or infinity"),
    ("WrongShape", "beliefs has shape"),
    ("Negative", "negative entry"),
    ("RaisesOnObserve", "observe, turn 3 raised ValueError: my observe is broken"),
    ("Uniform", "which the evidence rules out"),
    ("Unseeded", "the same seed gave different beliefs"),
    ("RewritesTables", "cannot set WRITEABLE flag"),
    ("CountsNoResets", "did not count the reset"),
])
def test_the_checker_names_each_violation(cls, expected):
    report = check_inference(f"{BAD}:{cls}")
    assert not report.ok
    assert any(expected in line for line in report.violations), report.violations


def test_check_command_exit_codes(capsys):
    assert main(["check", "exact", "particle:300", "joint:1000", "exact-joint"]) == 0
    assert capsys.readouterr().out.count("the contract holds") == 4
    assert main(["check", f"{BAD}:NaNBeliefs"]) == 1
    out = capsys.readouterr().out
    assert "violation" in out and "NaN" in out
    assert main(["check", "no-such-module"]) == 2


# -- the run-time guard ---------------------------------------------------------------------
@pytest.mark.parametrize("cls, method", [("RaisesOnObserve", "observe raised ValueError"),
                                         ("NaNBeliefs", "beliefs after observe"),
                                         ("WrongShape", "beliefs after observe")])
def test_run_stops_a_bad_plugin_with_one_line(cls, method):
    proc = subprocess.run([sys.executable, "-m", "ghostbusters", "run", "-n", "2",
                           "--inference", f"{BAD}:{cls}"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert f"{cls}'" in lines[0] and method in lines[0] and "at turn" in lines[0]


def test_debug_shows_the_plugins_traceback_and_step_timeout_stops_a_hang():
    proc = subprocess.run([sys.executable, "-m", "ghostbusters", "run", "--debug",
                           "--inference", f"{BAD}:RaisesOnObserve"], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" in proc.stderr and "bad_modules.py" in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "ghostbusters", "run", "--step-timeout", "0.5",
                           "--inference", f"{BAD}:Hangs"], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2 and "took longer than 0.5 s" in proc.stderr


def test_built_in_modules_run_unguarded_and_plugins_guarded():
    assert type(make_inference("exact")).__name__ == "ExactInference"
    assert type(make_inference(f"{BAD}:Honest")).__name__ == "Guarded"


# -- bust mode through the same evidence ----------------------------------------------------
def _bust_beliefs(spec: str, seed: int = 3) -> tuple[BustGame, list[np.ndarray], list[int]]:
    world = World.from_spec("room", "clockwise", "colour", num_ghosts=2)
    game = BustGame(world, make_inference(spec), seed)
    rng = np.random.default_rng(seed)
    out, probed = [], []
    for step in range(10):
        if step == 2:  # a probe on the ghost's own cell
            probed.append(int(game.ghosts[0]))
            game.probe(probed[-1])
        elif step == 4:  # a missed bust
            probed.append(int(np.setdiff1d(np.arange(world.n), game.ghosts)[0]))
            game.bust(probed[-1])
        elif step == 6:
            game.wait()
        else:
            game.probe(int(rng.integers(world.n)))
        out.append(np.array(game.beliefs))
    return game, out, probed


def test_bust_mode_beliefs_agree_across_modules():
    game, exact, (own, missed) = _bust_beliefs("exact")
    # The ghost may sit on the probed cell: a probe there never zeroes it.
    assert exact[2][0, own] > 0
    # A missed bust is evidence: nobody is on that cell right after it.
    assert (exact[4][:, missed] == 0).all()
    for spec, tolerance in (("exact-joint", 1e-12), ("exact-ghost", 1e-12),
                            ("particle:20000", BUST_TV["particle:20000"]),
                            ("particle-ghost:20000", BUST_TV["particle-ghost:20000"]),
                            ("joint:20000", BUST_TV["joint:20000"])):
        _, beliefs, _ = _bust_beliefs(spec)
        worst = max(float(tv_distance(a, b).max()) for a, b in zip(exact, beliefs))
        assert worst <= tolerance, (spec, worst)
        assert beliefs[2][0, own] > 0 and (beliefs[4][:, missed] == 0).all()


#: The sampling filters' bound on the worst TV to exact over the 10 steps of
#: :func:`_bust_beliefs` (the worst ghost of the worst step), calibrated over game seeds
#: 1,000-1,999 (``tests/calibrate.py bust-joint,bust-particle,bust-particle-ghost 1000``).
#: The tails are heavy (a few streams lose a ghost for a step), so each bound sits above both
#: the largest of the 1,000 streams and the 1e-4 point of an exponential fit to the top 5%
#: (``tail_point``); the normal and log-normal fits' points are lower still:
#:   joint:20000           mean 0.069, sd 0.027, max 0.326, tail fit 0.324 -> 0.35
#:   particle:20000        mean 0.027, sd 0.016, max 0.395, tail fit 0.205 -> 0.45
#:   particle-ghost:20000  mean 0.027, sd 0.012, max 0.176, tail fit 0.165 -> 0.2
#: One stream in 1,000 (particle:20000) lies beyond its tail fit: 1,000 streams pin the rate
#: to about 1e-3, and 1e-4 rests on the fit. A filter that ignored the probes would be off by
#: far more (the exact beliefs move by 0.5-1 in TV over these steps).
BUST_TV = {"particle:20000": 0.45, "particle-ghost:20000": 0.2, "joint:20000": 0.35}


def bust_worst_tv(spec: str, seed: int) -> float:
    """The worst TV between ``spec``'s and exact's bust-mode beliefs on game ``seed``."""
    _, exact, _ = _bust_beliefs("exact", seed)
    _, beliefs, _ = _bust_beliefs(spec, seed)
    return max(float(tv_distance(a, b).max()) for a, b in zip(exact, beliefs))


@pytest.mark.parametrize("spec", ["exact", "exact-ghost", "particle:200", "particle-ghost:200",
                                  "joint:300", "exact-joint", f"{BAD}:Honest"])
def test_every_module_runs_in_every_front_end(spec, tmp_path, capsys):
    from ghostbusters.analysis.replay import replay
    from ghostbusters.experiments.compare import run_comparison
    from ghostbusters.game.record import read_record

    small = ["--layout", "open:6x5:2", "--seed", "4"]
    record = tmp_path / "game.json"
    assert main(["run", *small, "--inference", spec, "--record", str(record)]) == 0
    world = World.from_spec("open:6x5:2")
    result = run_comparison(world, [spec], games=1, seed=4)
    assert {m.spec for m in result.modules} >= {"exact", spec}
    game_record = read_record(record)
    sums = replay(game_record, spec).beliefs.sum(axis=2)
    living = game_record.readings >= 0
    assert np.allclose(sums[living], 1.0) and not sums[~living].any()
    game = BustGame(World.from_spec("room", "clockwise", "colour", 2), make_inference(spec), 1)
    game.probe(3)
    game.bust(int(np.setdiff1d(np.arange(game.board.n), game.ghosts)[0]))
    game.wait()
    assert np.allclose(game.beliefs.sum(axis=1)[game.ghosts >= 0], 1.0)


def test_the_graders_reference_modules_keep_the_contract():
    from ghostbusters.grading.calibration import CALIBRATION_MODULES
    from ghostbusters.grading.cases import load_questions

    specs = {case.reference for q in load_questions().values() for case in q.cases
             if case.kind == "beliefs"} | set(CALIBRATION_MODULES.values())
    for spec in sorted(specs):
        report = check_inference(spec, seeds=(0,))
        assert report.ok, (spec, report.violations)
