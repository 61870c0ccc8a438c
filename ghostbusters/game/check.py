"""The contract checker for inference modules: ``ghostbusters check SPEC``, in Python
:func:`check_inference` (in the spirit of Gymnasium's ``check_env``).

- :func:`check_inference` -- runs a module (any spec: built in, ``file.py:Class``, an entry
  point) through seeded hunts with captures, bust-mode probes (one on a ghost's own cell), a
  missed and a hit bust, and impossible evidence, and returns a :class:`CheckReport`.
- :class:`CheckReport` -- the violations, one line each.

What is checked, after every call: the beliefs' contract
(:func:`~ghostbusters.inference.guard.belief_violations`: shape, finite, non-negative, rows of
living ghosts sum to 1 within 1e-9, zero rows for captured ghosts, no probability on cells
the evidence rules out); that impossible evidence is counted in ``stats()["resets"]``; that
the same seed gives the same beliefs; and that the module changed none of the tables it was
handed, nor rebound an attribute of the world, board, models or sensor (the guard's
:class:`~ghostbusters.inference.guard.WorldSeal`, checked after every call and undone).
Exceptions of every type are violations too (with the method and the turn), as are
replaced SIGINT/SIGTERM handlers.
"""

from __future__ import annotations

import functools
import hashlib
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any, TypeVar, cast

import numpy as np

from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import Evidence
from ghostbusters.inference.base import InferenceModule
from ghostbusters.inference.exact import ExactInference
from ghostbusters.inference.guard import WorldSeal, as_beliefs, belief_violations, guarded_call
from ghostbusters.inference.spec import ModuleSpec
from ghostbusters.inference.wrapper import ModuleWrapper
from ghostbusters.world import World

#: The worlds of the checks: a hunt small enough for ``exact-joint``, and the bust room.
HUNT_WORLD = ("open:6x5:2", "clockwise", "sonar")
BUST_WORLD = ("room", "clockwise", "colour")
#: The most violations reported per check.
MAX_LINES = 20


@dataclass
class CheckReport:
    """What :func:`check_inference` found: one line per kind of violation and scenario (the
    first time it happened, and how many more times it did)."""

    spec: str
    steps: int = 0
    _first: dict[str, str] = field(default_factory=dict)
    _count: dict[str, int] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self._first

    def add(self, line: str) -> None:
        # Same scenario, same kind (numbers aside): one line, counted.
        scenario, _, problem = line.partition(": ")
        key = scenario.split(" seed ")[0] + ": " + re.sub(r"[-+]?\d[\d.,e+-]*", "#", problem)
        if key not in self._first and len(self._first) < MAX_LINES:
            self._first[key], self._count[key] = line, 0
        elif key in self._first:
            self._count[key] += 1

    @property
    def violations(self) -> list[str]:
        return [line + (f" (and {self._count[k]} more like it)" if self._count[k] else "")
                for k, line in self._first.items()]


class _StopScenario(Exception):  # noqa: N818 -- control flow, not an error
    """Ends one scenario after its first exception."""


T = TypeVar("T")


