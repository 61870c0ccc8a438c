"""``ghostbusters bench``: the project's speed figures, measured on this machine.

- :func:`benchmark` -- registers a measurement with its target; the core ones are here and
  other modules (listed in :data:`BENCH_MODULES`) register theirs on import.
- :func:`time_call` -- the median time of a call, repeated for a minimum duration.
- :func:`run_benchmarks` -- runs them all and prints a table: figure, target, met or not.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from tabulate import tabulate

from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import Evidence
from ghostbusters.game.agents import make_agent
from ghostbusters.game.loop import Hunter, play_game
from ghostbusters.inference.exact import ExactInference
from ghostbusters.world import World

#: Modules that register more benchmarks when imported.
BENCH_MODULES: list[str] = ["ghostbusters.experiments.bench_display",
                           "ghostbusters.experiments.bench_snapshot",
                           "ghostbusters.experiments.bench_smoothing",
                           "ghostbusters.experiments.bench_particles",
                           "ghostbusters.experiments.bench_envs",
                           "ghostbusters.experiments.bench_agents",
                           "ghostbusters.experiments.bench_sweep"]


@dataclass(frozen=True)
class Benchmark:
    name: str
    unit: str
    target: float | None
    higher_is_better: bool
    measure: Callable[[bool], float | tuple[float, str]]  # a value, or a value and a note


BENCHMARKS: list[Benchmark] = []


def benchmark(name: str, unit: str, target: float | None, higher_is_better: bool = False):
    """Register ``measure(quick) -> value`` as a benchmark with its target (``None``: none).

    ``measure`` may also return ``(value, note)``: the note (e.g. the figure it compares
    with) is printed beside the value.
    """

    def wrap(fn: Callable[[bool], Any]) -> Callable[[bool], Any]:
        BENCHMARKS.append(Benchmark(name, unit, target, higher_is_better, fn))
        return fn

    return wrap


def time_call(fn: Callable[[], object], min_seconds: float = 0.2, rounds: int = 5) -> float:
    """Median seconds per call of ``fn`` over ``rounds`` rounds of at least ``min_seconds / rounds``."""
    fn()  # warm caches (tables are built once per board)
    per_round = []
    budget = min_seconds / rounds
    for _ in range(rounds):
        calls, start = 0, time.perf_counter()
        while True:
            fn()
            calls += 1
            elapsed = time.perf_counter() - start
            if elapsed >= budget:
                break
        per_round.append(elapsed / calls)
    return float(np.median(per_round))


def _exact_update_us(layout: str, quick: bool) -> float:
    """Mean of the times of one elapse and one observe, one ghost (µs)."""
    world = World.from_spec(layout, "clockwise", "sonar", num_ghosts=1)
    board = world.board
    module = ExactInference()
    module.initialize(world, np.random.default_rng(0))
    obs = Evidence.hunt(board, world.sensor, 1, board.pacman_start, [5], [False])
    budget = 0.1 if quick else 0.5
    t_elapse = time_call(lambda: module.elapse(obs), budget)
    t_observe = time_call(lambda: module.observe(obs), budget)
    return (t_elapse + t_observe) / 2 * 1e6


def _games_per_second(layout: str, quick: bool) -> float:
    world = World.from_spec(layout, "random", "sonar", num_ghosts=4)
    games = 10 if quick else 60
    play_game(world, Hunter(ExactInference(), make_agent("greedy")), seed=0)
    start = time.perf_counter()
    for seed in range(games):
        play_game(world, Hunter(ExactInference(), make_agent("greedy")), seed=seed)
    return games / (time.perf_counter() - start)


@benchmark("exact update, 1 ghost, bigHunt", "µs", 20)
def _bench_exact_big_hunt(quick: bool) -> float:
    return _exact_update_us("bigHunt", quick)


@benchmark("exact update, 1 ghost, open:60x60", "µs", None)
def _bench_exact_60(quick: bool) -> float:
    return _exact_update_us("open:60x60", quick)


@benchmark("exact update, 1 ghost, open:1000x1000", "µs", 5_000)
def _bench_exact_1e6(quick: bool) -> float:
    return _exact_update_us("open:1000x1000", quick)


@benchmark("games/s, smallHunt, greedy+exact, 4 random ghosts", "games/s", 300, True)
def _bench_games_small(quick: bool) -> float:
    return _games_per_second("smallHunt", quick)


@benchmark("games/s, bigHunt, greedy+exact, 4 random ghosts", "games/s", 30, True)
def _bench_games_big(quick: bool) -> float:
    return _games_per_second("bigHunt", quick)


#: ``ghostbusters run``'s games/s on bigHunt before the batched core (issue 18), one at a time.
RUN_BEFORE_BATCHES = 130.0


@benchmark("run command, bigHunt, clockwise, greedy+exact, 2,000 games (whole process)",
           "games/s", 10 * RUN_BEFORE_BATCHES, True)
def _bench_run_command(quick: bool) -> tuple[float, str]:
    """The command as a user runs it, start-up included, in a child process (median of 3
    runs, 1 with ``--quick``; one run first, not counted, so bytecode and numba's cache are
    warm as an installed package has them)."""
    import os
    import subprocess
    import sys

    games = 500 if quick else 2000
    cmd = [sys.executable, "-m", "ghostbusters", "run", "-l", "bigHunt", "-g", "clockwise",
           "-i", "exact", "--agent", "greedy", "-n", str(games)]
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    times = []
    for k in range(2 if quick else 4):
        start = time.perf_counter()
        subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       check=True)
        if k:
            times.append(time.perf_counter() - start)
    rate = games / float(np.median(times))
    return rate, f"{rate / RUN_BEFORE_BATCHES:.1f}x the {RUN_BEFORE_BATCHES:.0f} games/s before"


def run_benchmarks(quick: bool = False, only: str | None = None) -> int:
    """Run every registered benchmark (or those whose name contains ``only``) and print them."""
    for name in BENCH_MODULES:
        importlib.import_module(name)
    chosen = [b for b in BENCHMARKS if not only or only in b.name]
    if not chosen:
        raise GhostbustersError(
            f"no benchmark name contains {only!r}; they are: " + "; ".join(b.name for b in BENCHMARKS)
        )
    rows = []
    for b in chosen:
        result = b.measure(quick)
        value, note = result if isinstance(result, tuple) else (result, "")
        if b.target is None:
            rows.append([b.name, f"{value:,.1f} {b.unit}", "-", "-", note])
        else:
            met = value >= b.target if b.higher_is_better else value <= b.target
            sign = ">=" if b.higher_is_better else "<="
            target = f"{b.target:,.0f}" if float(b.target).is_integer() else f"{b.target:,g}"
            # Quick figures are too few repetitions to judge a target by: only indicative.
            verdict = ("~yes" if met else "~no") if quick else ("yes" if met else "NO")
            rows.append([b.name, f"{value:,.1f} {b.unit}", f"{sign} {target} {b.unit}",
                         verdict, note])
        print(f"  {b.name}: {value:,.1f} {b.unit}" + (f"  ({note})" if note else ""), flush=True)
    print()
    headers = ["benchmark", "measured", "target", "met"]
    if any(row[-1] for row in rows):
        headers.append("beside")
    else:
        rows = [row[:-1] for row in rows]
    print(tabulate(rows, headers=headers))
    if quick:
        print("\n--quick: few repetitions, so '~' marks an indicative verdict, not a measurement "
              "to judge a target by; run without --quick for that.")
    return 0
