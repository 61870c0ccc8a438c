"""The planners on a batch: every game's result and moves, byte for byte, are the ones it gets
played alone, whatever the batch (1, 7, or one game at a time through ``play_game``), on the
numpy and the compiled back ends; the batched tour against the one-game tour it replaced;
the clairvoyant's table of point predictions; which agents act on batches."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest

from ghostbusters import kernels
from ghostbusters.game import planners
from ghostbusters.game.agents import GreedyAgent, acts_on_batches, make_agent
from ghostbusters.game.batch import BatchListener, play_games
from ghostbusters.game.loop import Hunter, Listener, play_game
from ghostbusters.game.planners import (
    ORDERS_LIMIT,
    PlannerAgent,
    point_predictions,
    predict,
    tour_costs,
)
from ghostbusters.game.rules import Hunts
from ghostbusters.inference.spec import make_inference
from ghostbusters.world import World

EVERY = ("planner", "lookahead", "clairvoyant", "planner:tour=1", "clairvoyant:tour=0")
SETUPS = {  # name: world, inference, agents
    # three ghost models (three groups of rows), tours over four ghosts
    "mixed": (dict(layout="smallHunt", ghosts="clockwise;random;gosouth;clockwise",
                   max_moves=50), "exact", EVERY),
    # six ghosts: tours past ORDERS_LIMIT go on by the nearest next ghost
    "six": (dict(layout="open:12x10:6", ghosts="random", num_ghosts=6, max_moves=40), "exact",
            ("clairvoyant", "planner:tour=1")),
    # one inference module per game under a batched agent
    "particle": (dict(layout="smallHunt", ghosts="dispersing", max_moves=30), "particle:100",
                 ("planner", "clairvoyant")),
    # 1,600 cells: no pursuit table, the look-ahead costs
    "big": (dict(layout="open:40x40:2", ghosts="random", max_moves=20), "exact",
            ("planner", "lookahead", "clairvoyant")),
}
SEEDS = list(range(40, 45))


class Moves(Listener):
    def __init__(self):
        self.moves = []

    def on_turn(self, event):
        if event.move is not None:
            self.moves.append(event.move)


def alone(world, inference, spec):
    """(result, moves) of each seed played by itself."""
    out = []
    for seed in SEEDS:
        tape = Moves()
        result = play_game(world, Hunter(make_inference(inference),
                                         make_agent(spec, allow_truth=True)),
                           seed=seed, listeners=[tape])
        out.append((replace(result, seconds=0.0), np.array(tape.moves, dtype=np.int64).tobytes()))
    return out


class BatchMoves(BatchListener):
    """Each game's moves, from the moves the batch hands to ``Hunts.step``."""

    def __init__(self):
        self.slots, self.games, self.last = {}, {}, None

    def begin(self, rows, games, hunts, turns, beliefs):
        for b in rows.tolist():
            self.slots[b] = []

    def turn(self, rows, hunts, turns, beliefs):
        for b in rows.tolist():
            self.slots[b].append(int(self.last[b]))

    def end(self, b, k):
        self.games[k] = np.array(self.slots.pop(b), dtype=np.int64).tobytes()


def batched(monkeypatch, world, inference, spec, batch):
    tape = BatchMoves()
    step = Hunts.step

    def recording(self, moves, *args, **kwargs):
        tape.last = np.array(moves, copy=True)
        return step(self, moves, *args, **kwargs)

    with monkeypatch.context() as patch:
        patch.setattr(Hunts, "step", recording)
        results = list(play_games(world, lambda: make_inference(inference),
                                  lambda: make_agent(spec, allow_truth=True), SEEDS, batch, tape))
    return [(replace(r, seconds=0.0), tape.games[k]) for k, r in enumerate(results)]


@pytest.mark.parametrize("name, compiled", [(name, False) for name in sorted(SETUPS)]
                         + [("mixed", True), ("big", True)])
def test_a_batch_plays_each_game_move_for_move_as_alone(monkeypatch, compiled, name):
    if compiled and not kernels.ENABLED:
        pytest.skip("numba is not installed")
    monkeypatch.setattr(kernels, "ENABLED", compiled)
    monkeypatch.setattr(kernels, "MIN_SIZE", 0 if compiled else kernels.MIN_SIZE)  # every step
    spec, inference, agents = SETUPS[name]
    world = World.from_spec(**spec)
    for agent in agents:
        assert acts_on_batches(make_agent(agent, allow_truth=True)), agent
        expected = alone(world, inference, agent)
        assert sum(len(m) for _, m in expected) >= 8 * 5 * len(SEEDS), agent  # games, not stops
        for batch in (1, 7):  # 7: slots take new games as theirs end
            assert batched(monkeypatch, world, inference, agent, batch) == expected, (agent, batch)
        # without a listener (the run command's path): the same results
        quiet = list(play_games(world, lambda: make_inference(inference),
                                lambda a=agent: make_agent(a, allow_truth=True), SEEDS, 7))
        assert [replace(r, seconds=0.0) for r in quiet] == [r for r, _ in expected], agent


