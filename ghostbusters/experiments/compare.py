"""Inference modules compared on the same seeded games and the same readings.

The map of this module
----------------------
- :func:`run_comparison` -- the engine: plays ``games`` seeded games, in this process or over a
  pool of local processes, and returns a :class:`Comparison`.
- :func:`map_seeds` -- the worker pool: one function of the seed (or of a chunk of seeds)
  over many, in seed order; :func:`map_chunks` sends it chunks of seeds (the agents and bust
  comparisons use them too).
- :func:`play_compared` -- a chunk of seeds through the batched core
  (:func:`~ghostbusters.game.batch.play_games`, ``batch`` games at a time): their reference
  games with every module watching, then each module driving its own games.
- :class:`Timed` -- wraps a module: times its updates (errors and broken contracts of
  plug-in modules are the guard's to report).
- :class:`Scorer` -- the batch listener that runs the watchers and measures each against the
  reference every turn of every game.
- :class:`Comparison`, :class:`ModuleSummary` -- the aggregate, with CSV/JSON writers.

How a seed is played
--------------------
1. **Reference game.** ``exact`` drives the agent (it is the reference; ``reference=`` names
   another, e.g. ``exact-joint`` when ghosts react to each other); every module runs
   alongside on exactly Pacman's evidence (``exact``: the one exact filter over the batch;
   any other module: one per game). Per living ghost per turn we record the total-variation
   distance of the module's belief to the reference's, the probability it gives to the true
   cell and whether its argmax is the true cell.
2. **Driving games.** The same seed once more per module, with that module as the hunter's
   inference, for win rate and score. The ghosts' and sensor's randomness is the same, but
   Pacman moves differently, so the evidence in these games differs from the reference game.
   The reference's driving game *is* the reference game (watchers change nothing in a game).

Watcher streams: a module's randomness is the game's extra stream ``k = crc32(spec)``, so a
module's figures do not depend on which other modules are compared or in what order, and a
game is the same whatever batch it is played in (:mod:`ghostbusters.game.batch`): no figure
but the timings depends on ``batch`` or ``workers``. Timings: a batched module's update time
is shared equally among the games it updated.
"""

from __future__ import annotations

import multiprocessing
import time
import zlib
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ghostbusters import kernels
from ghostbusters.analysis.metrics import argmax_hit, percentile, prob_true, tv_distance
from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import Evidence, HuntTurns
from ghostbusters.files import write_csv, write_json
from ghostbusters.game.agents import Agent, make_agent
from ghostbusters.game.batch import DEFAULT_BATCH, BatchListener, ExactSeats, ModuleSeats, play_games
from ghostbusters.game.loop import GameResult
from ghostbusters.game.rules import Hunts, Streams
from ghostbusters.inference.base import InferenceModule, PerGhost
from ghostbusters.inference.exact import ExactInference
from ghostbusters.inference.spec import ModuleSpec
from ghostbusters.inference.wrapper import ModuleWrapper
from ghostbusters.world import World

REFERENCE = "exact"

#: Summary fields that measure this machine, not the algorithms (left out of identity checks).
TIMING_FIELDS = ("us_per_update",)


def stream_key(spec: str) -> int:
    """The extra-stream index of the module ``spec`` in the reference game (stable: crc32)."""
    return zlib.crc32(spec.encode("utf-8"))


def particle_count(module: InferenceModule) -> int | None:
    """The number of particles a module uses, if it says (``particles`` or ``num_particles``)."""
    inner = module.unwrapped
    probe: Any = inner.factory() if isinstance(inner, PerGhost) else inner
    for attr in ("particles", "num_particles", "n_particles"):
        value = getattr(probe, attr, None)
        if isinstance(value, int | np.integer) and not isinstance(value, bool):
            return int(value)
    return None


class Timed(ModuleWrapper):
    """A module, timed: seconds spent per full update (elapse + observe + one beliefs read).

    Turn 0 (the first observe, with no elapse) is not counted. Reading the beliefs once per
    turn is included because some filters build them lazily from their particles. (Errors
    and broken contracts of plug-in modules are the guard's to report:
    :mod:`ghostbusters.inference.guard`.) The rest of the protocol (its particles for the
    display, ``stats``, ``unwrapped``) is the wrapped module's.
    """

    def __init__(self, inner: InferenceModule, spec: str | None = None) -> None:
        super().__init__(inner)
        self.spec = spec if spec is not None else self.name
        self.seconds = 0.0
        self.updates = 0
        self._turn = 0.0
        self._fresh = False

    def elapse(self, evidence: Evidence) -> None:
        start = time.perf_counter()
        super().elapse(evidence)
        self._turn = time.perf_counter() - start

    def observe(self, evidence: Evidence) -> None:
        start = time.perf_counter()
        super().observe(evidence)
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
class SeedRecord:
    """Everything one seed contributes to a comparison."""

    seed: int
    turn_count: np.ndarray  # (turns,) living ghosts per turn in the reference game
    modules: list[ModuleRecord]
    reference: GameResult


