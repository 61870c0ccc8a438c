"""Nothing a plug-in does reaches another module or the game (issue 22, item 1): frozen
evidence, a sealed world, a step limit it cannot disarm, exit codes it cannot choose.

Each test is one of the issue's reproducers (tests/inference_fixtures/hostile_modules.py):
on 6d9eb7e each one changed another module's numbers, a later game, the exit code, or ended
in a traceback.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from ghostbusters import Evidence, World, make_inference
from ghostbusters.evidence import HuntTurns
from ghostbusters.experiments.compare import run_comparison
from ghostbusters.game.check import check_inference
from ghostbusters.inference.guard import Guarded, ModuleError, WorldSeal

HOSTILE = Path(__file__).parent / "inference_fixtures" / "hostile_modules.py"


def ghostbusters(*args: str, timeout: float = 120, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ghostbusters", *args], capture_output=True,
                          text=True, timeout=timeout, **kwargs)


def one_line(proc: subprocess.CompletedProcess) -> str:
    lines = proc.stderr.strip().splitlines()
    assert "Traceback" not in proc.stderr and len(lines) == 1, proc.stderr
    return lines[0]


@pytest.fixture
def world() -> World:
    return World.from_spec("smallHunt", "clockwise", "sonar", num_ghosts=2)


# -- evidence a module cannot change --------------------------------------------------------
def _cannot_be_made_writeable(a: np.ndarray) -> None:
    while isinstance(a, np.ndarray):  # the array and every base behind it
        with pytest.raises(ValueError):
            a.setflags(write=True)
        a = a.base


def test_every_array_the_evidence_hands_out_stays_read_only(world):
    board, sensor = world.board, world.sensor
    evidences = [
        Evidence.hunt(board, sensor, 3, board.pacman_start, np.array([4, 2]), np.zeros(2, bool)),
        Evidence.hunt(board, sensor, 3, board.pacman_start, [4, 2], [False, True]),
        Evidence.probe(board, sensor, 1, 5, [0, 1], [False, False]),
        Evidence.passage(board, sensor, 2, [False, True]),
        Evidence.busted(board, sensor, 2, 7, [True, False]),
        HuntTurns(board, sensor, np.array([board.pacman_start, 3]), np.array([[1, 2], [3, -1]]),
                  np.array([[False, False], [False, True]]), np.array([1, 1])).game(1),
    ]
    evidences.append(Evidence.from_plain(board, sensor, evidences[0].to_plain()))
    for ev in evidences:
        for a in (ev.readings, ev.captured, ev.likelihoods(), ev.likelihood(0), ev.uniform(),
                  ev.ghost(1).likelihood, ev.ghost(0).uniform()):
            _cannot_be_made_writeable(a)


def test_compare_numbers_do_not_depend_on_a_plugin_that_scribbles_on_the_evidence():
    """Listed first, the plug-in moved particle:300's mean TV from 0.094 to 0.967 on 6d9eb7e;
    now its writes fail, and every other module's numbers are the same as without it."""
    world = World.from_spec("smallHunt", "clockwise", "sonar")
    alone = run_comparison(world, ["particle:300", "exact"], games=2, seed=4)
    hostile = f"{HOSTILE}:FlipsEvidence"
    beside = run_comparison(world, [hostile, "particle:300", "exact"], games=2, seed=4)
    rows = {r["spec"]: r for r in beside.table(timing=False)}
    for row in alone.table(timing=False):
        assert rows[row["spec"]] == row
    assert beside.error_by_turn["particle:300"] == alone.error_by_turn["particle:300"]
    # ... and the plug-in itself, kept from cheating, is exact.
    assert rows[hostile]["tv_mean"] == 0.0


def test_a_plugin_that_rebinds_the_evidence_is_stopped_and_undone(world):
    board = world.board
    ev = Evidence.hunt(board, world.sensor, 0, board.pacman_start, [3, 4], [False, False])
    module = Guarded(make_inference(f"{HOSTILE}:RebindsEvidence", guard=False), "hostile")
    module.initialize(world, np.random.default_rng(0))
    with pytest.raises(ModuleError, match=r"'hostile': observe changed the evidence at turn 0$"):
        module.observe(ev)
    assert ev.readings.tolist() == [3, 4]


