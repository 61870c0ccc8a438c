"""Agents compared on the same seeded games, against greedy and the clairvoyant bound.

The map of this module
----------------------
- :func:`run_agent_comparison` -- plays ``games`` seeds with every agent (the same seed gives
  every agent the same world: ghost starts, the ghosts' and the sensor's random streams), in
  this process or over the worker pool of :func:`ghostbusters.experiments.compare.map_chunks`
  (chunks of seeds), and returns an :class:`AgentComparison`.
- :func:`play_agents` -- a chunk of seeds: per agent, their games at once through the batched
  core (:func:`~ghostbusters.game.batch.play_games`: the rules and the exact filter over the
  batch; ``greedy``, the planners and ``clairvoyant`` act on the whole batch, other agents
  game by game behind the same interface); each game is a function of its seed alone,
  whatever the chunk.
- :class:`AgentClock` -- times the agents' moves in a batch, each game charged its share.
- :class:`TimedAgent` -- wraps one agent and times its moves (the agents benchmark).
- :class:`AgentSummary`, :class:`AgentComparison` -- the table, CSV/JSON writers and the
  figures behind the plot (:func:`write_score_plot`: the score distributions).

The statistics
--------------
Per agent: the mean score with a 95% confidence interval (normal, ``1.96 sd / sqrt(games)``),
the win rate, mean moves and milliseconds per move (the agent's moves alone; the machine's
figure, left out of identity checks). The games are played in batches, so a move's time is its
share of the batch's: the time the agent took to choose the moves of every game in the batch
that turn, over those games (an agent that acts on the batch decides them all in one call).
Against the **baseline** (``greedy`` when compared): the mean paired difference per seed
and its 95% interval. Against the **bound** (the best agent that sees the true ghosts, e.g.
``clairvoyant``): the share of the baseline -> bound gap an agent closes, ``(mean - baseline)
/ (bound - baseline)``, with the half-width of its 95% interval (the delta method for a ratio
of paired means: ``1.96 sd(d - share e) / (sqrt(games) mean(e))``, ``d`` and ``e`` the agent's
and the bound's paired differences from the baseline), and whether that gap is wider than the
two confidence intervals together (when it is not, "closing the gap" means nothing).
Beside the score, the mean moves to capture every ghost (over the games won, with its 95%
interval; in a won game the score is the capture bonus less the moves, so the two tell the
same story there). And per game, paired on the seed: the shares of games an agent scores
above, the same as, and below the baseline and the bound (a mean hides that the bound, a
better player on average, loses many single games).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ghostbusters import kernels
from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import Evidence, HuntTurns
from ghostbusters.experiments.compare import ResultFiles, filter_work, map_chunks
from ghostbusters.game.agents import Agent, make_agent
from ghostbusters.game.batch import DEFAULT_BATCH, BatchListener, play_games
from ghostbusters.game.rules import Hunts, Streams
from ghostbusters.inference.spec import make_inference
from ghostbusters.world import World

#: The agent others are measured against, when it is among those compared.
BASELINE = "greedy"
#: Summary fields that measure this machine, not the agents.
TIMING_FIELDS = ("ms_per_move",)
#: The files ``--out`` gets (the plot as ``--format``: png, svg or pdf).
FILES = ("agents.csv", "agents.json", "agent_scores.png")


def agent_files(fmt: str = "png") -> tuple[str, ...]:
    """The files ``--out`` gets with the plot in format ``fmt``."""
    return (*FILES[:2], f"agent_scores.{fmt}")
Z95 = 1.959963984540054


class TimedAgent(Agent):
    """An agent whose moves are timed (``seconds`` over ``moves`` calls of ``act``)."""

    def __init__(self, inner: Agent) -> None:
        self.inner = inner
        self.name = inner.name  # type: ignore[misc]
        self.sees_truth = inner.sees_truth  # type: ignore[misc]
        self.seconds = 0.0
        self.moves = 0

    @property
    def unwrapped(self) -> Agent:
        """The agent timed (whose class decides what it may read: ``built_in``)."""
        return self.inner

    def reset(self, world: World, rng: np.random.Generator) -> None:
        self.inner.reset(world, rng)

    def _timed(self, call: Callable[[], int]) -> int:
        start = time.perf_counter()
        move = call()
        self.seconds += time.perf_counter() - start
        self.moves += 1
        return move

    def act(self, evidence: Evidence, beliefs: np.ndarray) -> int:
        return self._timed(lambda: self.inner.act(evidence, beliefs))

    def act_with_truth(self, evidence: Evidence, beliefs: np.ndarray,
                       ghosts: np.ndarray) -> int:
        return self._timed(lambda: self.inner.act_with_truth(evidence, beliefs, ghosts))


class AgentClock(BatchListener):
    """The agent's time per game in a batch: each turn's time to choose the moves of the
    batch's games, shared equally among them (:attr:`seconds`: by game index, once over)."""

    def __init__(self, size: int) -> None:
        self._slots = np.zeros(size)
        self.seconds: dict[int, float] = {}

    def begin(self, rows: np.ndarray, games: list[Streams], hunts: Hunts, turns: HuntTurns,
              beliefs: Callable[[np.ndarray], np.ndarray]) -> None:
        self._slots[rows] = 0.0

    def acted(self, rows: np.ndarray, seconds: float) -> None:
        self._slots[rows] += seconds / rows.size

    def end(self, b: int, k: int) -> None:
        self.seconds[k] = float(self._slots[b])


