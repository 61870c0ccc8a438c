"""The native vector env: its games are exactly the single env's for the same seeds."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import ghostbusters.envs  # noqa: E402,F401  (registers the ids)
from ghostbusters.envs.vector import HuntVectorEnv  # noqa: E402
from ghostbusters.errors import GhostbustersError  # noqa: E402
from ghostbusters.game.draws import RowSampler, UniformBuffer  # noqa: E402
from ghostbusters.game.rules import streams, world_stream  # noqa: E402


def _side_by_side(num_envs, steps, seed, **kwargs):
    """Step the native env and a SyncVectorEnv of single envs with the same random moves;
    returns how many games ended (so a test knows autoreset was exercised)."""
    native = gym.make_vec("ghostbusters/Hunt-v0", num_envs=num_envs,
                          vectorization_mode="vector_entry_point", **kwargs)
    assert isinstance(native.unwrapped, HuntVectorEnv)
    sync = gym.make_vec("ghostbusters/Hunt-v0", num_envs=num_envs, vectorization_mode="sync",
                        **kwargs)
    obs_n, _ = native.reset(seed=seed)
    obs_s, _ = sync.reset(seed=seed)
    rng = np.random.default_rng(seed)
    ended = 0
    for _ in range(steps):
        for key in ("pacman", "readings"):
            np.testing.assert_array_equal(obs_n[key], obs_s[key])
        actions = rng.integers(5, size=num_envs)
        obs_n, rew_n, term_n, trunc_n, _ = native.step(actions)
        obs_s, rew_s, term_s, trunc_s, _ = sync.step(actions)
        np.testing.assert_array_equal(rew_n, rew_s)
        np.testing.assert_array_equal(term_n, term_s)
        np.testing.assert_array_equal(trunc_n, trunc_s)
        ended += int(term_n.sum() + trunc_n.sum())
    assert native.observation_space.contains(obs_n)
    return ended


@pytest.mark.parametrize("kwargs", [
    {"max_moves": 40},                                               # truncations
    {"layout": "oneHunt", "ghosts": "random"},                       # wins (terminations)
    {"layout": "smallHunt", "ghosts": "clockwise;random;gosouth;clockwise", "sensor": "colour",
     "max_moves": 50},                                               # several model groups
    {"layout": "open:6x6:2", "ghosts": "dispersing:p=0.9", "max_moves": 30},  # context model
])
@pytest.mark.parametrize("compiled", [True, False])
def test_native_vector_games_equal_single_env_games(monkeypatch, kwargs, compiled):
    from ghostbusters import kernels

    if compiled and not kernels.ENABLED:
        pytest.skip("numba is not installed")
    monkeypatch.setattr(kernels, "ENABLED", compiled)
    assert _side_by_side(6, 250, 10, **kwargs) > 6


def test_reset_seeds_and_seed_lists():
    env = HuntVectorEnv(num_envs=3)
    env.reset(seed=7)
    assert env.game_seeds == [7, 8, 9]
    env.reset(seed=[1, None, 5])
    assert env.game_seeds[0] == 1 and env.game_seeds[2] == 5
    with pytest.raises(GhostbustersError, match="2 seeds for 3"):
        env.reset(seed=[1, 2])
    with pytest.raises(GhostbustersError, match="moves 0..4"):
        env.step([0, 5, 1])


def test_world_stream_is_the_games_world_stream():
    for seed in (0, 1, 123456789, 2**63 - 5):
        np.testing.assert_array_equal(world_stream(seed).random(20), streams(seed).world.random(20))


def test_uniform_buffer_gives_each_game_its_own_stream_in_order():
    buf = UniformBuffer(3, 2, block=5)
    for b in range(3):
        buf.restart(b, np.random.default_rng(b))
    mask = np.array([[True, True], [False, True], [True, False]])
    got = [[], [], []]
    for _ in range(9):  # crosses several refills
        u = buf.take(mask)
        for b in range(3):
            got[b].extend(u[b][mask[b]].tolist())
    for b, count in enumerate(mask.sum(axis=1) * 9):
        assert got[b] == np.random.default_rng(b).random(count).tolist()


def test_row_sampler_draws_what_the_samplers_draw():
    rng = np.random.default_rng(0)
    probs = rng.random((40, 12)) * (rng.random((40, 12)) < 0.5)
    probs[np.arange(40), rng.integers(12, size=40)] += 0.1  # no empty row
    probs[:5, :4] = 0.0  # leading zeros, as a sensor row far from Pacman has
    cdf = np.cumsum(probs / probs.sum(axis=1, keepdims=True), axis=1)
    sampler = RowSampler(cdf)
    rows = rng.integers(40, size=20000)
    u = rng.random(20000)
    u[:3] = [0.0, 1 - 2**-53, 0.5]
    expected = np.argmax(cdf[rows] > (u * cdf[rows, -1])[:, None], axis=1)
    np.testing.assert_array_equal(sampler.draw(rows, u), expected)