@dataclass
class Watched:
    """One module's measurements of one reference game (:class:`Scorer`'s record)."""

    tv: np.ndarray
    p_true: np.ndarray
    hit: np.ndarray
    turn_tv: np.ndarray
    seconds: float
    updates: int
    resets: int


class Scorer(BatchListener):
    """The reference games' watchers, measured against the reference (Pacman's beliefs) every
    turn: every module runs on exactly Pacman's evidence, game by game as it is played.

    A watcher is ``exact`` (one :class:`~ghostbusters.game.batch.ExactSeats` for the batch,
    timed per update of the batch, each game charged its share) or one :class:`Timed`
    module per game drawing from the game's extra stream ``stream_key(spec)``. Per living
    ghost per turn it keeps the total-variation distance to the reference, the probability
    given to the true cell and whether the argmax is the true cell; :attr:`records` has
    them per game (by its index in the seeds) once the game is over.
    """

    def __init__(self, plan: Plan, size: int) -> None:
        world = plan.world
        self.num_ghosts = world.num_ghosts
        self.seats: list[ExactSeats | ModuleSeats] = []
        for spec in plan.specs:
            if type(_build(plan, spec)) is ExactInference:
                self.seats.append(ExactSeats(world, size))
            else:
                self.seats.append(ModuleSeats(world, size, partial(_module, plan, spec),
                                              stream=partial(_extra, stream_key(spec))))
        m = len(self.seats)
        self.seconds = np.zeros((m, size))  # the batched watchers' share of each update
        self.updates = np.zeros((m, size), dtype=np.int64)
        self.turns: list[list[tuple[np.ndarray, ...]]] = [[] for _ in range(size)]
        self.records: dict[int, tuple[np.ndarray, list[Watched]]] = {}

    def begin(self, rows: np.ndarray, games: list[Streams], hunts: Hunts, turns: HuntTurns,
              beliefs: Callable[[np.ndarray], np.ndarray]) -> None:
        for seat in self.seats:  # turn 0 (no elapse) is not timed, as Timed does
            seat.begin(rows, games, turns)
        self.seconds[:, rows] = 0.0
        self.updates[:, rows] = 0
        for b in rows.tolist():
            self.turns[b] = []
        self._score(rows, hunts, beliefs)

    def turn(self, rows: np.ndarray, hunts: Hunts, turns: HuntTurns,
             beliefs: Callable[[np.ndarray], np.ndarray]) -> None:
        active = np.zeros(hunts.size, dtype=bool)
        active[rows] = True
        # As Timed counts: the updates whose beliefs are read (a won game's last is not).
        read = rows[(hunts.ghosts[rows] >= 0).any(axis=1)]
        for m, seat in enumerate(self.seats):
            start = time.perf_counter()
            seat.update(turns, active)
            if isinstance(seat, ExactSeats):
                self.seconds[m, read] += (time.perf_counter() - start) / rows.size
                self.updates[m, read] += 1
        self._score(rows, hunts, beliefs)

    def _score(self, rows: np.ndarray, hunts: Hunts,
               beliefs: Callable[[np.ndarray], np.ndarray]) -> None:
        ghosts = hunts.ghosts[rows]
        alive = ghosts >= 0
        tracked = alive.any(axis=1)  # a won game's last turn: nothing left to track
        rows, ghosts, alive = rows[tracked], ghosts[tracked], alive[tracked]
        if not rows.size:
            return
        reference = beliefs(rows)  # (R, G, n)
        stacked = np.stack([seat.rows_beliefs(rows) for seat in self.seats])  # (M, R, G, n)
        cells = np.broadcast_to(np.where(alive, ghosts, 0), stacked.shape[:-1])
        tv = tv_distance(stacked, reference[None])
        p_true, hit = prob_true(stacked, cells), argmax_hit(stacked, cells)
        for i, b in enumerate(rows.tolist()):
            self.turns[b].append((tv[:, i], p_true[:, i], hit[:, i], alive[i]))

    def end(self, b: int, k: int) -> None:
        turns = self.turns[b]
        self.turns[b] = []
        m, g = len(self.seats), self.num_ghosts
        if turns:
            tv, p_true, hit = (np.stack([t[j] for t in turns]) for j in range(3))  # (T, M, G)
            alive = np.stack([t[3] for t in turns])  # (T, G)
        else:
            tv = p_true = np.zeros((0, m, g))
            hit, alive = np.zeros((0, m, g), dtype=bool), np.zeros((0, g), dtype=bool)
        # Each turn's sum over its living ghosts, as one reduction of exactly those values.
        turn_tv = np.array([t[:, a].sum(axis=1) for t, a in zip(tv, alive)]).reshape(-1, m)
        watched = []
        for j, seat in enumerate(self.seats):
            if isinstance(seat, ModuleSeats):
                timed = seat.modules[b]
                assert isinstance(timed, Timed)
                seconds, updates = timed.seconds, timed.updates
            else:
                seconds, updates = float(self.seconds[j, b]), int(self.updates[j, b])
            watched.append(Watched(
                tv=tv[:, j][alive], p_true=p_true[:, j][alive], hit=hit[:, j][alive],
                turn_tv=turn_tv[:, j].copy(), seconds=seconds, updates=updates,
                resets=int(seat.stats(b).get("resets", 0))))
        self.records[k] = (alive.sum(axis=1).astype(np.int64), watched)