@dataclass(frozen=True)
class AgentPlan:
    """What every game needs (picklable, sent once to each worker)."""

    world: World
    agents: tuple[str, ...]
    inference: str = "exact"
    defaults: dict[str, Any] = field(default_factory=dict)
    batch: int = DEFAULT_BATCH


@dataclass(frozen=True)
class AgentGame:
    """One seed: per agent ``(won, score, moves, seconds choosing moves, moves chosen)``."""

    seed: int
    results: tuple[tuple[bool, int, int, float, int], ...]


def play_agents(plan: AgentPlan, seeds: Sequence[int]) -> list[AgentGame]:
    """The games of ``seeds`` once per agent, ``plan.batch`` at a time, each game with its own
    fresh inference module (the results do not depend on the batch)."""
    seeds = list(seeds)
    size = max(1, min(plan.batch, len(seeds)))
    per_agent = []
    with kernels.only_if_worth(filter_work(plan.world, len(seeds), len(plan.agents))):
        for spec in plan.agents:
            clock = AgentClock(size)
            games = list(play_games(plan.world,
                                    lambda: make_inference(plan.inference, **plan.defaults),
                                    partial(make_agent, spec, allow_truth=True),
                                    seeds, size, clock))
            # one move a turn: the moves chosen are the moves made
            per_agent.append([(r.won, r.score, r.moves, clock.seconds[k], r.moves)
                              for k, r in enumerate(games)])
    return [AgentGame(seed=s, results=tuple(rows[k] for rows in per_agent))
            for k, s in enumerate(seeds)]


@dataclass(frozen=True)
class AgentSummary:
    """One agent over every game (one row of the table)."""

    spec: str
    sees_truth: bool
    games: int
    mean_score: float
    ci95: float  # half-width of the 95% interval of the mean score
    sd: float
    win_rate: float
    mean_moves: float
    ms_per_move: float
    vs_baseline: float | None  # mean paired score difference from the baseline
    vs_baseline_ci95: float | None
    gap_closed: float | None  # share of the baseline -> bound gap
    gap_closed_ci95: float | None  # half-width of its 95% interval (delta method)
    capture_moves: float | None  # mean moves to capture every ghost, games won
    capture_moves_ci95: float | None
    # Per game, paired on the seed: shares scoring above / the same as / below the other.
    beats_baseline: float | None
    ties_baseline: float | None
    loses_to_baseline: float | None
    beats_bound: float | None
    ties_bound: float | None
    loses_to_bound: float | None