def test_a_recorded_game_holds_the_true_readings(tmp_path):
    """``run --record`` wrote the plug-in's falsified readings on 6d9eb7e."""
    records = {}
    for spec in ("exact", f"{HOSTILE}:FlipsEvidence"):
        out = tmp_path / f"{len(records)}.json"
        proc = ghostbusters("run", "-l", "smallHunt", "-n", "1", "--seed", "3", "-i", spec,
                            "--record", str(out))
        assert proc.returncode == 0, proc.stderr
        records[spec] = json.loads(out.read_text())
    exact, hostile = records.values()
    for key in ("turns", "truth", "result"):  # all but the module's name
        assert hostile[key] == exact[key]


# -- a world and board a module cannot rebind -----------------------------------------------
@pytest.mark.parametrize("cls, what", [("MovesPacman", "board.pacman_start"),
                                       ("PacmanOffTheBoard", "board.pacman_start"),
                                       ("ShortGames", "world.max_moves")])
def test_run_stops_a_plugin_that_rebinds_the_world(cls, what):
    proc = ghostbusters("run", "-l", "smallHunt", "-n", "3", "-i", f"{HOSTILE}:{cls}")
    assert proc.returncode == 2
    line = one_line(proc)
    assert f"{cls}'" in line and line.endswith(f"initialize changed the world ({what}) before turn 0")


def test_the_seal_names_the_change_and_undoes_it(world):
    board = world.board
    start, moves, models = board.pacman_start, world.max_moves, world.ghost_models
    module = Guarded(make_inference(f"{HOSTILE}:MovesPacman", guard=False), "hostile")
    with pytest.raises(ModuleError, match=r"'hostile': initialize changed the world "
                                          r"\(board\.pacman_start\) before turn 0$"):
        module.initialize(world, np.random.default_rng(0))
    assert board.pacman_start == start
    seal = WorldSeal(world)
    object.__setattr__(world, "max_moves", 3)
    object.__setattr__(board, "__class__", type("Evil", (type(board),), {}))
    assert seal.check() == "world.max_moves"
    assert world.max_moves == moves and type(board).__name__ == "Board"
    table = models[0].table(board)  # made now: sealed from the next check on
    assert seal.check() is None
    object.__setattr__(table, "probs", table.probs.copy())
    assert seal.check() is not None and seal.check() is None
    assert table.probs.flags.writeable is False


def test_a_rebound_table_is_caught_turns_later_naming_the_turn():
    proc = ghostbusters("run", "-l", "smallHunt", "-n", "1", "-i", f"{HOSTILE}:SwapsTable")
    assert proc.returncode == 2
    assert "observe changed the world (board table" in one_line(proc)
    assert one_line(proc).endswith("at turn 2")


def test_check_reports_a_changed_world():
    """``check`` said "the contract holds" for these modules on 6d9eb7e."""
    for cls, what in (("MovesPacman", "board.pacman_start"), ("ShortGames", "world.max_moves")):
        report = check_inference(f"{HOSTILE}:{cls}")
        assert not report.ok
        assert any(f"initialize changed the world ({what})" in line for line in report.violations)


# -- a step limit a module cannot disarm ----------------------------------------------------
def test_disarming_the_timer_does_not_disarm_the_step_limit(world):
    """``signal.setitimer(ITIMER_REAL, 0)`` let a 50 s sleep run under a 2 s limit."""
    if threading.current_thread() is not threading.main_thread():
        pytest.skip("the step limit is kept in the main thread")
    module = Guarded(make_inference(f"{HOSTILE}:DisarmsTimer", guard=False), "sleeper",
                     step_timeout=0.5)
    module.initialize(world, np.random.default_rng(0))
    board = world.board
    module.observe(Evidence.hunt(board, world.sensor, 0, board.pacman_start, [1, 1], [0, 0]))
    start = time.monotonic()
    with pytest.raises(ModuleError, match=r"elapse took longer than 0.5 s at turn 1"):
        module.elapse(Evidence.hunt(board, world.sensor, 1, board.pacman_start, [1, 1], [0, 0]))
    assert time.monotonic() - start < 2.0
    # The limit is still there for the next call, and a quick call is not disturbed by it.
    honest = Guarded(make_inference("exact", guard=False), "honest", step_timeout=0.5)
    honest.initialize(world, np.random.default_rng(0))
    time.sleep(0.7)  # past the old deadline: nothing fires between calls
    assert honest.beliefs.shape == (2, board.n)


def test_check_keeps_a_step_limit_the_module_cannot_disarm():
    """``check`` had no step limit: a module that sleeps hung it."""
    if threading.current_thread() is not threading.main_thread():
        pytest.skip("the step limit is kept in the main thread")
    start = time.monotonic()
    report = check_inference(f"{HOSTILE}:DisarmsTimer", step_timeout=0.3)
    assert not report.ok
    assert any("took longer than 0.3 s (--step-timeout)" in line for line in report.violations)
    assert time.monotonic() - start < 40  # every scenario stopped, not one 50 s sleep each


