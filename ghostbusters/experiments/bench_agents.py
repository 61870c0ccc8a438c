"""Benchmarks of the planning agents: time per move, and the pursuit table they plan with.

- ``planner`` / ``clairvoyant`` move on bigHunt with 4 clockwise ghosts: the mean time of the
  agent's ``act`` over seeded games (exact beliefs), the issue's budget being 20 ms.
- The same agents moving a batch of games at once (as ``compare --agents`` plays them): the
  time to move the batch each turn, over its games.
- The pursuit table of bigHunt (value iteration, once per board and ghost model).

Registered with :mod:`ghostbusters.experiments.bench`.
"""

from __future__ import annotations

import time
from functools import partial

from ghostbusters.board import load_layout
from ghostbusters.experiments.agent_compare import AgentClock, TimedAgent
from ghostbusters.experiments.bench import benchmark
from ghostbusters.game.agents import make_agent
from ghostbusters.game.batch import play_games
from ghostbusters.game.loop import Hunter, play_game
from ghostbusters.game.pursuit import solve
from ghostbusters.inference.exact import ExactInference
from ghostbusters.models.ghosts import make_ghost_model
from ghostbusters.world import World


def ms_per_move(spec: str, layout: str, games: int) -> float:
    """Mean milliseconds per ``act`` of agent ``spec`` over ``games`` seeded games."""
    world = World.from_spec(layout, "clockwise")
    seconds, moves = 0.0, 0
    for seed in range(games + 1):
        agent = TimedAgent(make_agent(spec, allow_truth=True))
        play_game(world, Hunter(ExactInference(), agent), seed=seed)
        if seed:  # game 0 warms the caches (the pursuit table is built once per board)
            seconds, moves = seconds + agent.seconds, moves + agent.moves
    return seconds / max(moves, 1) * 1e3


def batch_ms_per_move(spec: str, layout: str, games: int) -> float:
    """Mean milliseconds per move of agent ``spec`` moving ``games`` seeded games at once (the
    batch's time each turn shared among its games), after a warm-up game."""
    world = World.from_spec(layout, "clockwise")
    make = partial(make_agent, spec, allow_truth=True)
    list(play_games(world, ExactInference, make, [games]))  # builds the tables, once per board
    clock = AgentClock(games)
    results = list(play_games(world, ExactInference, make, range(games), games, clock))
    return sum(clock.seconds.values()) / max(sum(r.moves for r in results), 1) * 1e3


@benchmark("planner move, bigHunt, 4 clockwise ghosts", "ms", 20)
def _bench_planner(quick: bool) -> float:
    return ms_per_move("planner", "bigHunt", 3 if quick else 20)


@benchmark("clairvoyant move, bigHunt, 4 clockwise ghosts", "ms", None)
def _bench_clairvoyant(quick: bool) -> float:
    return ms_per_move("clairvoyant", "bigHunt", 3 if quick else 20)


@benchmark("pursuit table, bigHunt, clockwise (once per board)", "ms", None)
def _bench_pursuit(quick: bool) -> float:
    board, model = load_layout("bigHunt"), make_ghost_model("clockwise")
    start = time.perf_counter()
    solve(board, model)
    return (time.perf_counter() - start) * 1e3


@benchmark("planner move in a batch of 64 games, bigHunt, 4 clockwise ghosts", "ms", None)
def _bench_planner_batch(quick: bool) -> float:
    return batch_ms_per_move("planner", "bigHunt", 8 if quick else 64)


@benchmark("clairvoyant move in a batch of 64 games, bigHunt, 4 clockwise ghosts", "ms", None)
def _bench_clairvoyant_batch(quick: bool) -> float:
    return batch_ms_per_move("clairvoyant", "bigHunt", 8 if quick else 64)