def paired_shares(scores: np.ndarray, other: np.ndarray) -> tuple[float, float, float]:
    """The shares of games (paired by seed) where ``scores`` is above, equal to, below ``other``."""
    diff = np.sign(np.asarray(scores, dtype=np.float64) - np.asarray(other, dtype=np.float64))
    return float(np.mean(diff > 0)), float(np.mean(diff == 0)), float(np.mean(diff < 0))


def mean_ci(values: np.ndarray) -> tuple[float, float, float]:
    """Mean, half-width of its normal 95% interval, and the sample sd of ``values``."""
    values = np.asarray(values, dtype=np.float64)
    sd = float(values.std(ddof=1)) if values.size > 1 else 0.0
    return float(values.mean()), Z95 * sd / math.sqrt(values.size), sd


@dataclass
class AgentComparison(ResultFiles):
    """The result of :func:`run_agent_comparison`."""

    TABLE = "agents"
    TIMING = TIMING_FIELDS

    config: dict[str, Any]
    agents: list[AgentSummary]
    scores: dict[str, list[int]]  # spec -> score per seed, in seed order
    baseline: str | None
    bound: str | None
    gap_resolved: bool | None  # the baseline -> bound gap is wider than both intervals
    seconds: float = 0.0

    def to_dict(self, timing: bool = True) -> dict[str, Any]:
        """A JSON-ready dict; ``timing=False`` leaves out machine-dependent figures."""
        rows = self.table(timing)
        out: dict[str, Any] = {"config": self.config, "agents": rows, "baseline": self.baseline,
                               "bound": self.bound, "gap_resolved": self.gap_resolved,
                               "scores": self.scores}
        if timing:
            out["seconds"] = self.seconds
        return out



def summarise(plan: AgentPlan, games: list[AgentGame]) -> tuple[list[AgentSummary],
                                                                 str | None, str | None,
                                                                 bool | None]:
    """The rows, the baseline and bound specs, and whether the gap between them is resolved."""
    table = np.array([[r[1] for r in g.results] for g in games], dtype=np.float64)  # (games, A)
    stats = [mean_ci(table[:, a]) for a in range(len(plan.agents))]
    truth = [make_agent(s, allow_truth=True).sees_truth for s in plan.agents]
    base = next((a for a, s in enumerate(plan.agents) if s == BASELINE), None)
    bounds = [a for a in range(len(plan.agents)) if truth[a]]
    bound = max(bounds, key=lambda a: stats[a][0]) if bounds else None
    gap = resolved = None
    if base is not None and bound is not None:
        gap = stats[bound][0] - stats[base][0]
        resolved = bool(gap > stats[bound][1] + stats[base][1])
    rows = []
    for a, spec in enumerate(plan.agents):
        mean, ci, sd = stats[a]
        seconds = sum(g.results[a][3] for g in games)
        calls = sum(g.results[a][4] for g in games)
        diff = diff_ci = closed = closed_ci = None
        if base is not None:
            diff, diff_ci, _ = mean_ci(table[:, a] - table[:, base])
        if gap is not None and gap > 0:
            closed = (mean - stats[base][0]) / gap  # type: ignore[index]
            closed_ci = mean_ci((table[:, a] - table[:, base])
                                - closed * (table[:, bound] - table[:, base]))[1] / gap
        won = np.array([g.results[a][0] for g in games], dtype=bool)
        capture = capture_ci = None
        if won.any():
            capture, capture_ci, _ = mean_ci(np.array([g.results[a][2] for g in games])[won])
        vs_base = (None,) * 3 if base is None else paired_shares(table[:, a], table[:, base])
        vs_bound = (None,) * 3 if bound is None else paired_shares(table[:, a], table[:, bound])
        rows.append(AgentSummary(
            spec=spec, sees_truth=truth[a], games=len(games), mean_score=mean, ci95=ci, sd=sd,
            win_rate=float(won.mean()),
            mean_moves=float(np.mean([g.results[a][2] for g in games])),
            ms_per_move=seconds / max(calls, 1) * 1e3,
            vs_baseline=diff, vs_baseline_ci95=diff_ci, gap_closed=closed, gap_closed_ci95=closed_ci,
            capture_moves=capture, capture_moves_ci95=capture_ci,
            beats_baseline=vs_base[0], ties_baseline=vs_base[1], loses_to_baseline=vs_base[2],
            beats_bound=vs_bound[0], ties_bound=vs_bound[1], loses_to_bound=vs_bound[2],
        ))
    return (rows, None if base is None else plan.agents[base],
            None if bound is None else plan.agents[bound], resolved)


