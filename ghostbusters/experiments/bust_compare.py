"""Bust mode without a display: the sensing advisor against probing the most likely cell.

The map of this module
----------------------
- :func:`run_bust_comparison` -- plays ``games`` seeded bust games per (advisor, bust
  threshold), all on the same seeds (the same ghost starts and moves, readings drawn from the
  same stream), chunks of seeds over :func:`ghostbusters.experiments.compare.map_chunks`.
- :func:`play_bust` -- a chunk of seeds' work: per advisor, the chunk's games at once through
  the batched core (:func:`~ghostbusters.game.bust_batch.play_busts`), each following its
  own advice to the end.
- :class:`BustSummary`, :class:`BustComparison` -- the table (probes to bust every ghost with
  a 95% interval, misses, score, the share of games finished within ``max_actions``, and the
  probes saved against ``likely`` at the same threshold), JSON and CSV.

The games are played in batches (the results do not depend on the batch or the workers), so
a game's seconds are its share of each step's time: the advice and the updates of every game
in the batch that step, over those games.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ghostbusters.errors import GhostbustersError
from ghostbusters.experiments.agent_compare import mean_ci
from ghostbusters.experiments.compare import ResultFiles, map_chunks
from ghostbusters.game.batch import DEFAULT_BATCH
from ghostbusters.game.bust_advisor import PROBES, BustAdvisor
from ghostbusters.game.bust_batch import BustResult, play_busts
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


def play_bust(plan: BustPlan, seeds: Sequence[int]) -> list[list[BustResult]]:
    """A chunk of seeds' work: per seed, per run, the :class:`BustResult` of its game, the
    chunk's games played at once through the batched core (:func:`play_busts`)."""
    per_run = [play_busts(plan.world, lambda: make_inference(plan.inference),
                          BustAdvisor(probe, bust_at), seeds, plan.max_actions)
               for probe, bust_at in plan.runs]
    return [list(results) for results in zip(*per_run)]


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
    batch: int = DEFAULT_BATCH,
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
    if batch < 1:
        raise GhostbustersError(f"batch must be at least 1 (got {batch})")
    plan = BustPlan(world, runs, inference, max_actions)
    start = time.perf_counter()
    records = map_chunks(play_bust, plan, list(range(seed, seed + games)), workers, on_game, batch)
    table = np.array([[(r.finished, r.probes, r.misses, r.score) for r in rec] for rec in records],
                     dtype=np.float64)  # (games, runs, 4)
    means = {run: table[:, i, 1].mean() for i, run in enumerate(runs)}
    rows = []
    for i, (p, t) in enumerate(runs):
        probes_mean, ci, _ = mean_ci(table[:, i, 1])
        base = means.get(("likely", t))
        seconds = sum(rec[i].seconds for rec in records)
        actions = sum(rec[i].actions for rec in records)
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
