"""Forward-backward smoothing and Viterbi against brute-force enumeration, the exact filter,
and the true cells of seeded games."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from ghostbusters import (
    Evidence,
    Hunter,
    World,
    load_layout,
    make_agent,
    make_ghost_model,
    make_sensor,
    parse_layout,
)
from ghostbusters.analysis.replay import explain_record, replay, smooth_record, truth_scores
from ghostbusters.analysis.smoothing import (
    explain_game,
    forward_backward,
    smooth_game,
    viterbi,
)
from ghostbusters.evidence import hunt_sequence
from ghostbusters.experiments.bench_smoothing import long_game
from ghostbusters.game.loop import play_game
from ghostbusters.game.record import Recorder
from ghostbusters.inference.exact import ExactInference

TINY = "%%%%%\n%GG %\n%   %\n%  P%\n%%%%%\n"  # 3x3 open cells, two ghosts


def tiny_record(seed: int, model: str = "clockwise", sensor: str = "sonar", moves: int = 5,
                agent: str = "random"):
    board = parse_layout(TINY)
    rec = Recorder(seed=seed)
    models = [make_ghost_model(model)] * 2
    world = World(board, tuple(models), make_sensor(sensor), moves)
    play_game(world, Hunter(ExactInference(), make_agent(agent)), seed=seed, listeners=[rec])
    return rec.record


def brute_force(board, model, sensor, pacman, readings):
    """Joint weights of every path, written from the game's rules (not the module's algebra)."""
    alive = int(np.argmax(readings < 0)) if (readings < 0).any() else len(readings)
    n = board.n
    m = model.table(board).matrix()
    paths = np.array(list(itertools.product(range(n), repeat=alive)))
    cells = np.arange(n)

    def like_at(t):
        # The sensor's likelihood, and no living ghost on Pacman's cell.
        return sensor.likelihood(board, int(readings[t]), int(pacman[t])) * (cells != pacman[t])

    w = np.full(len(paths), 1.0 / n) * like_at(0)[paths[:, 0]]
    for t in range(1, alive):
        prev, cur = paths[:, t - 1], paths[:, t]
        not_caught_before = prev != pacman[t]  # Pacman's move onto the ghost captures it
        like = like_at(t)
        w = w * not_caught_before * m[prev, cur] * like[cur]
    if alive < len(readings):
        # Captured at turn `alive`: on Pacman's new cell before the move, or moved onto it.
        p = int(pacman[alive])
        prev = paths[:, -1]
        nxt = np.arange(n)
        before = (prev[:, None] == p) & (nxt[None, :] == prev[:, None])
        after = (prev[:, None] != p) * m[prev] * (nxt[None, :] == p)
        w = w * (before + after).sum(axis=1)
    return paths, w, alive


def marginals(paths, w, steps, n):
    out = np.zeros((steps, n))
    for t in range(paths.shape[1]):
        out[t] = np.bincount(paths[:, t], weights=w, minlength=n) / w.sum()
    return out


CASES = [(seed, model, sensor) for seed in range(4)
         for model, sensor in [("clockwise", "sonar"), ("random", "colour"),
                               ("gosouth:p=0.6", "sonar:width=2")]]


@pytest.mark.parametrize(("seed", "model", "sensor"), CASES)
def test_smoothing_and_viterbi_equal_enumeration(seed, model, sensor):
    record = tiny_record(seed, model, sensor)
    board, n = record.board, record.board.n
    assert record.turns >= 2
    for g, gm in enumerate(record.ghost_models):
        readings = record.readings[:, g]
        paths, w, alive = brute_force(board, gm, record.sensor, record.pacman, readings)
        assert w.sum() > 0
        got = forward_backward(gm, record.evidences(), g)
        want = marginals(paths, w, record.turns, n)
        assert got.alive == alive
        np.testing.assert_allclose(got.smoothed, want, rtol=0, atol=1e-12)
        assert np.all(got.smoothed[alive:] == 0)

        ex = viterbi(gm, record.evidences(), g)
        order = np.argsort(-w)
        assert ex.log_prob == pytest.approx(np.log(w[order[0]]), abs=1e-9)
        path_w = w[np.flatnonzero((paths == ex.path[:alive]).all(axis=1))[0]]
        assert np.log(path_w) == pytest.approx(np.log(w[order[0]]), abs=1e-9)
        if len(w) == 1 or w[order[1]] < w[order[0]] * (1 - 1e-6):  # a unique best path
            np.testing.assert_array_equal(ex.path[:alive], paths[order[0]])
        assert np.all(ex.path[alive:] == -1)


def test_without_capture_evidence_equals_enumeration_that_ignores_it():
    record = next(r for r in (tiny_record(s) for s in range(20)) if (r.readings[-1] < 0).any())
    g = int(np.flatnonzero(record.readings[-1] < 0)[0])
    readings = record.readings[:, g]
    alive = int(np.argmax(readings < 0))
    cut = readings[:alive]
    paths, w, _ = brute_force(record.board, record.ghost_models[g], record.sensor,
                              record.pacman[:alive], cut)
    got = forward_backward(record.ghost_models[g], record.evidences(), g, capture=False)
    np.testing.assert_allclose(got.smoothed[:alive], marginals(paths, w, alive, record.board.n),
                               atol=1e-12)
    np.testing.assert_allclose(got.smoothed[alive - 1], got.filtered[alive - 1], atol=1e-12)


def test_filtered_is_the_exact_filter_and_last_smoothed_equals_it():
    board = load_layout("smallHunt")
    for seed in range(3):
        rec = Recorder(seed=seed)
        world = World(board, (make_ghost_model("clockwise"),) * 4, make_sensor("sonar"), 40)
        play_game(world, Hunter(ExactInference(), make_agent("random")), seed=seed,
                  listeners=[rec])
        record = rec.record
        sm = smooth_record(record)
        live = replay(record, "exact").beliefs
        np.testing.assert_allclose(sm.filtered, live, rtol=0, atol=1e-12)
        alive = record.readings[-1] >= 0
        np.testing.assert_allclose(sm.smoothed[-1, alive], sm.filtered[-1, alive], atol=1e-12)
        # Before capture every row sums to 1; from capture on rows are zero.
        sums = sm.smoothed.sum(axis=2)
        np.testing.assert_allclose(sums[record.readings >= 0], 1.0, atol=1e-12)
        assert np.all(sums[record.readings < 0] == 0)


@pytest.mark.parametrize("capture", [True, False])
def test_smoothing_puts_more_belief_on_the_true_cells(capture):
    # 12 seeded greedy games, 4 clockwise ghosts on smallHunt; measured margins are large
    # (about 0.25 vs 0.45 mean belief on the true cell), so a 0.05 margin is a safe bound.
    board = load_layout("smallHunt")
    filtered, smoothed = [], []
    for seed in range(12):
        rec = Recorder(seed=seed)
        world = World(board, (make_ghost_model("clockwise"),) * 4, make_sensor("sonar"), 60)
        play_game(world, Hunter(ExactInference(), make_agent("greedy")), seed=seed,
                  listeners=[rec])
        sm = smooth_record(rec.record, capture=capture)
        filtered.append(truth_scores(rec.record, sm.filtered)["mean_p"])
        smoothed.append(truth_scores(rec.record, sm.smoothed)["mean_p"])
    assert np.mean(smoothed) > np.mean(filtered) + 0.05


def test_long_game_does_not_underflow():
    board = load_layout("bigHunt")
    model, sensor = make_ghost_model("clockwise"), make_sensor("sonar")
    pacman, readings, truth = long_game(board, model, sensor, 1000, seed=1)
    evidences = hunt_sequence(board, sensor, pacman, readings)
    sm = forward_backward(model, evidences)
    assert sm.resets == 0 and np.isfinite(sm.smoothed).all()
    np.testing.assert_allclose(sm.smoothed.sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(sm.smoothed[-1], sm.filtered[-1], atol=1e-12)
    ex = viterbi(model, evidences)
    assert np.isfinite(ex.log_prob) and ex.log_prob < -1000
    assert (ex.path >= 0).all()
    # The path only takes moves of positive probability, never onto Pacman's new cell.
    m = model.table(board).matrix()
    assert (m[ex.path[:-1], ex.path[1:]] > 0).all()
    assert (ex.path[:-1] != pacman[1:]).all() and (ex.path != pacman).all()
    assert np.mean(sm.smoothed[np.arange(1000), truth]) > np.mean(sm.filtered[np.arange(1000), truth])


def test_impossible_evidence_resets_like_exact_and_never_nan():
    board = parse_layout(TINY)
    model, sensor = make_ghost_model("stationary"), make_sensor("sonar:width=0")
    pacman = np.array([8, 8, 5, 4, 4, 1])
    readings = np.array([2, 1, 3, 1, 2, 1])  # a stationary ghost cannot give these distances
    exact = ExactInference()
    exact.initialize(World(board, (model,), sensor), np.random.default_rng(0))

    rows = []
    for t in range(len(pacman)):
        ev = Evidence.hunt(board, sensor, t, int(pacman[t]), [int(readings[t])], [False])
        if t:
            exact.elapse(ev)
        exact.observe(ev)
        rows.append(np.array(exact.beliefs[0]))
    evidences = hunt_sequence(board, sensor, pacman, readings)
    sm = forward_backward(model, evidences)
    assert sm.resets == exact.resets >= 1
    np.testing.assert_allclose(sm.filtered, np.array(rows), atol=1e-12)
    assert np.isfinite(sm.smoothed).all()
    np.testing.assert_allclose(sm.smoothed.sum(axis=1), 1.0, atol=1e-12)
    ex = viterbi(model, evidences)
    assert ex.resets >= 1 and ((ex.path >= 0) & (ex.path < board.n)).all()


def test_viterbi_ties_go_to_the_lowest_cell():
    board = parse_layout(TINY)
    centre = board.index(2, 2)
    sensor = make_sensor("sonar:width=0")
    pacman = np.full(4, centre)
    readings = np.ones(4, dtype=np.int64)  # distance 1 from the centre: four tied cells
    evidences = hunt_sequence(board, sensor, pacman, readings)
    ex = viterbi(make_ghost_model("stationary"), evidences)
    ring = [c for c in range(board.n) if board.manhattan(centre)[c] == 1]
    np.testing.assert_array_equal(ex.path, np.full(4, min(ring)))
    again = viterbi(make_ghost_model("stationary"), evidences)
    np.testing.assert_array_equal(ex.path, again.path)


def test_game_functions_run_each_ghost_on_its_own_readings():
    record = tiny_record(5, moves=6)
    evidences = record.evidences()
    sm = smooth_game(record.world, evidences)
    ex = explain_game(record.world, evidences)
    assert sm.smoothed.shape == (record.turns, 2, record.board.n)
    assert ex.paths.shape == (record.turns, 2)
    for g in range(2):
        one = forward_backward(record.ghost_models[g], evidences, g)
        np.testing.assert_array_equal(sm.smoothed[:, g], one.smoothed)
        # Each ghost on its own readings: the one-ghost evidence of ghost g gives the same.
        alone = hunt_sequence(record.board, record.sensor, record.pacman, record.readings[:, g])
        np.testing.assert_array_equal(
            forward_backward(record.ghost_models[g], alone).smoothed, one.smoothed)
        path = viterbi(record.ghost_models[g], evidences, g).path
        np.testing.assert_array_equal(ex.paths[:, g], path)
    assert explain_record(record).paths.shape == (record.turns, 2)
    with pytest.raises(ValueError):
        smooth_game(record.world, hunt_sequence(record.board, record.sensor, record.pacman,
                                                record.readings[:, :1]))