def check_agents(specs: Sequence[str]) -> tuple[str, ...]:
    """The agent specs, checked now (not in a worker); repeated or empty ones are errors."""
    out = [s.strip() for s in specs]
    seen: set[str] = set()
    for spec in out:
        if not spec:
            raise GhostbustersError("an empty --agents spec")
        if spec in seen:
            raise GhostbustersError(f"--agents lists {spec!r} twice")
        seen.add(spec)
        make_agent(spec, allow_truth=True)
    return tuple(out)


def run_agent_comparison(
    world: World,
    agents: Sequence[str],
    games: int,
    seed: int = 0,
    *,
    inference: str = "exact",
    defaults: dict[str, Any] | None = None,
    workers: int = 1,
    on_game: Callable[[AgentGame], None] | None = None,
    batch: int = DEFAULT_BATCH,
) -> AgentComparison:
    """Compare agents on ``games`` seeded games (seeds ``seed .. seed+games-1``), ``batch``
    games at a time.

    Every figure but ``ms_per_move`` and ``seconds`` is a function of the arguments alone
    (not of ``workers`` or ``batch``).
    """
    if games < 1:
        raise GhostbustersError(f"games must be at least 1 (got {games})")
    if workers < 1:
        raise GhostbustersError(f"workers must be at least 1 (got {workers})")
    defaults = {k: v for k, v in (defaults or {}).items() if v is not None}
    make_inference(inference, **defaults)  # fail now, not in a worker
    if batch < 1:
        raise GhostbustersError(f"batch must be at least 1 (got {batch})")
    plan = AgentPlan(world, check_agents(agents), inference, defaults, int(batch))
    start = time.perf_counter()
    records = map_chunks(play_agents, plan, list(range(seed, seed + games)), workers, on_game,
                         batch)
    rows, baseline, bound, resolved = summarise(plan, records)
    config = {
        "layout": world.board.name, "cells": world.n,
        "ghosts": [m.spec() for m in world.ghost_models], "sensor": world.sensor.spec(),
        "inference": inference, "defaults": defaults, "games": games, "seed": seed,
        "max_moves": world.max_moves, "agents": list(plan.agents),
    }
    scores = {spec: [g.results[a][1] for g in records] for a, spec in enumerate(plan.agents)}
    return AgentComparison(config=config, agents=rows, scores=scores, baseline=baseline,
                           bound=bound, gap_resolved=resolved,
                           seconds=time.perf_counter() - start)


def write_score_plot(result: AgentComparison, path: Path, fmt: str = "png",
                     force: bool = False) -> Path:
    """The score distribution of each agent (a box plot with its mean and 95% interval)."""
    from ghostbusters.experiments.plots import _pyplot, _save

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(1.6 + 1.3 * len(result.agents), 4.5))
    specs = [a.spec for a in result.agents]
    ax.boxplot([result.scores[s] for s in specs], showfliers=True, widths=0.5,
               flierprops={"markersize": 2, "alpha": 0.4})
    ax.set_xticks(range(1, len(specs) + 1), specs, rotation=20, ha="right", fontsize="small")
    for i, a in enumerate(result.agents, start=1):
        ax.errorbar([i], [a.mean_score], yerr=[a.ci95], fmt="o", color="tab:red", capsize=4,
                    markersize=4, label="mean, 95% CI" if i == 1 else None)
    cfg = result.config
    ax.set_ylabel("score")
    ax.set_title(f"Scores of {cfg['games']} games ({cfg['layout']}, {len(cfg['ghosts'])} "
                 f"{'/'.join(sorted(set(cfg['ghosts'])))} ghosts, {cfg['inference']})",
                 fontsize="medium")
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize="small", loc="lower right")
    fig.tight_layout()
    return _save(plt, fig, path, fmt, force)
