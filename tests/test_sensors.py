"""Sensors: the likelihood is exactly what the sampler draws from, and sums to 1."""

from __future__ import annotations

import numpy as np
import pytest

from ghostbusters.board import load_layout
from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import Evidence
from ghostbusters.models.sensors import Colour, Sonar, make_sensor


def _sonar_by_enumeration(d: int, width: int = 7) -> dict[int, float]:
    """P(reading | d) by enumerating the noise e, straight from the definition."""
    weights = {e: 2.0 ** (width - abs(e)) for e in range(-width, width + 1)}
    total = sum(weights.values())
    out: dict[int, float] = {}
    for e, w in weights.items():
        r = max(0, d + e)
        out[r] = out.get(r, 0.0) + w / total
    return out


@pytest.mark.parametrize("d", [0, 1, 3, 6, 7, 8, 20])
def test_sonar_table_matches_the_definition(d):
    table = Sonar().distance_table(30)
    expect = np.zeros(table.shape[1])
    for r, p in _sonar_by_enumeration(d).items():
        expect[r] = p
    assert np.allclose(table[d], expect, atol=1e-15)
    # Every row sums to 1, including the short distances that CS188 gets wrong.
    assert abs(table[d].sum() - 1.0) < 1e-12


@pytest.mark.parametrize("sensor", [Sonar(), Sonar(width=2), Colour(), Colour(width=0)])
def test_rows_sum_to_one(sensor):
    table = sensor.distance_table(40)
    assert np.allclose(table.sum(axis=1), 1.0, atol=1e-12)
    assert (table >= 0).all()


def test_likelihood_reads_the_table_and_rules_out_pacman():
    board = load_layout("smallHunt")
    sensor = Sonar()
    pacman = board.pacman_start
    like = sensor.likelihood(board, 4, pacman)
    table = sensor.table(board)
    d = board.manhattan(pacman)
    # The sensor's likelihood is the pure table column; Pacman's cell is ruled out by the
    # hunt's evidence, not by the sensor.
    assert np.array_equal(like, table[d, 4])
    evidence = Evidence.hunt(board, sensor, 0, pacman, [4], [False])
    assert evidence.likelihood(0)[pacman] == 0.0
    others = np.arange(board.n) != pacman
    assert np.array_equal(evidence.likelihood(0)[others], table[d[others], 4])
    # Summed over every possible reading, each cell gets total probability 1.
    total = sum(sensor.likelihood(board, r, pacman) for r in range(table.shape[1]))
    assert np.allclose(total, 1.0)
    assert np.array_equal(sensor.likelihood(board, -1, pacman), np.zeros(board.n))
    assert np.array_equal(sensor.likelihood(board, 10_000, pacman), np.zeros(board.n))
    many = sensor.likelihoods(board, np.array([4, 0, -3]), pacman)
    assert np.array_equal(many[0], like) and not many[2].any()


@pytest.mark.parametrize("sensor", [Sonar(), Colour()])
def test_sampler_draws_from_the_likelihood(sensor):
    board = load_layout("openHunt")
    pacman = board.pacman_start
    ghost = board.ghost_starts[0]
    rng = np.random.default_rng(11)
    draws = sensor.sample(board, np.full(300_000, ghost), pacman, rng)
    readings = sensor.table(board).shape[1]
    freq = np.bincount(draws, minlength=readings) / draws.size
    expect = np.array([sensor.likelihood(board, r, pacman)[ghost] for r in range(readings)])
    # Standard error below 0.001 (0.00091 at p = 1/2) at 300,000 draws; 0.005 is 5.5 of them:
    # a false failure has probability below 4e-8 per reading, 4e-6 over at most 100
    # readings (normal approximation, union bound).
    assert np.abs(freq - expect).max() < 0.005
    assert expect.sum() == pytest.approx(1.0, abs=1e-12)


def test_colour_bands():
    table = Colour(width=0).distance_table(10)  # no noise: the bands themselves
    colours = [Colour.labels[int(np.argmax(row))] for row in table]
    assert colours[:8] == ["red", "red", "orange", "orange", "yellow", "yellow", "green", "green"]
    noisy = Colour().distance_table(10)
    assert noisy[0, 0] > 0.8 and noisy[10, 3] == pytest.approx(1.0)
    c = Colour()
    assert c.format(2) == "yellow" and c.parse("green") == 3 and c.format(None) == "captured"


def test_sensor_specs_and_errors():
    assert make_sensor("sonar:width=3").width == 3
    assert isinstance(make_sensor("color"), Colour)
    with pytest.raises(GhostbustersError, match="unknown sensor"):
        make_sensor("radar")
    with pytest.raises(GhostbustersError, match="whole number"):
        make_sensor("sonar:width=2.5")
    with pytest.raises(GhostbustersError, match="unknown reading"):
        Colour().parse("blue")
