"""Inference modules compared on the same seeded games and the same readings.

The map of this module
----------------------
- :func:`run_comparison` -- the engine: plays ``games`` seeded games, in this process or over a
  pool of local processes, and returns a :class:`Comparison`.
- :func:`map_seeds` -- the worker pool: one function of the seed over many seeds, in seed
  order (the agents comparison uses it too).
- :func:`play_compared` -- one seed's work (a function of the seed alone): the reference game
  with every module watching, then one game per module with that module driving.
- :class:`Timed` -- wraps a module: times its updates and turns its exceptions into one-line
  :class:`~ghostbusters.errors.GhostbustersError` naming the spec.
- :class:`Scorer` -- the listener that measures every watcher against the reference each turn.
- :class:`Comparison`, :class:`ModuleSummary` -- the aggregate, with CSV/JSON writers.

How a seed is played
--------------------
1. **Reference game.** ``exact`` drives the agent (it is the reference; ``reference=`` names
   another, e.g. ``exact-joint`` when ghosts react to each other); every module runs
   alongside as a :class:`~ghostbusters.game.loop.Watcher` on exactly Pacman's evidence.
   Per living ghost per turn we record the total-variation distance of the module's belief to
   exact's, the probability it gives to the true cell and whether its argmax is the true cell.
2. **Driving games.** The same seed once more per module, with that module as the Hunter's
   inference, for win rate and score. The ghosts' and sensor's randomness is the same, but
   Pacman moves differently, so the evidence in these games differs from the reference game.
   ``exact``'s driving game *is* the reference game (watchers change nothing in a game).

Watcher streams: a module's randomness is the game's extra stream ``k = crc32(spec)``, so a
module's figures do not depend on which other modules are compared or in what order.
"""

from __future__ import annotations

import multiprocessing
import time
import zlib
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ghostbusters.analysis.metrics import argmax_hit, percentile, prob_true, tv_distance
from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import Evidence
from ghostbusters.files import write_csv, write_json
from ghostbusters.game.agents import make_agent
from ghostbusters.game.loop import GameResult, Hunter, Listener, TurnEvent, Watcher, play_game
from ghostbusters.inference.base import InferenceModule, PerGhost
from ghostbusters.inference.spec import ModuleSpec
from ghostbusters.world import World

REFERENCE = "exact"

#: Summary fields that measure this machine, not the algorithms (left out of identity checks).
TIMING_FIELDS = ("us_per_update",)


def stream_key(spec: str) -> int:
    """The extra-stream index of the module ``spec`` in the reference game (stable: crc32)."""
    return zlib.crc32(spec.encode("utf-8"))


def particle_count(module: InferenceModule) -> int | None:
    """The number of particles a module uses, if it says (``particles`` or ``num_particles``)."""
    probe: Any = module.factory() if isinstance(module, PerGhost) else module
    for attr in ("particles", "num_particles", "n_particles"):
        value = getattr(probe, attr, None)
        if isinstance(value, int | np.integer) and not isinstance(value, bool):
            return int(value)
    return None


class Timed(InferenceModule):
    """A module, timed: seconds spent per full update (elapse + observe + one beliefs read).

    Turn 0 (the first observe, with no elapse) is not counted. Reading the beliefs once per
    turn is included because some filters build them lazily from their particles. (Errors
    and broken contracts of plug-in modules are the guard's to report:
    :mod:`ghostbusters.inference.guard`.)
    """

    def __init__(self, inner: InferenceModule, spec: str) -> None:
        self.inner = inner
        self.spec = spec
        self.name = getattr(inner, "name", spec)
        self.seconds = 0.0
        self.updates = 0
        self._turn = 0.0
        self._fresh = False

    def initialize(self, world: World, rng: np.random.Generator) -> None:
        super().initialize(world, rng)
        self.inner.initialize(world, rng)

    def elapse(self, evidence: Evidence) -> None:
        start = time.perf_counter()
        self.inner.elapse(evidence)
        self._turn = time.perf_counter() - start

    def observe(self, evidence: Evidence) -> None:
        start = time.perf_counter()
        self.inner.observe(evidence)
        if evidence.turn > 0:
            self._turn += time.perf_counter() - start
            self._fresh = True

    @property
    def beliefs(self) -> np.ndarray:
        start = time.perf_counter()
        out = self.inner.beliefs
        if self._fresh:
            self.seconds += self._turn + time.perf_counter() - start
            self.updates += 1
            self._fresh = False
        return out

    def stats(self) -> dict[str, int]:
        return self.inner.stats()


