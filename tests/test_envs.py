"""Hunt-v0: the Gymnasium checker, and the same game as ``ghostbusters run`` for the same seed."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import ghostbusters.envs  # noqa: E402,F401  (registers the ids)
from ghostbusters.board import load_layout  # noqa: E402
from ghostbusters.envs.hunt import HuntEnv  # noqa: E402
from ghostbusters.errors import GhostbustersError  # noqa: E402
from ghostbusters.game.agents import make_agent  # noqa: E402
from ghostbusters.game.loop import Hunter, Listener, play_game  # noqa: E402
from ghostbusters.inference.base import make_inference  # noqa: E402
from ghostbusters.models.ghosts import make_ghost_model  # noqa: E402
from ghostbusters.models.sensors import make_sensor  # noqa: E402


class Tape(Listener):
    """Each turn's move, Pacman's cell, readings and score, and the result."""

    def __init__(self):
        self.turns = []
        self.result = None

    def on_turn(self, event):
        obs = event.observation
        self.turns.append((event.move, obs.pacman, obs.readings, event.score))

    def on_end(self, result):
        self.result = result


def _run_game(seed, layout="smallHunt", ghosts="clockwise", sensor="sonar", max_moves=500):
    board = load_layout(layout)
    models = [make_ghost_model(ghosts)] * len(board.ghost_starts)
    tape = Tape()
    play_game(board, models, make_sensor(sensor), Hunter(make_inference("exact"),
              make_agent("greedy")), seed=seed, max_moves=max_moves, listeners=[tape])
    return board, tape


def test_check_env_passes_for_hunt():
    check_env(gym.make("ghostbusters/Hunt-v0").unwrapped, skip_render_check=False)
    check_env(HuntEnv(layout="oneHunt", ghosts="random", sensor="colour"))


@pytest.mark.parametrize("seed,layout,ghosts,sensor", [
    (0, "smallHunt", "clockwise", "sonar"),
    (3, "smallHunt", "random", "sonar"),
    (11, "maze", "clockwise:p=0.9", "colour"),
    (5, "bigHunt", "gosouth", "sonar"),
])
def test_same_seed_same_game_as_run(seed, layout, ghosts, sensor):
    """The greedy hunter's moves played through the env give the game play_game played."""
    board, tape = _run_game(seed, layout, ghosts, sensor)
    env = gym.make("ghostbusters/Hunt-v0", layout=layout, ghosts=ghosts, sensor=sensor)
    code = env.unwrapped.captured_code
    obs, info = env.reset(seed=seed)
    total = 0.0
    terminated = truncated = False
    for move, pacman, readings, score in tape.turns:
        if move is not None:
            obs, reward, terminated, truncated, info = env.step(move)
            total += reward
        assert tuple(obs["pacman"]) == board.cell(pacman)
        assert obs["readings"].tolist() == [code if r is None else r for r in readings]
        assert info["score"] == score == total
    assert terminated == tape.result.won
    assert truncated == (not tape.result.won)
    assert info["turn"] == tape.result.moves


def test_truncated_at_max_moves_and_episode_steps():
    env = gym.make("ghostbusters/Hunt-v0", ghosts="stationary", max_moves=7)
    env.reset(seed=1)
    flags = [env.step(0)[2:4] for _ in range(7)]
    assert flags == [(False, False)] * 6 + [(False, True)]
    env = gym.make("ghostbusters/Hunt-v0", ghosts="stationary", max_episode_steps=3)
    env.reset(seed=1)
    assert [env.step(0)[3] for _ in range(3)] == [False, False, True]


def test_reward_is_the_score_change_and_a_wall_move_is_stop():
    env = HuntEnv()
    obs, info = env.reset(seed=2)
    assert info["action_mask"].tolist() == [1, 0, 1, 1, 0]  # smallHunt's start corner
    obs2, reward, *_, info2 = env.step(1)  # North: a wall
    assert obs2["pacman"].tolist() == obs["pacman"].tolist()
    assert reward == -1 and info2["score"] == -1


def test_reset_without_seed_follows_the_seeded_stream():
    env = HuntEnv()
    env.reset(seed=42)
    env.reset()
    first = env.game_seed
    env.reset(seed=42)
    env.reset()
    assert env.game_seed == first != 42


def test_bad_options_are_one_line_errors():
    with pytest.raises(GhostbustersError, match="unknown ghost model"):
        HuntEnv(ghosts="nonsense")
    with pytest.raises(GhostbustersError, match="render_mode"):
        HuntEnv(render_mode="vr")
    with pytest.raises(GhostbustersError, match="ghost starts"):
        HuntEnv(layout="oneHunt", num_ghosts=3)
    env = HuntEnv()
    env.reset(seed=0)
    with pytest.raises(GhostbustersError, match="not a move"):
        env.step(7)


def test_render_modes():
    env = HuntEnv(render_mode="rgb_array", cell_size=10)
    env.reset(seed=0)
    frame = env.render()
    board = env.board
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[1] == board.width * 10
    # Pacman's yellow is drawn on his cell (bottom-left at (1, 6) on smallHunt: row 1 from top).
    x, y = board.cell(board.pacman_start)
    patch = frame[(board.height - 1 - y) * 10:(board.height - y) * 10, x * 10:(x + 1) * 10]
    assert ((patch[..., 0] > 200) & (patch[..., 1] > 180) & (patch[..., 2] < 100)).any()
    env = HuntEnv(render_mode="ansi")
    env.reset(seed=0)
    text = env.render()
    assert "P" in text and "score 0" in text

