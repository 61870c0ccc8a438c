"""Bust mode without a display: the sensing advisor against probing the most likely cell.

The map of this module
----------------------
- :func:`run_bust_comparison` -- plays ``games`` seeded bust games per (advisor, bust
  threshold), all on the same seeds (the same ghost starts and moves, readings drawn from the
  same stream), over :func:`ghostbusters.experiments.compare.map_seeds`.
- :func:`play_bust` -- one seed's work: every advisor follows its own advice to the end.
- :class:`BustSummary`, :class:`BustComparison` -- the table (probes to bust every ghost with
  a 95% interval, misses, score, the share of games finished within ``max_actions``, and the
  probes saved against ``likely`` at the same threshold), JSON and CSV.

Why a game at a time (unlike ``compare`` and ``compare --agents``): bust mode's turn is not
the hunt's :class:`~ghostbusters.game.rules.Hunts` turn, and its evidence (a probe, a bust,
time passing) exists only as one game's :class:`~ghostbusters.evidence.Evidence`; playing it
over a batch needs those rules written once over a batch (with one game its batch of one),
not a batched copy beside them. (And the games soon diverge: at one step one game probes
while another busts or is over.)
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ghostbusters.errors import GhostbustersError
from ghostbusters.experiments.agent_compare import mean_ci
from ghostbusters.experiments.compare import ResultFiles, map_seeds
from ghostbusters.game.bust import BustGame
from ghostbusters.game.bust_advisor import PROBES, BustAdvisor
from ghostbusters.inference.spec import make_inference
from ghostbusters.world import World

FILES = ("bust.csv", "bust.json")
#: Actions (probes and busts) after which a game counts as unfinished.
MAX_ACTIONS = 1000


@dataclass(frozen=True)
class BustPlan:
    world: World
    runs: tuple[tuple[str, float], ...]  # (probe rule, bust threshold)
    inference: str = "exact"
    max_actions: int = MAX_ACTIONS


def play_bust(plan: BustPlan, seed: int) -> list[tuple[bool, int, int, int, float, int]]:
    """Per run: ``(finished, probes, misses, score, seconds, actions)`` (the seconds are the
    advice and the game's own updates together)."""
    out = []
    for probe, bust_at in plan.runs:
        game = BustGame(plan.world, make_inference(plan.inference), seed)
        start = time.perf_counter()
        finished = BustAdvisor(probe, bust_at).play(game, plan.max_actions)
        seconds = time.perf_counter() - start
        actions = game.readings_taken + game.wrong_busts + int(game.busted.sum())
        out.append((finished, game.readings_taken, game.wrong_busts, game.score, seconds, actions))
    return out


@dataclass(frozen=True)
class BustSummary:
    probe: str
    bust_at: float
    games: int
    finished: float
    mean_probes: float
    probes_ci95: float
    mean_misses: float
    mean_score: float
    probes_saved: float | None  # 1 - probes / probes of "likely" at the same threshold
    ms_per_action: float


@dataclass
class BustComparison(ResultFiles):
    """The result of a bust-mode comparison: one row per probe rule and threshold."""

    TABLE = "rows"
    TIMING = ("ms_per_action",)

    config: dict[str, Any]
    rows: list[BustSummary]
    seconds: float = 0.0

    def to_dict(self, timing: bool = True) -> dict[str, Any]:
        rows = self.table(timing)
        out: dict[str, Any] = {"config": self.config, "rows": rows}
        if timing:
            out["seconds"] = self.seconds
        return out



def run_bust_comparison(
    world: World,
    games: int,
    seed: int = 0,
    *,
    bust_at: Sequence[float] = (0.5,),
    probes: Sequence[str] = PROBES,
    inference: str = "exact",
    max_actions: int = MAX_ACTIONS,
    workers: int = 1,
    on_game: Callable[[Any], None] | None = None,
) -> BustComparison:
    """Every probe rule at every bust threshold on seeds ``seed .. seed+games-1``."""
    if games < 1:
        raise GhostbustersError(f"games must be at least 1 (got {games})")
    if not world.sensor.labels:
        raise GhostbustersError(f"bust mode reads colours; sensor {world.sensor.spec()} has none")
    for p in probes:
        for t in bust_at:
            BustAdvisor(p, t)  # fail now, not in a worker
    make_inference(inference)
    runs = tuple((p, float(t)) for t in bust_at for p in probes)
    plan = BustPlan(world, runs, inference, max_actions)
    start = time.perf_counter()
    records = map_seeds(play_bust, plan, list(range(seed, seed + games)), workers, on_game)
    table = np.array([[r[:4] for r in rec] for rec in records], dtype=np.float64)  # (games, runs, 4)
    means = {run: table[:, i, 1].mean() for i, run in enumerate(runs)}
    rows = []
    for i, (p, t) in enumerate(runs):
        probes_mean, ci, _ = mean_ci(table[:, i, 1])
        base = means.get(("likely", t))
        seconds = sum(rec[i][4] for rec in records)
        actions = sum(rec[i][5] for rec in records)
        rows.append(BustSummary(
            probe=p, bust_at=t, games=games, finished=float(table[:, i, 0].mean()),
            mean_probes=probes_mean, probes_ci95=ci, mean_misses=float(table[:, i, 2].mean()),
            mean_score=float(table[:, i, 3].mean()),
            probes_saved=None if not base else float(1 - probes_mean / base),
            ms_per_action=seconds / max(actions, 1) * 1e3,
        ))
    config = {"layout": world.board.name, "cells": world.n,
              "ghosts": [m.spec() for m in world.ghost_models], "sensor": world.sensor.spec(),
              "inference": inference, "games": games, "seed": seed,
              "max_actions": max_actions}
    return BustComparison(config=config, rows=rows, seconds=time.perf_counter() - start)