class _Runner(ModuleWrapper):
    """Wraps a module and checks it after every call of the protocol (``initialize``,
    ``elapse``, ``observe``, so ``update`` too); :meth:`call` checks any other call.

    ``world`` is the one the beliefs are checked against (default: the one initialised).
    """

    def __init__(self, inner: InferenceModule, report: CheckReport | None = None,
                 scenario: str = "check", world: World | None = None,
                 step_timeout: float | None = None) -> None:
        super().__init__(inner)
        self.step_timeout = step_timeout  # seconds a call may take (``None``: no limit)
        self.report = report if report is not None else CheckReport(self.name)
        self.scenario, self.expected = scenario, world
        self.trace: list[np.ndarray] = []
        # The worlds are shared by every scenario: kept intact (sealed when first known).
        self.seal: WorldSeal | None = WorldSeal(world) if world is not None else None

    def call(self, method: str, fn: Callable[[], object],
             evidence: Evidence | Callable[[], Evidence | None] | None) -> None:
        """Call ``fn``, then check the beliefs against ``evidence`` (or what it returns after
        the call: bust mode makes its evidence inside ``fn``)."""
        def run() -> tuple[Evidence | None, np.ndarray | str]:
            fn()
            made = evidence() if callable(evidence) else evidence
            return made, as_beliefs(self.inner.beliefs)

        # The guard's own call: every exception type, a changed world, a replaced handler.
        problem, value = self._guarded(method, run)
        if problem is not None:
            turn = "" if not isinstance(evidence, Evidence) else f", turn {evidence.turn}"
            self.report.add(f"{self.scenario}: {method}{turn} {problem}")
            raise _StopScenario
        seen, beliefs = value
        turn = "" if seen is None else f", turn {seen.turn}"
        self.report.steps += 1
        observed = method != "elapse"
        world = self.expected if self.expected is not None else self.world
        problems = [beliefs] if isinstance(beliefs, str) else belief_violations(
            beliefs, seen, world.num_ghosts, world.n, observed and seen is not None)
        for line in problems:
            self.report.add(f"{self.scenario}: after {method}{turn}: {line}")
        self.trace.append(np.full(1, np.nan) if isinstance(beliefs, str) else beliefs)

    def counted_resets(self) -> int:
        """``stats()["resets"]`` (guarded like every call; a broken ``stats`` is reported)."""
        problem, value = self._guarded("stats", lambda: int(self.inner.stats().get("resets", 0)))
        if problem is not None:
            self.report.add(f"{self.scenario}: stats() {problem}")
            raise _StopScenario
        return cast(int, value)

    def _guarded(self, method: str, fn: Callable[[], T]) -> tuple[str | None, Any]:
        """:func:`guarded_call` with this check's time limit ("took longer than ..." when hit)."""
        limit = self.step_timeout

        def late() -> str:
            return f"{self.report.spec}: {self.scenario}: {method} took longer than {limit:g} s"

        problem, value = guarded_call(fn, limit, self.seal, late)
        if problem == "timeout":
            problem = f"took longer than {limit:g} s (--step-timeout)"
        return problem, value

    def initialize(self, world: World, rng: np.random.Generator) -> None:
        if self.seal is None:
            self.seal = WorldSeal(world)
        self.call("initialize", functools.partial(super().initialize, world, rng), None)

    def observe(self, evidence: Evidence) -> None:
        evidence = evidence.sealed()  # the module may not write the game's evidence
        self.call("observe", functools.partial(super().observe, evidence), evidence)

    def elapse(self, evidence: Evidence) -> None:
        evidence = evidence.sealed()
        self.call("elapse", functools.partial(super().elapse, evidence), evidence)


def _hunt_evidence(world: World, seed: int, turns: int) -> Iterator[Evidence]:
    """The evidence of a seeded hunt, Pacman driven by greedy + exact (so ghosts get caught)."""
    from ghostbusters.game.agents import make_agent
    from ghostbusters.game.loop import GameSession, Hunter

    session = GameSession(world, Hunter(ExactInference(), make_agent("greedy")), seed=seed)
    yield session.start().evidence
    while not session.over and session.game.turn < turns:
        yield session.advance().evidence


def _hunt(report: CheckReport, spec: ModuleSpec, world: World, seed: int,
          step_timeout: float | None = None) -> list[np.ndarray]:
    runner = _Runner(spec.build(guard=False), report, f"hunt seed {seed}",
                     step_timeout=step_timeout)
    try:
        runner.initialize(world, np.random.default_rng(seed))
        for ev in _hunt_evidence(world, seed, 60):
            runner.update(ev)
    except _StopScenario:
        pass
    return runner.trace


def _impossible(report: CheckReport, spec: ModuleSpec, world: World,
                step_timeout: float | None = None) -> None:
    """A reading no cell can produce, then one more turn: the beliefs must reset, counted."""
    runner = _Runner(spec.build(guard=False), report, "impossible evidence",
                     step_timeout=step_timeout)
    board, sensor = world.board, world.sensor
    g = world.num_ghosts
    try:
        runner.initialize(world, np.random.default_rng(0))
        first = next(_hunt_evidence(world, 0, 0))
        runner.update(first)
        before = runner.counted_resets()
        bad = Evidence.hunt(board, sensor, 1, cast(int, first.pacman),  # a hunt's: his cell
                            np.full(g, sensor.readings_on(board)), np.zeros(g, dtype=bool))
        runner.update(bad)
        if runner.counted_resets() <= before:
            report.add("impossible evidence: stats()['resets'] did not count the reset")
    except _StopScenario:
        pass


