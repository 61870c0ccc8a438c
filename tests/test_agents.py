"""Agents: the pursuit table against brute force, legality and determinism of every agent, the
clairvoyant's separate truth channel (and the grader refusing it), specs, and small seeded
versions of the planner's targets."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ghostbusters.board import load_layout, parse_layout
from ghostbusters.errors import GhostbustersError
from ghostbusters.game.agents import AGENTS, Agent, make_agent
from ghostbusters.game.clairvoyant import ClairvoyantAgent
from ghostbusters.game.loop import GameSession, Hunter, Listener, play_game
from ghostbusters.game.planners import PlannerAgent, information_gain, reading_entropy
from ghostbusters.game.pursuit import UNREACHABLE, solve
from ghostbusters.inference.spec import make_inference
from ghostbusters.models.ghosts import make_ghost_model
from ghostbusters.models.sensors import Sonar
from ghostbusters.world import World

TWO_ROOMS = "%%%%%%%%\n%P G%G %\n%   %  %\n%%%%%%%%\n"


def _world(board, ghosts="clockwise", max_moves=500):
    return World.from_spec(board, ghosts, "sonar", max_moves=max_moves)


class Moves(Listener):
    """Every turn's Pacman cell and move."""

    def __init__(self):
        self.turns = []

    def on_turn(self, event):
        self.turns.append((event.evidence.pacman, event.move, tuple(event.ghosts.tolist())))


def _play(board, spec, seed, ghosts="clockwise", max_moves=500, inference="exact"):
    tape = Moves()
    hunter = Hunter(make_inference(inference), make_agent(spec, allow_truth=True))
    result = play_game(_world(board, ghosts, max_moves), hunter, seed=seed, listeners=[tape])
    return result, tape.turns


# -- the pursuit table ---------------------------------------------------------------------

def test_pursuit_of_a_stationary_ghost_is_the_maze_distance():
    board = load_layout("maze")
    table = solve(board, make_ghost_model("stationary"))
    maze = board.maze_rows(np.arange(board.n)).astype(float)
    assert table.converged
    np.testing.assert_allclose(table.value, maze, atol=1e-9)


def _brute_force_values(board, model, sweeps=120):
    """V[p, x] by Python loops over states and moves, from the model's cell_probs directly."""
    probs = model.cell_probs(board)
    n = board.n
    value = np.zeros((n, n))
    for _ in range(sweeps):
        new = np.zeros((n, n))
        for p in range(n):
            for x in range(n):
                if p == x:
                    continue
                best = np.inf
                for q in board.neighbours[p]:
                    if q < 0:
                        continue
                    if q == x:
                        cost = 0.0  # caught by Pacman's move
                    else:
                        cost = 0.0
                        for k, y in enumerate(board.neighbours[x]):
                            if probs[x, k] > 0 and y != q:  # y == q: the ghost walks into him
                                cost += probs[x, k] * value[q, y if y >= 0 else x]
                    best = min(best, cost)
                new[p, x] = 1.0 + best
        value = new
    return value


@pytest.mark.parametrize("spec", ["random", "clockwise:p=0.7"])
def test_pursuit_table_matches_brute_force(spec):
    board = parse_layout("%%%%%%\n%P   %\n% %% %\n%   G%\n%%%%%%\n")
    model = make_ghost_model(spec)
    table = solve(board, model)
    np.testing.assert_allclose(table.value, _brute_force_values(board, model), atol=1e-5)


def test_pursuit_across_regions_is_unreachable():
    board = parse_layout(TWO_ROOMS)
    table = solve(board, make_ghost_model("random"))
    other = board.region != board.region[board.pacman_start]
    assert other.any()
    assert (table.value[board.pacman_start, other] == UNREACHABLE).all()
    assert (table.value[board.pacman_start, ~other] < 100).all()