@dataclass(frozen=True)
class Plan:
    """What every game of a comparison needs (picklable, sent once to each worker)."""

    world: World
    specs: tuple[str, ...]
    defaults: dict[str, Any] = field(default_factory=dict)
    agent: str = "greedy"
    reference: str = REFERENCE
    batch: int = DEFAULT_BATCH
    step_timeout: float | None = None  # the guard's limit on a plug-in's call


def _build(plan: Plan, spec: str) -> InferenceModule:
    return ModuleSpec.parse(spec).build(step_timeout=plan.step_timeout, **plan.defaults)


def _module(plan: Plan, spec: str) -> Timed:
    return Timed(_build(plan, spec), spec)


def _extra(key: int, streams: Streams) -> np.random.Generator:
    """A watcher's stream: the game's extra stream ``key``."""
    return streams.extra(key)


def filter_work(world: World, games: int, filters: int = 1) -> float:
    """About the cells ``filters`` exact filters put through their steps in ``games`` games
    (what decides whether the compiled kernels pay for loading them)."""
    return games * filters * world.num_ghosts * world.board.n * min(world.max_moves, 100)


def play_compared(plan: Plan, seeds: Sequence[int]) -> list[SeedRecord]:
    """The reference games of ``seeds`` with every module watching, then each module driving;
    ``plan.batch`` games at a time (the records do not depend on it)."""
    seeds = list(seeds)
    with kernels.only_if_worth(filter_work(plan.world, len(seeds), len(plan.specs) + 1)):
        scorer = Scorer(plan, max(1, min(plan.batch, len(seeds))))

        def agent() -> Agent:
            return make_agent(plan.agent)

        reference = list(play_games(plan.world, lambda: _build(plan, plan.reference), agent,
                                    seeds, plan.batch, scorer))
        driven = {spec: reference if spec == plan.reference else
                  list(play_games(plan.world, partial(_build, plan, spec), agent, seeds,
                                  plan.batch))
                  for spec in plan.specs}
    records = []
    for k, (seed, ref) in enumerate(zip(seeds, reference)):
        turn_count, watched = scorer.records.pop(k)
        modules = [ModuleRecord(
            tv=w.tv, p_true=w.p_true, hit=w.hit, turn_tv=w.turn_tv, seconds=w.seconds,
            updates=w.updates, resets=w.resets, won=driven[spec][k].won,
            score=driven[spec][k].score, moves=driven[spec][k].moves,
        ) for spec, w in zip(plan.specs, watched)]
        records.append(SeedRecord(seed=seed, turn_count=turn_count, modules=modules,
                                  reference=ref))
    return records


_JOB: tuple[Callable[[Any, Any], Any], Any] | None = None


def _init_worker(job: Callable[[Any, Any], Any], plan: Any) -> None:
    global _JOB
    _JOB = (job, plan)


def _work(item: Any) -> tuple[Any, Any]:
    assert _JOB is not None, "worker not initialised"
    job, plan = _JOB
    return item, job(plan, item)