def one_game_tour(first, living, predicted, values):
    """The tour as it was written for one game (Python floats, leg by leg): the oracle."""
    alive = [int(g) for g in np.flatnonzero(living)]
    last = predicted.shape[0] - 1
    best = np.full(first.shape[0], np.inf)

    def leg(g, t, frm):
        return float(predicted[min(int(round(t)), last), g] @ values[g][frm])

    def where(g, t):
        return int(np.argmax(predicted[min(int(round(t)), last), g]))

    orders = itertools.permutations(alive) if len(alive) <= ORDERS_LIMIT else ([g] for g in alive)
    for order in orders:
        total, caught = float(first[order[0]]), order[0]
        rest = [g for g in alive if g not in order]
        for g in order[1:]:
            here = where(caught, total)
            total += leg(g, total, here)
            caught = g
        while rest:
            here = where(caught, total)
            costs = [leg(g, total, here) for g in rest]
            pick = int(np.argmin(costs))
            total += costs[pick]
            caught = rest.pop(pick)
        best[order[0]] = min(best[order[0]], total)
    return best


@pytest.mark.parametrize("ghosts", [3, 4, 6])
def test_the_batched_tour_is_each_games_tour(ghosts):
    """Random beliefs, two value tables, ties between legs (rounded values) and totals on a
    half move (rounding half to even), games with 1..G ghosts left: bit for bit."""
    rng = np.random.default_rng(ghosts)
    games, n, horizon = 60, 30, 12
    predicted = rng.random((horizon + 1, games, ghosts, n)) ** 4
    predicted[:, :10] = np.round(predicted[:, :10], 1)  # equal cells, equal legs
    tables = [np.round(rng.random((n, n)) * 6, 1) for _ in range(2)]
    values = [tables[g % 2] for g in range(ghosts)]
    living = rng.random((games, ghosts)) < 0.7
    living[np.arange(games), rng.integers(ghosts, size=games)] = True
    first = np.round(rng.random((games, ghosts)) * 8, 1) + 0.5 * (rng.random((games, ghosts)) < 0.3)
    got = tour_costs(first, living, predicted, values)
    for b in range(games):
        expected = one_game_tour(first[b], living[b], predicted[:, b], values)
        assert got[b].tobytes() == expected.tobytes(), b
    assert len({int(c) for c in living.sum(axis=1)}) > 1


class Rewritten(GreedyAgent):
    """A plug-in that rewrites the one-game move alone: the parent's batch move is not its."""

    name = "rewritten"

    def act(self, evidence, beliefs):
        return 0


class Careful(PlannerAgent):
    name = "careful"  # inherits both: acts on batches


class Stubborn(PlannerAgent):
    """A plug-in planner that rewrites ``plan`` alone: its batch is not the parent's."""

    name = "stubborn"

    def plan(self, pacman, beliefs):
        return 0


def test_which_agents_act_on_batches():
    assert acts_on_batches(GreedyAgent()) and acts_on_batches(Careful())
    assert not acts_on_batches(Rewritten()) and not acts_on_batches(Stubborn())
    assert not acts_on_batches(make_agent("random"))
    for spec in ("planner", "lookahead", "clairvoyant"):
        assert acts_on_batches(make_agent(spec, allow_truth=True))


def test_a_planner_that_rewrites_plan_plays_its_own_moves_in_a_batch():
    world = World.from_spec("smallHunt", "clockwise", "sonar", num_ghosts=1, max_moves=20)
    alone = [play_game(world, Hunter(make_inference("exact"), Stubborn()), seed=s).score
             for s in range(3)]
    batch = [r.score for r in play_games(world, lambda: make_inference("exact"), Stubborn,
                                         range(3))]
    assert batch == alone == [-20, -20, -20]  # it never moves


def test_the_table_of_point_predictions_is_predict_of_each_point(monkeypatch):
    """The clairvoyant's tours read a ghost's predictions from a table built once: row ``x``
    is predict's push of a point mass on ``x``, bit for bit, and a board whose table would
    be too big plays the same moves by pushing the points each turn."""
    world = World.from_spec(layout="smallHunt", ghosts="clockwise;random", num_ghosts=2)
    board, (clockwise, random) = world.board, world.ghost_models
    table = point_predictions(board, random, 9)
    assert table.shape == (10, board.n, board.n)
    point = np.zeros((1, 3, board.n))
    cells = [0, 17, board.n - 1]
    point[0, [0, 1, 2], cells] = 1.0
    pushed = predict([(random.table(board), np.array([0]))], point, 9)  # (10, 1, 3, n)
    assert pushed[:, 0].tobytes() == table[:, cells].tobytes()
    expected = alone(world, "exact", "clairvoyant")
    monkeypatch.setattr(planners, "POINT_TABLE_BYTES", 0)
    assert point_predictions(board, clockwise, 48) is None
    assert alone(world, "exact", "clairvoyant") == expected


def test_numpy_sums_a_middle_axis_in_order_as_one_games_rows():
    """The planner's tie-break sums a batch's (B, G, 5) costs over ghosts with ``sum(axis=1)``:
    bit for bit the one-game ``first[living].sum(axis=0)`` (rows added in order, a captured
    ghost's 0 exact), on many sizes and magnitudes."""
    rng = np.random.default_rng(5)
    for _ in range(500):
        b, g = int(rng.integers(1, 300)), int(rng.integers(1, 13))
        first = rng.random((b, g, 5)) * 10.0 ** rng.integers(-3, 7, (b, g, 1))
        living = rng.random((b, g)) < 0.7
        summed = np.where(living[:, :, None], first, 0.0).sum(axis=1)
        for k in range(min(b, 4)):
            if living[k].any():
                assert summed[k].tobytes() == first[k][living[k]].sum(axis=0).tobytes()