def test_information_gain_is_the_mutual_information():
    board = load_layout("smallHunt")
    table = Sonar().table(board)
    rng = np.random.default_rng(3)
    beliefs = rng.random((2, board.n)) ** 4
    beliefs /= beliefs.sum(axis=1, keepdims=True)
    cells = np.array([board.pacman_start, 10, 20, 30, 40])
    gain = information_gain(board, table, reading_entropy(table), cells, beliefs)
    for g in range(2):
        for m, c in enumerate(cells):
            like = table[board.manhattan(int(c))]  # (n, R)
            joint = beliefs[g][:, None] * like
            marginal = joint.sum(axis=0)
            ok = joint > 0
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = like / marginal[None, :]
            mi = (joint[ok] * np.log(ratio[ok])).sum()
            assert gain[g, m] == pytest.approx(mi, abs=1e-12)
    assert (gain >= -1e-12).all()


# -- every agent: legal moves, the same game from the same seed ---------------------------

@pytest.mark.parametrize("spec", AGENTS.names(False) + ["planner:tour=1", "lookahead:horizon=4",
                                                  "clairvoyant:tour=0"])
@pytest.mark.parametrize("layout,ghosts,seed", [("smallHunt", "clockwise", 3),
                                                ("maze", "random", 8),
                                                ("two-rooms", "random", 1)])
def test_agents_move_legally_and_deterministically(spec, layout, ghosts, seed):
    board = parse_layout(TWO_ROOMS) if layout == "two-rooms" else load_layout(layout)
    first, turns = _play(board, spec, seed, ghosts, max_moves=120)
    again, turns_again = _play(board, spec, seed, ghosts, max_moves=120)
    assert (first, turns) == (again, turns_again)
    for (here, _, _), (there, move, _) in zip(turns, turns[1:]):
        assert board.neighbours[here, move] == there >= 0  # a legal move, and where it led
    assert len(turns) == first.moves + 1


def test_planners_hunt_on_boards_too_big_for_the_pursuit_table():
    board = load_layout("open:40x40:2")  # 1,600 cells: the look-ahead fallback (no table)
    for spec in ("planner", "clairvoyant"):
        result, turns = _play(board, spec, seed=1, ghosts="random", max_moves=150)
        assert result.captured >= 1, spec
        assert all(board.neighbours[a[0], b[1]] == b[0] for a, b in zip(turns, turns[1:]))


# -- the clairvoyant's truth channel ------------------------------------------------------

def test_make_agent_refuses_the_clairvoyant_unless_asked():
    with pytest.raises(GhostbustersError, match="sees the true ghost cells"):
        make_agent("clairvoyant")
    assert isinstance(make_agent("clairvoyant", allow_truth=True), ClairvoyantAgent)
    assert [n for n in AGENTS.names(False) if AGENTS.get(n).sees_truth] == ["clairvoyant"]


def test_the_clairvoyant_never_acts_without_the_truth():
    world = _world(load_layout("smallHunt"))
    agent = make_agent("clairvoyant", allow_truth=True)
    session = GameSession(world, Hunter(make_inference("exact"), agent), seed=0)
    event = session.start()
    with pytest.raises(GhostbustersError, match="true ghost cells"):
        agent.act(event.evidence, event.beliefs)
    assert 0 <= session.advance().move < 5  # the game itself tells it the truth


class TruthSpy(Agent):
    """Records what each channel receives."""

    name = "spy"
    sees_truth = True

    def __init__(self):
        self.told = []

    def act(self, evidence, beliefs):
        raise AssertionError("a sees_truth agent must be asked through act_with_truth")

    def act_with_truth(self, evidence, beliefs, ghosts):
        self.told.append((evidence, ghosts.copy()))
        return 0


def test_the_truth_goes_through_its_own_channel_and_is_the_game_truth():
    spy, tape = TruthSpy(), Moves()
    play_game(_world(load_layout("smallHunt"), max_moves=6),
              Hunter(make_inference("exact"), spy), seed=2, listeners=[tape])
    assert len(spy.told) == 6
    for (evidence, ghosts), (pacman, _, truth) in zip(spy.told, tape.turns):
        assert evidence.pacman == pacman and tuple(ghosts.tolist()) == truth
        assert not hasattr(evidence, "ghosts")  # the evidence itself carries no truth