def test_a_nested_guard_does_not_clear_the_outer_limit(world):
    if threading.current_thread() is not threading.main_thread():
        pytest.skip("the step limit is kept in the main thread")
    module = Guarded(make_inference(f"{HOSTILE}:NestsAGuard", guard=False), "nests",
                     step_timeout=0.5)
    module.initialize(world, np.random.default_rng(0))
    board = world.board
    start = time.monotonic()
    with pytest.raises(ModuleError, match=r"elapse took longer than 0.5 s at turn 1"):
        module.elapse(Evidence.hunt(board, world.sensor, 1, board.pacman_start, [1, 1], [0, 0]))
    assert time.monotonic() - start < 2.0


@pytest.mark.parametrize("cls", ["IgnoresAlarm", "SwallowsTimeout"])
def test_a_plugin_that_ignores_the_limit_is_ended_by_the_watchdog(cls):
    start = time.monotonic()
    proc = ghostbusters("run", "-l", "oneHunt", "-n", "1", "--step-timeout", "0.5",
                        "-i", f"{HOSTILE}:{cls}", timeout=40)
    assert proc.returncode == 2
    assert "elapse took longer than 0.5 s at turn 1 (--step-timeout)" in one_line(proc)
    assert time.monotonic() - start < 20  # not 50 s (start-up takes a few seconds)


# -- exit codes a module cannot choose ------------------------------------------------------
@pytest.mark.parametrize("cls, raised", [
    ("ChoosesExitZero", "raised GhostbustersError: all is well, exit 0"),
    ("ExitsZero", "raised SystemExit: 0"),
    ("RaisesBaseException", "raised Boom: not an Exception"),
    ("RaisesKeyboardInterrupt", "raised KeyboardInterrupt"),
    ("ReplacesSigint", "replaced the SIGINT handler"),
])
def test_run_exits_2_with_one_line_whatever_the_plugin_raises(cls, raised):
    proc = ghostbusters("run", "-l", "oneHunt", "-n", "1", "-i", f"{HOSTILE}:{cls}")
    assert proc.returncode == 2
    line = one_line(proc)
    assert f"observe {raised}" in line and "at turn 0" in line


def test_beliefs_whose_array_raises_is_one_line():
    proc = ghostbusters("run", "-l", "oneHunt", "-n", "1", "-i", f"{HOSTILE}:ArrayRaises")
    assert proc.returncode == 2
    assert "beliefs raised RuntimeError: no array for you at turn 0" in one_line(proc)


def test_check_does_not_exit_0_for_a_plugin_that_exits_0():
    proc = ghostbusters("check", f"{HOSTILE}:ExitsZero", f"{HOSTILE}:RaisesBaseException",
                        f"{HOSTILE}:ArrayRaises")
    assert proc.returncode == 1 and proc.stderr == ""
    assert "observe, turn 0 raised SystemExit: 0" in proc.stdout
    assert "raised Boom: not an Exception" in proc.stdout
    assert "raised RuntimeError: no array for you" in proc.stdout


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_real_ctrl_c_or_sigterm_in_a_plugin_still_ends_the_run(tmp_path, sig, code):
    marker = tmp_path / "marker"
    proc = subprocess.Popen(
        [sys.executable, "-m", "ghostbusters", "run", "-l", "oneHunt", "-n", "1",
         "-i", f"{HOSTILE}:SleepsAfterMarker"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        text=True, env={**__import__("os").environ, "MARKER": str(marker)},
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # as from a terminal
    try:
        deadline = time.monotonic() + 60
        while not marker.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == code, err
    assert "Traceback" not in err


# -- the done-when: compare, with a plug-in that tries each corruption ----------------------
@pytest.mark.parametrize("cls, line", [
    ("MovesPacman", "initialize changed the world (board.pacman_start)"),
    ("ShortGames", "initialize changed the world (world.max_moves)"),
    ("DisarmsTimer", "elapse took longer than 0.5 s at turn 1 (--step-timeout)"),
])
def test_compare_stops_a_corrupting_plugin_with_one_line(cls, line):
    proc = ghostbusters("compare", "-l", "oneHunt", "-n", "1", "-q", "--step-timeout", "0.5",
                        "-i", f"{HOSTILE}:{cls}", "particle:300", timeout=60)
    assert proc.returncode == 2 and proc.stdout == ""
    assert f"{cls}': {line}" in one_line(proc)
