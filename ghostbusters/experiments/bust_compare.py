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
"""

from __future__ import annotations

import csv
import json
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ghostbusters.board import Board
from ghostbusters.errors import GhostbustersError
from ghostbusters.experiments.agent_compare import mean_ci
from ghostbusters.experiments.compare import map_seeds
from ghostbusters.game.bust_advisor import PROBES, BustAdvisor
from ghostbusters.inference.base import make_inference
from ghostbusters.models.ghosts import GhostModel
from ghostbusters.models.sensors import Sensor

FILES = ("bust.csv", "bust.json")
#: Actions (probes and busts) after which a game counts as unfinished.
MAX_ACTIONS = 1000


@dataclass(frozen=True)
class BustPlan:
    board: Board
    ghost_models: tuple[GhostModel, ...]
    sensor: Sensor
    runs: tuple[tuple[str, float], ...]  # (probe rule, bust threshold)
    inference: str = "exact"
    max_actions: int = MAX_ACTIONS


def play_bust(plan: BustPlan, seed: int) -> list[tuple[bool, int, int, int, float, int]]:
    """Per run: ``(finished, probes, misses, score, seconds, actions)`` (the seconds are the
    advice and the game's own updates together)."""
    from ghostbusters.display.bust import BustGame  # the lead moves it to game/bust.py

    out = []
    for probe, bust_at in plan.runs:
        game = BustGame(plan.board, plan.ghost_models, plan.sensor,
                        make_inference(plan.inference), seed)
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
class BustComparison:
    config: dict[str, Any]
    rows: list[BustSummary]
    seconds: float = 0.0

    def to_dict(self, timing: bool = True) -> dict[str, Any]:
        rows = [asdict(r) for r in self.rows]
        if not timing:
            for r in rows:
                r.pop("ms_per_action")
        out: dict[str, Any] = {"config": self.config, "rows": rows}
        if timing:
            out["seconds"] = self.seconds
        return out

    def write_json(self, path: Path) -> None:
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")
        os.replace(tmp, path)

    def write_csv(self, path: Path) -> None:
        tmp = path.with_name(path.name + ".tmp")
        with tmp.open("w", newline="", encoding="utf-8") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(asdict(self.rows[0])))
            writer.writeheader()
            writer.writerows(asdict(r) for r in self.rows)
        os.replace(tmp, path)


def run_bust_comparison(
    board: Board,
    ghost_models: Sequence[GhostModel],
    sensor: Sensor,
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
    if not sensor.labels:
        raise GhostbustersError(f"bust mode reads colours; sensor {sensor.spec()} has none")
    for p in probes:
        for t in bust_at:
            BustAdvisor(p, t)  # fail now, not in a worker
    make_inference(inference)
    runs = tuple((p, float(t)) for t in bust_at for p in probes)
    plan = BustPlan(board, tuple(ghost_models), sensor, runs, inference, max_actions)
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
    config = {"layout": board.name, "cells": board.n, "ghosts": [m.spec() for m in ghost_models],
              "sensor": sensor.spec(), "inference": inference, "games": games, "seed": seed,
              "max_actions": max_actions}
    return BustComparison(config=config, rows=rows, seconds=time.perf_counter() - start)