def test_the_grader_refuses_truth_seeing_agents():
    from ghostbusters.grading.cases import load_questions
    from ghostbusters.grading.grader import build_world, record_game

    case = next(c for q in load_questions().values() for c in q.cases if c.agent == "greedy")
    board, _, world, sensor = build_world(case)
    assert record_game(case, board, world, sensor)  # the case as shipped plays
    with pytest.raises(GhostbustersError, match="sees the true ghost cells"):
        record_game(dataclasses.replace(case, agent="clairvoyant"), board, world, sensor)


# -- specs --------------------------------------------------------------------------------

def test_agent_specs():
    planner = make_agent("planner:info=2,tour=1")
    assert isinstance(planner, PlannerAgent) and planner.info == 2 and planner.tour
    assert make_agent("lookahead:horizon=4").horizon == 4
    for bad, message in [("nosuch", "unknown agent"), ("planner:bogus=1", "no parameter"),
                         ("lookahead:horizon=2.5", "whole number"),
                         ("planner:info=nan", "info: 'nan' must be a finite number"), ("planner:tour=x",
                                                             "creating planner raised TypeError"),
                         ("greedy:p=1", "no parameter"), ("planner:2", "no bare value")]:
        with pytest.raises(GhostbustersError, match=message):
            make_agent(bad)


# -- small seeded versions of the targets -------------------------------------------------

def _scores(layout, spec, seeds, ghosts="clockwise"):
    world = World.from_spec(layout, ghosts)
    return np.array([play_game(world, Hunter(make_inference("exact"),
                                             make_agent(spec, allow_truth=True)), seed=s).score
                     for s in seeds], dtype=float)


def test_planner_beats_greedy_on_small_hunt():
    """Full target: non-overlapping 95% CIs over 1,000 games. Here 50 paired games on seeds
    5,000-5,049 (outside 0-999, where the planner's ``info`` was chosen): the planner's mean
    score must beat greedy's.

    Calibrated on 2,000 other games (seeds 10,000-11,999, ``tests/calibrate.py
    small-greedy,small-planner 2000``): the per-game gain has mean +12.9, sd 22.5, skew +1.6
    (31% of games are lost to greedy). Over 50 games the normal approximation puts
    P(mean gain <= 0) at 2.3e-5, and 200,000 resampled sets of 50 never had it. (The old
    test, a 95% interval over 30 games, failed on 3.6% of resampled sets.)"""
    seeds = range(5000, 5050)
    diff = _scores("smallHunt", "planner", seeds) - _scores("smallHunt", "greedy", seeds)
    assert diff.mean() > 0


def test_planner_closes_the_gap_to_the_clairvoyant_on_big_hunt():
    """Full target: >= 50% of the greedy -> clairvoyant gap, 1,000 games, bigHunt, 4 clockwise
    ghosts. Here 12 seeds; the tolerance for the small sample is a third of the gap
    (measured: 65% on these 12 seeds).

    NOT calibrated to 1e-4: a fixed-seed check. On 500 other games (seeds 10,000-10,499,
    ``tests/calibrate.py big-greedy,big-planner,big-clairvoyant 500``) the planner closes 56%
    of the gap, but the per-game gain over greedy is small (mean +2.6, sd 7.3): 100,000
    resampled sets of 12 games close less than a third on 26% of sets (and the planner is
    below greedy on 9%). A 1e-4 rate needs about 110 games for "beats greedy" alone (about
    40 s), beyond this suite's budget."""
    seeds = range(12)
    greedy, planner, bound = (_scores("bigHunt", s, seeds).mean()
                              for s in ("greedy", "planner", "clairvoyant"))
    assert bound > greedy
    assert (planner - greedy) / (bound - greedy) >= 1 / 3
