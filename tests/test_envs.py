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
from ghostbusters.inference.spec import make_inference  # noqa: E402
from ghostbusters.world import World  # noqa: E402


class Tape(Listener):
    """Each turn's move, Pacman's cell, readings and score, and the result."""

    def __init__(self):
        self.turns = []
        self.result = None

    def on_turn(self, event):
        ev = event.evidence
        self.turns.append((event.move, ev.pacman, ev.reading_list(), event.score))

    def on_end(self, result):
        self.result = result


def _run_game(seed, layout="smallHunt", ghosts="clockwise", sensor="sonar", max_moves=500):
    world = World.from_spec(layout=layout, ghosts=ghosts, sensor=sensor, max_moves=max_moves)
    tape = Tape()
    play_game(world, Hunter(make_inference("exact"), make_agent("greedy")), seed=seed,
              listeners=[tape])
    return world.board, tape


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


def test_human_mode_shows_the_frame_in_a_window(pygame_display):
    import pygame

    env = HuntEnv(render_mode="human", cell_size=10)
    env.reset(seed=0)  # human mode draws on reset and step
    env.step(3)
    window = pygame.surfarray.array3d(pygame.display.get_surface()).transpose(1, 0, 2)
    env.render_mode = "rgb_array"
    np.testing.assert_array_equal(window, env.render())
    env.close()



# -- wrappers -------------------------------------------------------------------------------

from ghostbusters.envs.wrappers import (  # noqa: E402
    BeliefObservation,
    FullyObservable,
    VectorBeliefObservation,
    belief_image,
)


@pytest.mark.parametrize("make", [
    lambda: BeliefObservation(gym.make("ghostbusters/Hunt-v0")),
    lambda: BeliefObservation(gym.make("ghostbusters/Hunt-v0", layout="oneHunt"),
                              inference="particle:50", image=True),
    lambda: FullyObservable(gym.make("ghostbusters/Hunt-v0")),
    lambda: FullyObservable(BeliefObservation(gym.make("ghostbusters/Hunt-v0"))),
    lambda: BeliefObservation(HuntEnv()),
    lambda: BeliefObservation(HuntEnv(layout="maze"), inference="particle:50"),
    lambda: BeliefObservation(HuntEnv(), image=True),
    lambda: FullyObservable(HuntEnv()),
    lambda: FullyObservable(BeliefObservation(HuntEnv(layout="oneHunt"))),
])
@pytest.mark.filterwarnings("ignore:.*different from the unwrapped")
def test_check_env_passes_for_the_wrappers(make):
    check_env(make(), skip_render_check=True)


def _wrapped(**kwargs):
    return FullyObservable(BeliefObservation(gym.make("ghostbusters/Hunt-v0", **kwargs),
                                             inference="particle:50", image=True))


def _play(env, seed, steps=30):
    """The observations of ``steps`` fixed moves from ``reset(seed=seed)``."""
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for t in range(steps):
        obs, _, term, trunc, _ = env.step(t % 5)
        out.append(obs)
        if term or trunc:
            break
    return out


