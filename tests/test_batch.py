"""The batched core: many games per call give each game's own result, whatever the batch."""

from dataclasses import replace

import numpy as np
import pytest

from ghostbusters import kernels
from ghostbusters.evidence import HuntTurns
from ghostbusters.game.agents import GreedyAgent, make_agent
from ghostbusters.game.batch import play_games
from ghostbusters.game.draws import GameUniforms, UniformBuffer
from ghostbusters.game.loop import Hunter, play_game
from ghostbusters.game.rules import Hunts, world_stream
from ghostbusters.inference.exact import ExactFilter
from ghostbusters.inference.spec import make_inference
from ghostbusters.world import World


def one_by_one(world, inference, agent, seeds):
    return [play_game(world, Hunter(make_inference(inference), make_agent(agent, allow_truth=True)),
                      seed=s) for s in seeds]


def batched(world, inference, agent, seeds, batch):
    return list(play_games(world, lambda: make_inference(inference),
                           lambda: make_agent(agent, allow_truth=True), seeds, batch=batch))


def same(a, b):
    # seconds is wall-clock time (compare=False): everything else must be equal
    assert [replace(r, seconds=0.0) for r in a] == [replace(r, seconds=0.0) for r in b]


@pytest.mark.parametrize("compiled", [False, True])
@pytest.mark.parametrize("layout, ghosts, inference, agent", [
    ("bigHunt", "clockwise", "exact", "greedy"),
    ("smallHunt", "clockwise;random;gosouth;clockwise", "exact", "greedy"),
    ("smallHunt", "dispersing", "exact", "random"),
    ("smallHunt", "clockwise", "particle:200", "greedy"),
    ("smallHunt", "clockwise", "joint:300", "lookahead"),
    ("smallHunt", "random", "exact", "clairvoyant"),
])
def test_a_batch_plays_each_game_as_play_game_does(monkeypatch, compiled, layout, ghosts,
                                                    inference, agent):
    if compiled and not kernels.ENABLED:
        pytest.skip("numba is not installed")
    monkeypatch.setattr(kernels, "ENABLED", compiled)
    world = World.from_spec(layout=layout, ghosts=ghosts, max_moves=60)
    seeds = list(range(7, 15))
    expected = one_by_one(world, inference, agent, seeds)
    for batch in (1, 3, 64):  # 3: slots take new games as theirs end
        same(batched(world, inference, agent, seeds, batch), expected)


def test_one_move_games_are_reported_in_the_order_of_their_seeds():
    world = World.from_spec(layout="smallHunt", max_moves=1)
    results = batched(world, "exact", "greedy", [5, 3, 9], batch=2)
    assert [(r.seed, r.moves, r.score) for r in results] == [(5, 1, -1), (3, 1, -1), (9, 1, -1)]
    same(results, one_by_one(world, "exact", "greedy", [5, 3, 9]))


def test_no_seeds_play_no_games():
    world = World.from_spec(layout="smallHunt")
    assert batched(world, "exact", "greedy", [], batch=8) == []


@pytest.mark.parametrize("compiled", [False, True])
@pytest.mark.parametrize("layout", ["bigHunt", "open:40x30:4"])
def test_the_greedy_batch_is_greedy_game_by_game(monkeypatch, compiled, layout):
    """act_batch on random beliefs (some ghosts captured, some targets unreachable, ties)
    gives each game act's move, on the numpy and the compiled back end."""
    if compiled and not kernels.ENABLED:
        pytest.skip("numba is not installed")
    monkeypatch.setattr(kernels, "ENABLED", compiled)
    world = World.from_spec(layout=layout)
    board = world.board
    rng = np.random.default_rng(3)
    agent = GreedyAgent()
    agent.reset(world, rng)
    b, g = 200, world.num_ghosts
    beliefs = rng.random((b, g, board.n)) ** 8
    beliefs[rng.random((b, g)) < 0.3] = 0.0  # captured ghosts
    beliefs[:20] = np.round(beliefs[:20], 1)  # ties between cells
    pacman = rng.integers(board.n, size=b)
    moves = agent.act_batch(pacman, beliefs)
    for k in range(b):
        ev = HuntTurns(board, world.sensor, pacman[k:k + 1], np.zeros((1, g), dtype=np.int64),
                       ~beliefs[k:k + 1].any(axis=-1), np.ones(1, dtype=np.int64)).game(0)
        assert moves[k] == agent.act(ev, beliefs[k])