def map_seeds(job: Callable[[Any, Any], Any], plan: Any, seeds: Sequence[Any], workers: int = 1,
              on_game: Callable[[Any], None] | None = None) -> list[Any]:
    """``job(plan, seed)`` for every seed, in seed order, here or over ``workers`` processes.

    ``job`` must be a module-level function and ``plan`` picklable (sent once per worker);
    ``on_game`` is called in this process as each seed finishes (progress bars). Each result
    is a function of its seed, so the list does not depend on ``workers``. (A "seed" may be
    any hashable work item: :func:`map_chunks` sends tuples of seeds.)
    """
    if workers == 1:
        results = []
        for s in seeds:
            results.append(job(plan, s))
            if on_game:
                on_game(results[-1])
        return results
    by_seed: dict[Any, Any] = {}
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


def map_chunks(job: Callable[[Any, Sequence[int]], list[Any]], plan: Any, seeds: Sequence[int],
               workers: int = 1, on_game: Callable[[Any], None] | None = None,
               batch: int = DEFAULT_BATCH) -> list[Any]:
    """``job(plan, chunk)`` (one result per seed of the chunk, in order) over chunks of at most
    ``batch`` seeds, here or over ``workers`` processes (two chunks or more each, so that
    they finish together); the results in seed order. ``on_game`` hears each seed's result.
    A batched job's results do not depend on the chunks, so neither do these."""
    seeds = list(seeds)
    size = max(1, min(int(batch), -(-len(seeds) // (1 if workers == 1 else 2 * workers))))
    chunks = [tuple(seeds[i:i + size]) for i in range(0, len(seeds), size)]

    def heard(results: list[Any]) -> None:
        assert on_game is not None
        for result in results:
            on_game(result)

    done = map_seeds(job, plan, chunks, workers, heard if on_game else None)
    return [result for results in done for result in results]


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
    # spec -> each game's summed TV per turn, and each game's living ghosts per turn: the
    # error-over-turns plot's confidence bands (not in the JSON)
    turn_tv_by_game: dict[str, list[np.ndarray]] = field(default_factory=dict)
    turn_count_by_game: list[np.ndarray] = field(default_factory=list)

    def to_dict(self, timing: bool = True) -> dict[str, Any]:
        """A JSON-ready dict; ``timing=False`` leaves out machine-dependent figures."""
        out: dict[str, Any] = {"config": self.config, "modules": self.table(timing),
                               "error_by_turn": self.error_by_turn,
                               "ghosts_by_turn": self.ghosts_by_turn, "games": self.games}
        if timing:
            out["seconds"] = self.seconds
        return out



def _summarise(plan: Plan, records: list[SeedRecord], config: dict[str, Any],
               seconds: float) -> Comparison:
    turns = max((r.turn_count.size for r in records), default=0)
    counts = np.zeros(turns, dtype=np.int64)
    for r in records:
        counts[: r.turn_count.size] += r.turn_count
    summaries, curves, by_game, turn_by_game = [], {}, {}, {}
    for m, spec in enumerate(plan.specs):
        rows = [r.modules[m] for r in records]
        by_game[spec] = [float(x.tv.mean()) for x in rows if x.tv.size]
        turn_by_game[spec] = [x.turn_tv for x in rows]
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
                      tv_by_game=by_game, turn_tv_by_game=turn_by_game,
                      turn_count_by_game=[r.turn_count for r in records])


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
    on_game: Callable[[SeedRecord], None] | None = None,
    batch: int = DEFAULT_BATCH,
    step_timeout: float | None = None,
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
    batch : games played at once (chunks of seeds, each worker's); the results do not
        depend on it either (a game is the same in any batch).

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
    if batch < 1:
        raise GhostbustersError(f"batch must be at least 1 (got {batch})")
    plan = Plan(world, check_specs(specs, defaults, reference), defaults, agent, reference,
                int(batch), step_timeout)
    seeds = list(range(seed, seed + games))
    start = time.perf_counter()
    records = map_chunks(play_compared, plan, seeds, workers, on_game, batch)
    config = {
        "layout": world.board.name, "cells": world.n,
        "ghosts": [m.spec() for m in world.ghost_models], "sensor": world.sensor.spec(),
        "agent": agent, "games": games, "seed": seed, "max_moves": world.max_moves,
        "specs": list(plan.specs), "defaults": defaults, "reference": reference,
    }
    return _summarise(plan, records, config, time.perf_counter() - start)
