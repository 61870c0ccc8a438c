"""The compiled kernels give exactly the numbers of the numpy paths they replace."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("numba")

from ghostbusters import kernels  # noqa: E402
from ghostbusters.board import load_layout  # noqa: E402
from ghostbusters.evidence import Evidence  # noqa: E402
from ghostbusters.inference.exact import ExactInference  # noqa: E402
from ghostbusters.inference.particle import ParticleFilter, move_table, sample_successors  # noqa: E402
from ghostbusters.models.ghosts import make_ghost_model  # noqa: E402
from ghostbusters.models.sensors import make_sensor  # noqa: E402
from ghostbusters.world import World  # noqa: E402


def _hunt_evidence(world, turn, pacman, readings):
    readings = np.asarray(readings, dtype=np.int64)
    return Evidence.hunt(world.board, world.sensor, turn, pacman, readings, readings < 0)


def _both(monkeypatch, fn):
    """``fn()`` with the kernels (for any size), then with the numpy paths."""
    monkeypatch.setattr(kernels, "MIN_SIZE", 0)
    monkeypatch.setattr(kernels, "ENABLED", True)
    fast = fn()
    monkeypatch.setattr(kernels, "ENABLED", False)
    reference = fn()
    monkeypatch.setattr(kernels, "ENABLED", True)
    return fast, reference


def _beliefs(n, rows, seed=0):
    padded = np.zeros((rows, n + 1))
    padded[:, :n] = np.random.default_rng(seed).random((rows, n))
    padded[:, 3] = 0.0  # a ruled-out cell, as after a move
    padded[:, :n] /= padded[:, :n].sum(axis=1, keepdims=True)
    return padded


@pytest.mark.parametrize("layout,ghost,stencil", [
    ("smallHunt", "clockwise", False),
    ("maze", "random", False),
    ("open:120x90", "clockwise:p=0.9", True),
    ("open:100x70", "gosouth", True),
    ("open:80x80", "stationary", True),
])
def test_elapse_kernels_equal_the_gather_bit_for_bit(monkeypatch, layout, ghost, stencil):
    board = load_layout(layout)
    table = make_ghost_model(ghost).table(board)
    assert (table._stencil is not None) == stencil
    padded = _beliefs(board.n, 3)
    fast, reference = _both(monkeypatch, lambda: table.elapse_padded(padded))
    np.testing.assert_array_equal(fast, reference)
    np.testing.assert_allclose(fast.sum(axis=1), 1.0, rtol=1e-12)


def test_stencil_runs_refuse_boards_that_are_not_rasters():
    board = load_layout("smallHunt")
    table = make_ghost_model("clockwise").table(board)
    assert kernels.stencil_runs(table.pred, table.pred_probs) is None
    room = load_layout("open:5x4")
    table = make_ghost_model("clockwise").table(room)
    starts, coeffs, offsets = kernels.stencil_runs(table.pred, table.pred_probs)
    assert starts[0] == 0 and starts[-1] == room.n
    assert set(offsets[coeffs != 0].tolist()) <= {0, -5, 5, -1, 1}


def test_exact_filter_is_unchanged_on_a_large_room(monkeypatch):
    world = World.from_spec(layout="open:150x150:2")
    board = world.board

    def run():
        module = ExactInference()
        module.initialize(world, np.random.default_rng(0))
        for turn, reading in enumerate([(40, 90), (41, 88), (43, 85), (44, 84)]):
            ev = _hunt_evidence(world, turn, board.pacman_start + turn, reading)
            if turn:
                module.elapse(ev)
            module.observe(ev)
        return np.array(module.beliefs)

    fast, reference = _both(monkeypatch, run)
    np.testing.assert_array_equal(fast, reference)


@pytest.mark.parametrize("dtype", [np.int32, np.int64])
def test_particle_moves_equal_the_numpy_path(monkeypatch, dtype):
    board = load_layout("bigHunt")
    table = move_table(board, make_ghost_model("clockwise"))
    cells = np.random.default_rng(1).integers(board.n, size=(3, 20000)).astype(dtype)
    fast, reference = _both(
        monkeypatch, lambda: sample_successors(table, cells.copy(), np.random.default_rng(7)))
    np.testing.assert_array_equal(fast, reference)
    assert fast.dtype == reference.dtype
    in_place = cells.copy()
    sample_successors(table, in_place, np.random.default_rng(7), out=in_place)
    np.testing.assert_array_equal(in_place, reference)


def test_particle_likelihoods_equal_the_numpy_path(monkeypatch):
    board = load_layout("bigHunt")
    sensor = make_sensor("sonar")
    cells = np.random.default_rng(2).integers(board.n, size=(4, 5000)).astype(np.int32)
    readings = np.array([0, 9, -1, 500])  # -1 and 500: never given, likelihood 0
    for zero_at in (True, False):
        fast, reference = _both(monkeypatch, lambda z=zero_at: sensor.cell_likelihood(
            board, cells, readings, board.pacman_start, z))
        np.testing.assert_array_equal(fast, reference)
        assert not fast[2:].any()
        fast, reference = _both(monkeypatch, lambda z=zero_at: sensor.cell_likelihood(
            board, cells[0], 7, board.pacman_start, z))
        np.testing.assert_array_equal(fast, reference)


@pytest.mark.parametrize("proposal", ["bootstrap", "optimal"])
def test_particle_filter_runs_are_identical_with_and_without_kernels(monkeypatch, proposal):
    """Same seed, same particles: the kernels change no draw, so the filter's output is equal
    (a stronger statement than statistical equivalence). The bootstrap filter's observe runs
    the fused weigh-and-comb path here; turn 4's reading of 40 is farther than any cell of
    smallHunt (20 x 8), so ghost 0 also resets."""
    world = World.from_spec(num_ghosts=2)

    def run():
        module = ParticleFilter(3000, proposal=proposal)
        module.initialize(world, np.random.default_rng(3))
        assert module._comb == (proposal == "bootstrap" and kernels.ENABLED)
        for turn in range(6):
            first = 40 if turn == 4 else 6 + turn % 2
            ev = _hunt_evidence(world, turn, world.board.pacman_start, (first, 9))
            if turn:
                module.elapse(ev)
            module.observe(ev)
        assert module.resets == 1
        return np.array(module.beliefs), module.particles.copy(), module.weights.copy(), \
            module.rng.random()

    fast, reference = _both(monkeypatch, run)
    for a, b in zip(fast, reference):
        np.testing.assert_array_equal(a, b)


def test_first_above_is_argmax_of_the_comparison():
    rng = np.random.default_rng(4)
    cdf = np.cumsum(rng.random((30, 7)) * (rng.random((30, 7)) < 0.6), axis=1)
    cdf[:, -1] += 0.01
    rows = rng.integers(30, size=5000)
    u = rng.random(5000)
    out = np.empty(5000, dtype=np.int64)
    kernels.first_above(cdf, rows, u, out)
    np.testing.assert_array_equal(out, np.argmax(cdf[rows] > (u * cdf[rows, -1])[:, None], axis=1))


def test_pairwise_sum_adds_as_numpy_does():
    rng = np.random.default_rng(5)
    for n in [*range(1, 300), 1000, 4097, 100_003]:
        a = rng.random(n) * rng.choice([1e-300, 1.0, 1e10], n)
        assert kernels.pairwise_sum(a, 0, n) == a.sum()
        rows = rng.random((2, n + 1))  # a padded row, as the beliefs are kept
        assert kernels.pairwise_sum(rows[1], 0, n) == rows[:, :n].sum(axis=-1)[1]


def test_small_arrays_stay_on_numpy(monkeypatch):
    monkeypatch.setattr(kernels, "ENABLED", True)
    assert not kernels.worth(kernels.MIN_SIZE - 1) and kernels.worth(kernels.MIN_SIZE)
    monkeypatch.setattr(kernels, "ENABLED", False)
    assert not kernels.worth(10**9)