def _bust(report: CheckReport, spec: ModuleSpec, world: World, seed: int,
          step_timeout: float | None = None) -> None:
    """Probes (one on a ghost's own cell), waits, a missed bust and a hit bust."""
    from ghostbusters.game.bust import BustGame

    # Bust mode's actions are not the hunt's turns (a probe is elapse + observe with two
    # evidences, a bust an observe alone): the runner checks each action, on the module.
    runner = _Runner(spec.build(guard=False), report, f"bust seed {seed}", world, step_timeout)
    made: list[BustGame] = []
    try:
        # initialize and the first time step
        runner.call("initialize + elapse",
                    lambda: made.append(BustGame(world, runner.inner, seed)),
                    lambda: made[0].evidence)
        game = made[0]
        latest = lambda: game.evidence  # noqa: E731
        rng = np.random.default_rng(seed)
        n = world.n
        for step in range(12):
            if step == 3:
                action, cell = "wait", 0
            elif step == 5:
                action, cell = "probe", int(game.ghosts[game.ghosts >= 0][0])  # its own cell
            elif step == 7:
                empty = np.setdiff1d(np.arange(n), game.ghosts)
                action, cell = "bust", int(empty[0])  # a miss
            elif step == 10:
                action, cell = "bust", int(game.ghosts[game.ghosts >= 0][0])  # a hit
            else:
                action, cell = "probe", int(rng.integers(n))
            if action == "wait":
                runner.call("elapse", game.wait, latest)
            elif action == "probe":
                runner.call("elapse + observe (probe)", functools.partial(game.probe, cell), latest)
            else:
                runner.call("observe (bust)", functools.partial(game.bust, cell), latest)
            if game.over:
                break
    except _StopScenario:
        pass
    except GhostbustersError as exc:
        report.add(f"bust seed {seed}: {exc}")


def _digest(world: World) -> str:
    """A hash of every table handed to a module (to see that none was changed)."""
    h = hashlib.sha256()
    board = world.board
    for a in (board.walls, board.xy, board.neighbours, board.region, board.index_grid,
              world.sensor.table(board)):
        h.update(np.ascontiguousarray(a).tobytes())
    for model in world.ghost_models:
        t = model.table(board)
        for a in (t.succ, t.probs, t.pred, t.pred_probs, t.cdf):
            h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def check_inference(spec: str | ModuleSpec, seeds: tuple[int, ...] = (0, 1),
                    step_timeout: float | None = None) -> CheckReport:
    """Run the module named by ``spec`` through the checks (see the module docstring); a call
    longer than ``step_timeout`` seconds is a violation (``None``: no limit).

    Raises :class:`~ghostbusters.errors.GhostbustersError` only when ``spec`` names no
    module; everything the module does wrong is in the report.
    """
    parsed = ModuleSpec.parse(spec)
    report = CheckReport(parsed.text)
    hunt = World.from_spec(*HUNT_WORLD)
    bust = World.from_spec(*BUST_WORLD)
    digests = (_digest(hunt), _digest(bust))
    for seed in seeds:
        first = _hunt(report, parsed, hunt, seed, step_timeout)
        again = _hunt(CheckReport(parsed.text), parsed, hunt, seed, step_timeout)
        if len(first) != len(again) or any(
                a.shape != b.shape or not np.array_equal(a, b, equal_nan=True)
                for a, b in zip(first, again)):
            report.add(f"hunt seed {seed}: the same seed gave different beliefs (use only "
                       "the rng given to initialize)")
        _bust(report, parsed, bust, seed, step_timeout)
    _impossible(report, parsed, hunt, step_timeout)
    if (_digest(hunt), _digest(bust)) != digests:
        report.add("the module changed the board's, the models' or the sensor's tables")
    return report