def _assert_same_observations(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert sorted(x) == sorted(y)
        for key in x:
            np.testing.assert_array_equal(x[key], y[key])


def test_a_wrapped_envs_spec_rebuilds_it():
    env = _wrapped(layout="oneHunt")
    assert [(w.name, w.kwargs) for w in env.spec.additional_wrappers] == [
        ("BeliefObservation", {"inference": "particle:50", "image": True}),
        ("FullyObservable", {}),
    ]
    again = gym.make(env.spec)
    assert isinstance(again, FullyObservable) and isinstance(again.env, BeliefObservation)
    assert again.env.spec_string == "particle:50" and again.env.image
    _assert_same_observations(_play(env, 7), _play(again, 7))


@pytest.mark.parametrize("mode", ["sync", "async"])
@pytest.mark.parametrize("from_spec", [False, True])
def test_make_vec_with_the_wrappers(mode, from_spec):
    """Each sub-env of make_vec(wrappers=...) (or of the wrapped env's spec) plays the game
    of the single wrapped env with its seed."""
    if from_spec:
        vec = gym.make_vec(_wrapped(layout="oneHunt").spec, num_envs=2, vectorization_mode=mode)
    else:
        vec = gym.make_vec("ghostbusters/Hunt-v0", num_envs=2, vectorization_mode=mode,
                           layout="oneHunt", wrappers=[
                               lambda e: BeliefObservation(e, inference="particle:50", image=True),
                               FullyObservable])
    try:
        obs, _ = vec.reset(seed=[5, 9])
        steps = [obs]
        for t in range(8):
            obs, *_ = vec.step(np.full(2, t % 5))
            steps.append(obs)
    finally:
        vec.close()
    for i, seed in enumerate([5, 9]):
        single = _play(_wrapped(layout="oneHunt"), seed, steps=8)  # up to the game's end
        _assert_same_observations(single, [{k: v[i] for k, v in o.items()}
                                           for o in steps[:len(single)]])


def test_the_native_vector_mode_takes_the_vector_wrapper_not_single_wrappers():
    with pytest.raises(gym.error.Error, match="wrappers"):
        gym.make_vec("ghostbusters/Hunt-v0", num_envs=2, vectorization_mode="vector_entry_point",
                     wrappers=[BeliefObservation])
    native = VectorBeliefObservation(gym.make_vec(
        "ghostbusters/Hunt-v0", num_envs=2, vectorization_mode="vector_entry_point"))
    obs, _ = native.reset(seed=[5, 9])
    for i, seed in enumerate([5, 9]):
        single, _ = BeliefObservation(gym.make("ghostbusters/Hunt-v0")).reset(seed=seed)
        np.testing.assert_array_equal(obs["beliefs"][i], single["beliefs"])


class BeliefTape(Listener):
    def __init__(self):
        self.moves, self.beliefs = [], []

    def on_turn(self, event):
        self.moves.append(event.move)
        self.beliefs.append(np.array(event.beliefs))


@pytest.mark.parametrize("inference", ["exact", "particle:200"])
def test_belief_observation_is_the_hunters_belief(inference):
    tape = BeliefTape()
    play_game(World.from_spec(), Hunter(make_inference(inference), make_agent("greedy")), seed=4,
              listeners=[tape])
    env = BeliefObservation(gym.make("ghostbusters/Hunt-v0"), inference=inference)
    obs, _ = env.reset(seed=4)
    for move, beliefs in zip(tape.moves, tape.beliefs):
        if move is not None:
            obs, *_ = env.step(move)
        np.testing.assert_array_equal(obs["beliefs"], beliefs)
    assert obs["beliefs"].sum() == 0  # greedy won: every ghost captured, every row zero


def test_belief_image_puts_each_cell_on_its_square():
    board = load_layout("smallHunt")
    beliefs = np.zeros((1, board.n))
    beliefs[0, board.pacman_start] = 1.0
    image = belief_image(board, beliefs)
    x, y = board.cell(board.pacman_start)
    assert image.shape == (1, board.height, board.width)
    assert image[0, board.height - 1 - y, x] == 1.0 and image.sum() == 1.0


def test_fully_observable_shows_the_true_ghosts():
    env = FullyObservable(HuntEnv())
    obs, _ = env.reset(seed=0)
    board = env.unwrapped.board
    assert [tuple(g) for g in obs["ghosts"]] == [board.cell(c) for c in board.ghost_starts]
    env.unwrapped.game.ghosts[1] = -1
    assert tuple(env.observation(obs)["ghosts"][1]) == (board.width, board.height)


@pytest.mark.parametrize("kwargs", [
    {"max_moves": 40},
    {"layout": "oneHunt", "ghosts": "random"},
    {"ghosts": "clockwise;random;gosouth;clockwise", "sensor": "colour", "max_moves": 50},
])
@pytest.mark.parametrize("compiled", [True, False])
def test_vector_beliefs_equal_the_single_envs_exact_beliefs(monkeypatch, kwargs, compiled):
    from ghostbusters import kernels

    if compiled and not kernels.ENABLED:
        pytest.skip("numba is not installed")
    monkeypatch.setattr(kernels, "ENABLED", compiled)
    native = VectorBeliefObservation(gym.make_vec(
        "ghostbusters/Hunt-v0", num_envs=5, vectorization_mode="vector_entry_point", **kwargs))
    sync = gym.make_vec("ghostbusters/Hunt-v0", num_envs=5, vectorization_mode="sync",
                        wrappers=[BeliefObservation], **kwargs)
    obs_n, _ = native.reset(seed=3)
    obs_s, _ = sync.reset(seed=3)
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(150):
        np.testing.assert_array_equal(obs_n["beliefs"], obs_s["beliefs"])
        actions = rng.integers(5, size=5)
        obs_n, _, term, trunc, _ = native.step(actions)
        obs_s, *_ = sync.step(actions)
        ended += int(term.sum() + trunc.sum())
    assert ended >= 5
    assert native.observation_space.contains(obs_n)


def test_vector_belief_images():
    env = VectorBeliefObservation(gym.make_vec(
        "ghostbusters/Hunt-v0", num_envs=3, vectorization_mode="vector_entry_point"), image=True)
    obs, _ = env.reset(seed=0)
    board = env.unwrapped.board
    assert obs["beliefs"].shape == (3, 4, board.height, board.width)
    np.testing.assert_allclose(obs["beliefs"].sum(axis=(2, 3)), 1.0, rtol=1e-12)
    assert env.observation_space.contains(obs)


def test_batched_exact_resets_impossible_evidence_like_exact(monkeypatch):
    """A reading no cell can give resets the row to uniform off Pacman's cell, counted in its
    game, on both the compiled and the numpy path."""
    from ghostbusters import kernels
    from ghostbusters.evidence import HuntTurns
    from ghostbusters.inference.exact import ExactFilter

    results = []
    for compiled in ([True, False] if kernels.ENABLED else [False]):
        monkeypatch.setattr(kernels, "ENABLED", compiled)
        env = gym.make_vec("ghostbusters/Hunt-v0", num_envs=3,
                           vectorization_mode="vector_entry_point").unwrapped
        env.reset(seed=0)
        f = ExactFilter(env.world, 3)
        assert f.compiled == compiled
        readings = env.readings.copy()
        nobody = np.zeros(readings.shape, dtype=bool)
        f.update_hunt(HuntTurns(env.board, env.sensor, env.pacman, readings, nobody,
                                np.zeros(3, dtype=np.int64)), np.ones(3, dtype=bool))
        readings[1, 2] = env.captured_code - 1  # the largest reading: too far for smallHunt
        f.update_hunt(HuntTurns(env.board, env.sensor, env.pacman, readings, nobody,
                                np.ones(3, dtype=np.int64)), np.zeros(3, dtype=bool))
        results.append((f.beliefs.copy(), f.resets.copy()))
    for beliefs, resets in results:
        # The elapse is fine; the impossible reading resets the row, in game 1 only.
        assert resets.tolist() == [0, 1, 0]
        row = beliefs[1, 2]
        assert row[env.pacman[1]] == 0 and np.allclose(row[row > 0], 1 / (env.board.n - 1))
    if len(results) == 2:
        np.testing.assert_array_equal(results[0][0], results[1][0])


def test_wrappers_refuse_other_envs():
    with pytest.raises(GhostbustersError, match="wraps"):
        BeliefObservation(gym.make("CartPole-v1"))
    with pytest.raises(GhostbustersError, match="native"):
        VectorBeliefObservation(gym.make_vec("CartPole-v1", num_envs=2))
    with pytest.raises(GhostbustersError, match="inference"):
        BeliefObservation(HuntEnv(), inference="nonsense")


# -- Bust-v0 --------------------------------------------------------------------------------

from ghostbusters.envs.bust import BustEnv  # noqa: E402
from ghostbusters.game.bust import BustGame  # noqa: E402


def test_check_env_passes_for_bust():
    check_env(gym.make("ghostbusters/Bust-v0").unwrapped, skip_render_check=False)
    check_env(BustEnv(layout="ring", num_ghosts=2, inference="particle:100"))


def test_bust_env_plays_the_bust_game_of_the_same_seed():
    board = load_layout("room")
    env = BustEnv()
    n = board.n
    obs, _ = env.reset(seed=5)
    world = World.from_spec(layout="room", sensor="colour", num_ghosts=1)
    game = BustGame(world, make_inference("exact"), seed=5)
    rng = np.random.default_rng(1)
    for _ in range(60):
        cell = int(rng.integers(n))
        kind = rng.choice(["probe", "probe", "wait", "bust"])
        before = game.score
        if kind == "probe":
            readings = game.probe(cell)
            obs, reward, terminated, truncated, info = env.step(1 + cell)
            assert obs["readings"].tolist() == [4 if r is None else r for r in readings]
            assert tuple(obs["probe"]) == board.cell(cell)
        elif kind == "wait":
            game.wait()
            obs, reward, terminated, truncated, info = env.step(0)
            assert obs["readings"].tolist() == [4]
        else:
            game.bust(cell)
            obs, reward, terminated, truncated, info = env.step(1 + n + cell)
        assert reward == game.score - before and info["score"] == game.score
        np.testing.assert_array_equal(env.game.ghosts, game.ghosts)
        assert terminated == game.won
        if terminated:
            break


def test_bust_rewards_and_end():
    env = BustEnv(ghosts="stationary")
    env.reset(seed=0)
    n = env.board.n
    ghost = int(env.game.ghosts[0])
    _, reward, terminated, *_ = env.step(1 + ghost)  # probe: a point
    assert reward == -1 and not terminated
    _, reward, terminated, *_ = env.step(1 + n + (ghost + 1) % n)  # a miss
    assert reward == -10 and not terminated
    obs, reward, terminated, *_ = env.step(1 + n + ghost)
    assert reward == 0 and terminated and obs["busted"].tolist() == [1]
    with pytest.raises(gym.error.ResetNeeded):
        env.step(0)
    env.reset(seed=0)
    with pytest.raises(GhostbustersError, match="not 0.."):
        env.step(10**6)


def test_bust_renders():
    env = BustEnv(render_mode="rgb_array", cell_size=12)
    env.reset(seed=0)
    env.step(1)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape[1] == env.board.width * 12
    env = BustEnv(render_mode="ansi")
    env.reset(seed=0)
    assert "score 0" in env.render()


def test_without_gymnasium_the_error_names_the_extra(monkeypatch):
    import sys

    from ghostbusters.envs.hunt import load_gymnasium

    monkeypatch.setitem(sys.modules, "gymnasium", None)  # import gymnasium now fails
    with pytest.raises(GhostbustersError, match=r"pip install 'ghostbusters\[gym\]'"):
        load_gymnasium()