@pytest.mark.parametrize("compiled", [False, True])
@pytest.mark.parametrize("ghosts", ["clockwise", "clockwise;random;dispersing;clockwise"])
def test_the_batch_draws_are_the_models_draws(monkeypatch, compiled, ghosts):
    """A batch's back ends (the models' cumulative tables searched for every game at once,
    and the compiled turn) give the games the same ghosts and readings as the models' own
    draws, game by game."""
    if compiled and not kernels.ENABLED:
        pytest.skip("numba is not installed")
    monkeypatch.setattr(kernels, "ENABLED", compiled)
    world = World.from_spec(layout="bigHunt", ghosts=ghosts, max_moves=200)
    g = world.num_ghosts
    seeds = list(range(12))
    reference = Hunts(world, len(seeds), GameUniforms(len(seeds)))
    reference.start(np.arange(len(seeds)), [world_stream(s) for s in seeds])
    fast = Hunts(world, len(seeds), UniformBuffer(len(seeds), 2 * g, 8 * g))
    fast.start(np.arange(len(seeds)), [world_stream(s) for s in seeds])
    rng = np.random.default_rng(0)
    for _ in range(150):
        moves = rng.integers(5, size=len(seeds))
        reference.step(moves)
        fast.step(moves)
        for name in ("pacman", "ghosts", "readings", "score", "turn", "caught_by_pacman",
                     "caught_by_ghosts"):
            np.testing.assert_array_equal(getattr(fast, name), getattr(reference, name), name)


def test_observing_some_games_is_observing_them_in_the_whole_batch():
    world = World.from_spec(layout="smallHunt", ghosts="clockwise")
    b = 6
    hunts = Hunts(world, b)
    hunts.start(np.arange(b), [world_stream(s) for s in range(b)])
    turns = HuntTurns(world.board, world.sensor, hunts.pacman, hunts.readings,
                      hunts.ghosts < 0, hunts.turn)
    whole, part = ExactFilter(world, b, compiled=False), ExactFilter(world, b, compiled=False)
    whole.observe(turns.likelihoods(), turns.captured, turns.reset_rows)
    rows = np.array([4, 1])
    part.observe(turns.likelihoods(rows), turns.captured[rows],
                 lambda games: turns.reset_rows(rows[games]), rows)
    np.testing.assert_array_equal(part.beliefs[rows], whole.beliefs[rows])
    others = np.setdiff1d(np.arange(b), rows)
    assert (part.beliefs[others] == 1.0 / world.board.n).all()


@pytest.mark.parametrize("ghosts", range(1, 10))
def test_won_is_every_ghost_captured_for_any_number_of_ghosts(ghosts):
    """A row of flags read as one integer (1, 2, 4 or 8 ghosts) or column by column (others, or
    a batch not laid out by rows): every game's answer is that all its ghosts are captured."""
    rng = np.random.default_rng(ghosts)
    hunts = Hunts(World.from_spec(f"open:8x8:{ghosts}", "random", "sonar"), 300,
                  UniformBuffer(300, 8, 64))
    cells = np.where(rng.random((300, ghosts)) < 0.7, -1, rng.integers(0, 20, (300, ghosts)))
    cells[:3] = -1
    for layout in (cells, np.asfortranarray(cells)):
        hunts.ghosts = layout
        expected = (layout < 0).all(axis=1)
        assert expected[:3].all() and not expected.all()
        assert hunts.won.tolist() == expected.tolist()