@dataclass
class ModuleRecord:
    """One module's measurements in one seed's games."""

    tv: np.ndarray  # one per living ghost per turn, in turn order
    p_true: np.ndarray
    hit: np.ndarray
    turn_tv: np.ndarray  # (turns,) summed TV over the living ghosts of each turn
    seconds: float
    updates: int
    resets: int
    won: bool
    score: int
    moves: int


@dataclass
class GameRecord:
    """Everything one seed contributes to a comparison."""

    seed: int
    turn_count: np.ndarray  # (turns,) living ghosts per turn in the reference game
    modules: list[ModuleRecord]
    reference: GameResult


class Scorer(Listener):
    """Measures every watcher's beliefs against the reference (Pacman's exact) every turn.

    Put it after the watchers in the listener list, so they have seen the turn already.
    """

    def __init__(self, watchers: Sequence[Watcher]) -> None:
        self.watchers = list(watchers)
        self.tv: list[np.ndarray] = []
        self.p_true: list[np.ndarray] = []
        self.hit: list[np.ndarray] = []
        self.turn_tv: list[np.ndarray] = []
        self.turn_count: list[int] = []

    def on_turn(self, event: TurnEvent) -> None:
        alive = np.flatnonzero(event.ghosts >= 0)
        if alive.size == 0:  # the winning turn: nothing left to track
            return
        cells = event.ghosts[alive]
        reference = np.asarray(event.beliefs)[alive]
        stacked = np.stack([w.beliefs[alive] for w in self.watchers])  # (M, alive, n)
        tv = tv_distance(stacked, reference[None])
        self.tv.append(tv)
        self.p_true.append(prob_true(stacked, np.broadcast_to(cells, tv.shape)))
        self.hit.append(argmax_hit(stacked, np.broadcast_to(cells, tv.shape)))
        self.turn_tv.append(tv.sum(axis=1))
        self.turn_count.append(int(alive.size))

    def columns(self, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Module ``m``'s TV, P(true), hit (per ghost-turn) and TV per turn, as arrays."""
        if not self.tv:
            empty = np.zeros(0)
            return empty, empty, np.zeros(0, dtype=bool), empty
        return (np.concatenate([t[m] for t in self.tv]),
                np.concatenate([p[m] for p in self.p_true]),
                np.concatenate([h[m] for h in self.hit]),
                np.array([t[m] for t in self.turn_tv]))


@dataclass(frozen=True)
class Plan:
    """What every game of a comparison needs (picklable, sent once to each worker)."""

    world: World
    specs: tuple[str, ...]
    defaults: dict[str, Any] = field(default_factory=dict)
    agent: str = "greedy"
    reference: str = REFERENCE
    step_timeout: float | None = None  # the guard's limit on a plug-in's call


def _module(plan: Plan, spec: str) -> Timed:
    return Timed(ModuleSpec.parse(spec).build(step_timeout=plan.step_timeout, **plan.defaults),
                 spec)


def play_compared(plan: Plan, seed: int) -> GameRecord:
    """The reference game of ``seed`` with every module watching, then each module driving."""
    watchers = [Watcher(_module(plan, spec), stream_key(spec)) for spec in plan.specs]
    scorer = Scorer(watchers)
    hunter = Hunter(_module(plan, plan.reference), make_agent(plan.agent))
    reference = play_game(plan.world, hunter, seed=seed, listeners=[*watchers, scorer])
    records = []
    for m, (spec, watcher) in enumerate(zip(plan.specs, watchers)):
        if spec == plan.reference:
            driven = reference
        else:
            driver = Hunter(_module(plan, spec), make_agent(plan.agent))
            driven = play_game(plan.world, driver, seed=seed)
        tv, p_true, hit, turn_tv = scorer.columns(m)
        timed = watcher.inference
        assert isinstance(timed, Timed)
        records.append(ModuleRecord(
            tv=tv, p_true=p_true, hit=hit, turn_tv=turn_tv, seconds=timed.seconds,
            updates=timed.updates, resets=int(timed.stats().get("resets", 0)),
            won=driven.won, score=driven.score, moves=driven.moves,
        ))
    return GameRecord(seed=seed, turn_count=np.array(scorer.turn_count, dtype=np.int64),
                      modules=records, reference=reference)


_JOB: tuple[Callable[[Any, int], Any], Any] | None = None


def _init_worker(job: Callable[[Any, int], Any], plan: Any) -> None:
    global _JOB
    _JOB = (job, plan)


def _work(seed: int) -> tuple[int, Any]:
    assert _JOB is not None, "worker not initialised"
    job, plan = _JOB
    return seed, job(plan, seed)


def map_seeds(job: Callable[[Any, int], Any], plan: Any, seeds: Sequence[int], workers: int = 1,
              on_game: Callable[[Any], None] | None = None) -> list[Any]:
    """``job(plan, seed)`` for every seed, in seed order, here or over ``workers`` processes.

    ``job`` must be a module-level function and ``plan`` picklable (sent once per worker);
    ``on_game`` is called in this process as each seed finishes (progress bars). Each result
    is a function of its seed, so the list does not depend on ``workers``.
    """
    if workers == 1:
        results = []
        for s in seeds:
            results.append(job(plan, s))
            if on_game:
                on_game(results[-1])
        return results
    by_seed: dict[int, Any] = {}
    # spawn: a clean interpreter per worker, safe whatever threads this process runs
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(min(workers, len(seeds)), mp_context=context,
                             initializer=_init_worker, initargs=(job, plan)) as pool:
        futures = [pool.submit(_work, s) for s in seeds]
        try:
            for future in as_completed(futures):
                s, result = future.result()
                by_seed[s] = result
                if on_game:
                    on_game(result)
        except BrokenProcessPool:  # a worker ended itself (the guard's watchdog says why)
            raise GhostbustersError("a worker process ended before its games were done") from None
        except BaseException:
            for f in futures:
                f.cancel()
            raise
    return [by_seed[s] for s in seeds]


@dataclass(frozen=True)
class ModuleSummary:
    """One module over all the games of a comparison (one row of the table)."""

    spec: str
    name: str
    particles: int | None
    tv_mean: float
    tv_p95: float
    p_true: float
    argmax_hit: float
    us_per_update: float
    win_rate: float
    mean_score: float
    mean_moves: float
    resets: int
    samples: int  # living-ghost turns measured


class ResultFiles:
    """What every comparison's result shares: a table of dataclass rows (``TABLE`` names the
    attribute, ``TIMING`` the fields that measure the machine), the JSON and the CSV."""

    TABLE: str
    TIMING: tuple[str, ...] = ()

    def table(self, timing: bool = True) -> list[dict[str, Any]]:
        """The rows as dicts; ``timing=False`` leaves out the machine's figures."""
        rows = [asdict(r) for r in getattr(self, self.TABLE)]
        if not timing:
            for row in rows:
                for key in self.TIMING:
                    row.pop(key)
        return rows

    def to_dict(self, timing: bool = True) -> dict[str, Any]:
        raise NotImplementedError

    def write_json(self, path: Path, force: bool = False) -> None:
        """Write :meth:`to_dict` as JSON (through the project's writer)."""
        write_json(path, self.to_dict(), force=force, make_parents=True, what="--out")

    def write_csv(self, path: Path, force: bool = False) -> None:
        """One CSV row per row of the table (through the project's writer)."""
        write_csv(path, self.table(), force=force, make_parents=True, what="--out")


@dataclass
class Comparison(ResultFiles):
    """The result of :func:`run_comparison`."""

    TABLE = "modules"
    TIMING = TIMING_FIELDS

    config: dict[str, Any]
    modules: list[ModuleSummary]
    error_by_turn: dict[str, list[float]]  # spec -> mean TV at turn t over games and ghosts
    ghosts_by_turn: list[int]  # living-ghost samples behind each turn's mean
    games: list[dict[str, Any]]  # per seed: the reference game and each module's driving game
    seconds: float = 0.0
    # spec -> each game's mean TV (per living ghost per turn): the plots' error bars
    tv_by_game: dict[str, list[float]] = field(default_factory=dict)

    def to_dict(self, timing: bool = True) -> dict[str, Any]:
        """A JSON-ready dict; ``timing=False`` leaves out machine-dependent figures."""
        out: dict[str, Any] = {"config": self.config, "modules": self.table(timing),
                               "error_by_turn": self.error_by_turn,
                               "ghosts_by_turn": self.ghosts_by_turn, "games": self.games}
        if timing:
            out["seconds"] = self.seconds
        return out



def _summarise(plan: Plan, records: list[GameRecord], config: dict[str, Any],
               seconds: float) -> Comparison:
    turns = max((r.turn_count.size for r in records), default=0)
    counts = np.zeros(turns, dtype=np.int64)
    for r in records:
        counts[: r.turn_count.size] += r.turn_count
    summaries, curves, by_game = [], {}, {}
    for m, spec in enumerate(plan.specs):
        rows = [r.modules[m] for r in records]
        by_game[spec] = [float(x.tv.mean()) for x in rows if x.tv.size]
        tv = np.concatenate([x.tv for x in rows])
        p_true = np.concatenate([x.p_true for x in rows])
        hit = np.concatenate([x.hit for x in rows])
        turn_sum = np.zeros(turns)
        for x in rows:
            turn_sum[: x.turn_tv.size] += x.turn_tv
        curves[spec] = (turn_sum / np.maximum(counts, 1)).tolist()
        updates = sum(x.updates for x in rows)
        probe = ModuleSpec.parse(spec).build(guard=False, **plan.defaults)
        summaries.append(ModuleSummary(
            spec=spec, name=str(getattr(probe, "name", spec)), particles=particle_count(probe),
            tv_mean=float(tv.mean()) if tv.size else 0.0, tv_p95=percentile(tv, 95),
            p_true=float(p_true.mean()) if p_true.size else 0.0,
            argmax_hit=float(hit.mean()) if hit.size else 0.0,
            us_per_update=sum(x.seconds for x in rows) / max(updates, 1) * 1e6,
            win_rate=float(np.mean([x.won for x in rows])),
            mean_score=float(np.mean([x.score for x in rows])),
            mean_moves=float(np.mean([x.moves for x in rows])),
            resets=sum(x.resets for x in rows), samples=int(tv.size),
        ))
    games = [{
        "seed": r.seed,
        "reference": {"won": r.reference.won, "score": r.reference.score,
                      "moves": r.reference.moves},
        "driving": {spec: {"won": x.won, "score": x.score, "moves": x.moves}
                    for spec, x in zip(plan.specs, r.modules)},
    } for r in records]
    return Comparison(config=config, modules=summaries, error_by_turn=curves,
                      ghosts_by_turn=counts.tolist(), games=games, seconds=seconds,
                      tv_by_game=by_game)


def check_specs(specs: Sequence[str], defaults: dict[str, Any] | None = None,
                reference: str = REFERENCE) -> tuple[str, ...]:
    """The specs to compare, the reference first if missing; raises GhostbustersError for bad or
    repeated ones."""
    specs = [s.strip() for s in specs]
    seen: set[str] = set()
    for spec in specs:
        if not spec:
            raise GhostbustersError("an empty --inference spec")
        if spec in seen:
            raise GhostbustersError(f"--inference lists {spec!r} twice")
        seen.add(spec)
        ModuleSpec.parse(spec).build(**(defaults or {}))  # fail now, not in a worker
    if reference not in seen:
        ModuleSpec.parse(reference).build(**(defaults or {}))
        specs.insert(0, reference)
    return tuple(specs)


def run_comparison(
    world: World,
    specs: Sequence[str],
    games: int,
    seed: int = 0,
    *,
    defaults: dict[str, Any] | None = None,
    agent: str = "greedy",
    workers: int = 1,
    reference: str = REFERENCE,
    step_timeout: float | None = None,
    on_game: Callable[[GameRecord], None] | None = None,
) -> Comparison:
    """Compare inference modules on ``games`` seeded games (seeds ``seed .. seed+games-1``).

    Parameters
    ----------
    specs : module specs (the reference is added if missing).
    defaults : options for every module whose constructor takes them (e.g. ``particles``).
    agent : the agent every module drives (the reference game's too).
    reference : the module every other is measured against, and that drives the reference
        games (``exact``; ``exact-joint`` for ghosts that react to each other).
    step_timeout : seconds a plug-in's call may take (the guard's ``--step-timeout``).
    workers : local processes; the results do not depend on it (each game is a function of
        its seed, and games are aggregated in seed order).
    on_game : called in this process as each game finishes (progress bars).

    Returns
    -------
    The :class:`Comparison`; every figure but ``us_per_update`` and ``seconds`` is a function
    of the arguments alone.
    """
    if games < 1:
        raise GhostbustersError(f"games must be at least 1 (got {games})")
    if workers < 1:
        raise GhostbustersError(f"workers must be at least 1 (got {workers})")
    make_agent(agent)
    defaults = {k: v for k, v in (defaults or {}).items() if v is not None}
    reference = reference.strip()
    plan = Plan(world, check_specs(specs, defaults, reference), defaults, agent, reference,
                step_timeout)
    seeds = list(range(seed, seed + games))
    start = time.perf_counter()
    records = map_seeds(play_compared, plan, seeds, workers, on_game)
    config = {
        "layout": world.board.name, "cells": world.n,
        "ghosts": [m.spec() for m in world.ghost_models], "sensor": world.sensor.spec(),
        "agent": agent, "games": games, "seed": seed, "max_moves": world.max_moves,
        "specs": list(plan.specs), "defaults": defaults, "reference": reference,
    }
    return _summarise(plan, records, config, time.perf_counter() - start)
