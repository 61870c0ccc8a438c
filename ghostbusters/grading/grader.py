"""The grader: questions made of TOML cases, each run side by side with a reference.

The map of this module
----------------------
- :func:`build_world` -- a case's board, the ghost models the filter is told, the models that
  really move the ghosts, and the sensor.
- :func:`make_scenario` -- the calls a belief case makes: a seeded game is played (Pacman
  moved by the case's ``agent``, never by the student) and its observations become
  ``observe`` and/or ``elapse`` calls, as the case's ``feed`` says.
- :func:`stream_key` / :func:`student_seed` -- the student's random stream: seeded with a
  keyed hash of the case's (or game's) seed under a secret drawn once per grading run, so
  nothing in the worker tells it the game's seed (from which the world's streams come).
- :func:`run_calls` -- feed a scenario to an inference module, recording beliefs after the
  calls that are checked. The reference runs here, in the grader's process; the student's
  class runs in the worker via :func:`student_beliefs` / :func:`student_games`.
- :func:`check_beliefs` -- the garbage test (shape, NaN, negative, not summing to 1).
- :func:`compare_l2`, :func:`compare_tv` -- the step-by-step comparisons; a miss names the
  step, the ghost and the cell where the beliefs differ most, with both values.
- :func:`grade` -- run the chosen questions against a student's file; returns a
  :class:`GradeReport` (what :mod:`ghostbusters.grading.report` prints and writes).

What the student's classes get
------------------------------
``ExactInference`` and ``ParticleFilter`` are :class:`~ghostbusters.inference.GhostInference`
classes (one per ghost, wrapped by :class:`~ghostbusters.inference.base.PerGhost`);
``JointParticleFilter`` is an :class:`~ghostbusters.inference.InferenceModule`. Observe-only
cases (``feed = "observe"``) call only ``observe``, as if the ghosts stood still between
readings; elapse-only cases call only ``elapse``; ``both`` is a real game and checks what
Pacman sees after each reading.
"""

from __future__ import annotations

import contextlib
import hashlib
import secrets
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np

from ghostbusters.analysis.metrics import tv_distance
from ghostbusters.board import Board, load_layout, parse_layout
from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import Evidence
from ghostbusters.files import check_input
from ghostbusters.game.agents import make_agent
from ghostbusters.game.loop import GameSession, Hunter
from ghostbusters.grading.cases import Case, Question, load_questions
from ghostbusters.grading.runner import CaseFailed, StudentRunner
from ghostbusters.grading.sandbox import Limits
from ghostbusters.grading.worker import read_beliefs
from ghostbusters.inference.base import InferenceModule, PerGhost
from ghostbusters.inference.exact import ExactInference
from ghostbusters.inference.spec import make_inference
from ghostbusters.models.ghosts import GhostModel, make_ghost_model
from ghostbusters.models.sensors import Sensor, make_sensor
from ghostbusters.world import World

#: How far a belief's sum may be from 1 (the student template states it).
SUM_TOLERANCE = 1e-6
#: How far below 0 a belief's entry may be (rounding; the student template states it).
NEGATIVE_TOLERANCE = 1e-12
#: The most calls, and bytes of beliefs, in one round trip to the worker.
BATCH_CALLS, BATCH_BYTES = 64, 8 << 20
#: The reason given for the cases left when grading is interrupted.
NOT_RUN = "not run: grading was interrupted"
#: Calls are ("observe" | "elapse", Evidence).
Call = tuple[str, Evidence]


class CheckError(Exception):
    """A test failure with a plain reason (reported without a traceback summary)."""

    plain = True


# -- the world and the scenario -------------------------------------------------------------
def _models(spec: str, count: int, where: str) -> list[GhostModel]:
    specs = [s for s in spec.split(";") if s.strip()]
    if len(specs) not in (1, count):
        raise GhostbustersError(f"{where}: {len(specs)} ghost models for {count} ghosts")
    models = [make_ghost_model(s) for s in specs]
    return models * count if len(models) == 1 else models


def build_world(case: Case) -> tuple[Board, list[GhostModel], list[GhostModel], Sensor]:
    """The board, the filter's ghost models, the world's ghost models, the sensor."""
    where = f"{case.source}: case {case.number}"
    try:
        board = (parse_layout(case.map, source=where, name=f"{case.question}.{case.number}")
                 if case.map is not None else load_layout(case.layout or ""))
        if case.num_ghosts > len(board.ghost_starts):
            raise GhostbustersError(f"{where}: the map has {len(board.ghost_starts)} ghost "
                                    f"starts, the case asks for {case.num_ghosts}")
        told = _models(case.ghosts, case.num_ghosts, where)
        world = _models(case.world_ghosts, case.num_ghosts, where) if case.world_ghosts else told
        sensor = make_sensor(case.sensor)
    except GhostbustersError as exc:
        raise GhostbustersError(f"{where}: {exc}") from None
    return board, told, world, sensor


def world_message(board: Board, told: Sequence[GhostModel], sensor: Sensor) -> dict[str, Any]:
    """The world as the worker gets it: plain data (map text, model and sensor specs)."""
    return World(board, tuple(told), sensor).to_plain()


def record_game(case: Case, board: Board, world_models: Sequence[GhostModel],
                sensor: Sensor) -> list[Evidence]:
    """The evidence of the case's seeded game (Pacman moved by ``case.agent``)."""
    hunter = Hunter(ExactInference(), make_agent(case.agent))
    world = World(board, tuple(world_models), sensor, max(case.moves, 1))
    session = GameSession(world, hunter, seed=case.seed)
    observations = [session.start().evidence]
    while not session.over and len(observations) <= case.moves:
        observations.append(session.advance().evidence)
    return observations


@dataclass(frozen=True)
class Scenario:
    """The calls of a belief case, and after which of them beliefs are checked."""

    calls: tuple[Call, ...]
    checked: tuple[bool, ...]
    check_initial: bool


def make_scenario(case: Case, observations: Sequence[Evidence]) -> Scenario:
    """Turn a game's observations into calls, following ``case.feed``."""
    if case.feed == "init":
        return Scenario((), (), True)
    if case.feed == "observe":
        calls = tuple(("observe", o) for o in observations)
        return Scenario(calls, (True,) * len(calls), False)
    if case.feed == "elapse":
        calls = tuple(("elapse", o) for o in observations[1:])
        return Scenario(calls, (True,) * len(calls), False)
    calls_list: list[Call] = [("observe", observations[0])]
    checked = [True]
    for o in observations[1:]:
        calls_list += [("elapse", o), ("observe", o)]
        checked += [False, True]
    return Scenario(tuple(calls_list), tuple(checked), False)


def living_per_check(scenario: Scenario, num_ghosts: int) -> list[np.ndarray]:
    """(G,) bool per checked step: ghosts not yet reported captured by an ``observe``."""
    alive = np.ones(num_ghosts, dtype=bool)
    out = [alive.copy()] if scenario.check_initial else []
    for (kind, obs), check in zip(scenario.calls, scenario.checked):
        if kind == "observe":
            alive &= ~obs.captured
        if check:
            out.append(alive.copy())
    return out


def stream_key() -> bytes:
    """A fresh secret for one grading run: the key of every student stream (never sent)."""
    return secrets.token_bytes(32)


def student_seed(key: bytes, seed: int) -> int:
    """The seed of the student's stream for the case (or game) seed ``seed``: a keyed hash
    (BLAKE2b, 128 bits), so nothing the student's code holds (its generator's
    ``seed_seq.entropy``) tells it the game's seed, from which the world's own streams -- the
    ghosts' moves and the readings -- are drawn."""
    digest = hashlib.blake2b(str(int(seed)).encode(), key=key, digest_size=16).digest()
    return int.from_bytes(digest, "big")


def student_rng(seed: int) -> np.random.Generator:
    """The student's randomness from its seed (:func:`student_seed`); the worker makes the
    same one from the seed it is sent, and the reference runs on it too."""
    return np.random.default_rng([seed, 1])


Read = tuple[np.ndarray, np.ndarray]  # (G, n) beliefs, (G,) which rows are present


def _read_local(module: InferenceModule) -> Read:
    beliefs, present = read_beliefs(module, module.num_ghosts, module.board.n)
    return beliefs, np.array(present, dtype=bool)


def run_calls(module: InferenceModule, board: Board, models: Sequence[GhostModel],
              sensor: Sensor, rng: np.random.Generator, scenario: Scenario) -> list[Read]:
    """Initialise a (reference) module in this process, make the scenario's calls, and read
    the beliefs where checked."""
    module.initialize(World(board, tuple(models), sensor), rng)
    out = [_read_local(module)] if scenario.check_initial else []
    for (kind, obs), check in zip(scenario.calls, scenario.checked):
        if kind == "observe":
            module.observe(obs)
        else:
            module.elapse(obs)
        if check:
            out.append(_read_local(module))
    return out


def start_message(case: Case, world: dict[str, Any], seed: int) -> dict[str, Any]:
    """``start``: ``seed`` is the student's stream's (:func:`student_seed`), not the game's."""
    return {"op": "start", "class": case.student, "options": dict(case.options),
            "world": world, "seed": int(seed)}


def student_beliefs(runner: StudentRunner, case: Case, world: dict[str, Any],
                    scenario: Scenario, shape: tuple[int, int], seed: int) -> list[Read]:
    """Run the scenario in the worker (in a few batches), the student's stream from ``seed``;
    the beliefs at the checked steps."""
    try:
        runner.call(start_message(case, world, seed))
    except CaseFailed as exc:
        raise CaseFailed(f"turn 0, in initialize: {exc.reason}", exc.output) from None
    calls: list[dict[str, Any]] = [{"op": "read", "read": True}] if scenario.check_initial else []
    calls += [{"op": kind, "evidence": obs.to_plain(), "read": check}
              for (kind, obs), check in zip(scenario.calls, scenario.checked)]
    out: list[Read] = []
    # batches small enough for the wire's caps, whatever the case's length and board
    per_batch = max(1, min(BATCH_CALLS, BATCH_BYTES // (8 * shape[0] * shape[1])))
    for start in range(0, len(calls), per_batch):
        chunk = calls[start:start + per_batch]
        reads = sum(1 for c in chunk if c["read"])
        try:
            reply = runner.call({"op": "batch", "calls": chunk}, reads, shape)
        except CaseFailed as exc:  # say which turn and call it was
            c = chunk[exc.call] if exc.call is not None and 0 <= exc.call < len(chunk) else None
            if c is not None and c["op"] != "read":
                raise CaseFailed(f"turn {c['evidence']['turn']}{exc.ghost_part}, in {c['op']}: "
                                 f"{exc.reason}", exc.output) from None
            raise
        if reads:
            assert reply.beliefs is not None and reply.present is not None
            out += list(zip(reply.beliefs, reply.present))
    return out


class RemoteModule(InferenceModule):
    """The student's module as the grader's game sees it: every call goes to the worker, the
    beliefs come back checked. The game, the agent and the true ghosts stay in the grader.

    Not a :class:`~ghostbusters.inference.wrapper.ModuleWrapper`: the module it stands for
    lives in the worker, so there is nothing here to unwrap. ``update`` is one round trip a
    turn (the elapse, unless first, rides with the observe); ``elapse`` and ``observe`` alone
    are one each.
    """

    def __init__(self, runner: StudentRunner, case: Case, world: dict[str, Any],
                 seed: int, told: Sequence[GhostModel], key: bytes) -> None:
        self.runner, self.case, self.plain_world, self.seed = runner, case, world, seed
        self.stream_seed = student_seed(key, seed)
        self.told = list(told)
        self._beliefs: np.ndarray | None = None

    def initialize(self, world: World, rng: np.random.Generator) -> None:
        super().initialize(world.with_models(self.told), rng)  # the models the case tells it
        try:
            self.runner.call(start_message(self.case, self.plain_world, self.stream_seed))
        except CaseFailed as exc:
            raise CaseFailed(f"game seed {self.seed}, turn 0, in initialize: {exc.reason}",
                             exc.output) from None

    def update(self, evidence: Evidence) -> None:
        first = [] if evidence.turn == 0 else [_remote_call("elapse", evidence, read=False)]
        self._send(first + [_remote_call("observe", evidence, read=True)], evidence)

    def observe(self, observation: Evidence) -> None:
        self._send([_remote_call("observe", observation, read=True)], observation)

    def elapse(self, observation: Evidence) -> None:
        self._send([_remote_call("elapse", observation, read=False)], observation)

    def _send(self, calls: list[dict[str, Any]], observation: Evidence) -> None:
        reads = sum(bool(c["read"]) for c in calls)
        try:
            reply = self.runner.call({"op": "batch", "calls": calls}, reads,
                                     (self.num_ghosts, self.board.n))
        except CaseFailed as exc:
            op = calls[exc.call]["op"] if exc.call is not None and exc.call < len(calls) else ""
            raise CaseFailed(f"game seed {self.seed}, turn {observation.turn}{exc.ghost_part}"
                             f"{', in ' + op if op else ''}: {exc.reason}", exc.output) from None
        if not reads:
            return
        assert reply.beliefs is not None and reply.present is not None
        checked = check_beliefs(reply.beliefs[0], reply.present[0], ~observation.captured,
                                joint=self.case.student == "JointParticleFilter")
        if isinstance(checked, str):
            raise CaseFailed(f"{checked} [map {map_name(self.case)}, game seed {self.seed}, "
                             f"turn {observation.turn}]")
        self._beliefs = checked

    @property
    def beliefs(self) -> np.ndarray:
        assert self._beliefs is not None
        return self._beliefs


def _remote_call(op: str, evidence: Evidence, read: bool) -> dict[str, Any]:
    return {"op": op, "evidence": evidence.to_plain(), "read": read}


# -- checks ---------------------------------------------------------------------------------
def check_beliefs(beliefs: np.ndarray, present: np.ndarray, alive: np.ndarray,
                  joint: bool) -> np.ndarray | str:
    """The ``(G, n)`` beliefs, or a reason they are garbage (ghosts numbered from 1)."""
    out = np.zeros_like(beliefs)
    for g in range(beliefs.shape[0]):
        who = f"ghost {g + 1}"
        if not present[g]:
            if alive[g]:
                return f"{who}: no belief for a living ghost"
            continue
        b = beliefs[g]
        if not np.isfinite(b).all():
            return f"{who}: belief holds NaN or infinity"
        if (b < -NEGATIVE_TOLERANCE).any():
            return f"{who}: belief has a negative entry ({b.min():.3g})"
        total = float(b.sum())
        if alive[g] and abs(total - 1.0) > SUM_TOLERANCE:
            return f"{who}: belief sums to {total:.6g}, not 1"
        if not alive[g] and joint and total != 0.0:
            return f"{who}: captured, but its row of beliefs is not all zeros"
        out[g] = b
    return out


def map_name(case: Case) -> str:
    """The case's map as a person would look it up."""
    return case.layout if case.layout is not None else \
        f"the inline map of {case.source} case {case.number}"


def _where(board: Board, cell: int) -> str:
    x, y = board.cell(cell)
    return f"({x},{y})"


def _step_name(scenario: Scenario, k: int) -> str:
    if scenario.check_initial and k == 0:
        return "turn 0, after initialize"
    idx = [i for i, c in enumerate(scenario.checked) if c][k - int(scenario.check_initial)]
    kind, obs = scenario.calls[idx]
    return f"turn {obs.turn}, after {kind}"


def _largest_difference(board: Board, yours: np.ndarray, reference: np.ndarray) -> str:
    """Where two beliefs of one ghost differ most: ``at (x,y) the reference has .., yours ..``."""
    worst = int(np.argmax(np.abs(yours - reference)))
    return (f"at {_where(board, worst)} the reference has {reference[worst]:.4f}, "
            f"yours {yours[worst]:.4f}")


def compare_l2(student: list[np.ndarray], reference: list[np.ndarray], alive: list[np.ndarray],
               tolerance: float, scenario: Scenario, board: Board) -> str | None:
    """None when every checked step is within ``tolerance`` (L2), else the first miss."""
    for k, (s, r, a) in enumerate(zip(student, reference, alive)):
        for g in np.flatnonzero(a):
            d = float(np.linalg.norm(s[g] - r[g]))
            if d > tolerance:
                return (f"{_step_name(scenario, k)}, ghost {g + 1}: L2 distance {d:.3g} > "
                        f"{tolerance:g}; {_largest_difference(board, s[g], r[g])}")
    return None


def tv_distances(student: list[np.ndarray], exact: list[np.ndarray],
                 alive: list[np.ndarray]) -> np.ndarray:
    """Total-variation distance per checked step and living ghost (flattened)."""
    out = [tv_distance(s[a], e[a]) for s, e, a in zip(student, exact, alive)]
    return np.concatenate(out) if out else np.zeros(0)


def compare_tv(student: list[np.ndarray], exact: list[np.ndarray], alive: list[np.ndarray],
               case: Case, scenario: Scenario, board: Board) -> str | None:
    """None when TV is within ``tv_step`` at every step and ``tv_mean`` on average; else the
    miss, with where the beliefs differ most (the step, the ghost, the cell, both values)."""
    assert case.tv_step is not None and case.tv_mean is not None
    for k, (s, e, a) in enumerate(zip(student, exact, alive)):
        for g in np.flatnonzero(a):
            d = float(tv_distance(s[g], e[g]))
            if d > case.tv_step:
                return (f"{_step_name(scenario, k)}, ghost {g + 1}: total-variation distance "
                        f"to exact beliefs {d:.3f} > {case.tv_step:g}; "
                        f"{_largest_difference(board, s[g], e[g])}")
    tv = tv_distances(student, exact, alive)
    if tv.size and tv.mean() > case.tv_mean:
        # the step and ghost of the largest single difference, over every step and ghost
        k, g = max(((k, g) for k, a in enumerate(alive) for g in np.flatnonzero(a)),
                   key=lambda kg: float(np.abs(student[kg[0]][kg[1]]
                                               - exact[kg[0]][kg[1]]).max()))
        return (f"every turn, every ghost: mean total-variation distance to exact beliefs "
                f"{tv.mean():.4f} > {case.tv_mean:g} over {tv.size} steps; they differ most "
                f"at {_step_name(scenario, k)}, ghost {g + 1}: "
                f"{_largest_difference(board, student[k][g], exact[k][g])}")
    return None


# -- grading --------------------------------------------------------------------------------
@dataclass(frozen=True)
class CaseResult:
    """How one case went (``where`` says how to find it again: map and seed)."""

    case: Case
    passed: bool
    message: str
    output: str = ""
    seconds: float = 0.0
    where: str = ""

    @property
    def score(self) -> float:
        return self.case.points if self.passed else 0.0


@dataclass
class GradeReport:
    """Every case's result, by question."""

    path: str
    questions: list[Question]
    results: list[CaseResult] = field(default_factory=list)
    import_error: str | None = None
    seconds: float = 0.0
    #: True when grading stopped early (Ctrl-C, SIGTERM, SIGHUP); the cases not run then
    #: fail with that reason.
    interrupted: bool = False
    #: A grader-side error that stopped grading (the cases not run fail with it).
    error: str | None = None
    #: The sandbox layers that held on this machine, and those that did not.
    sandbox: tuple[list[str], list[str]] | None = None
    #: ``--cases DIR`` when the cases are not the shipped ones.
    cases_dir: str | None = None
    #: ``--add-cases DIR`` folders: questions added to those.
    more_cases: tuple[str, ...] = ()

    @property
    def score(self) -> float:
        return sum(r.score for r in self.results)

    @property
    def max_score(self) -> float:
        return sum(q.points for q in self.questions)

    @property
    def full_marks(self) -> bool:
        return all(r.passed for r in self.results) and len(self.results) == sum(
            len(q.cases) for q in self.questions)

    def question_score(self, qid: str) -> float:
        return sum(r.score for r in self.results if r.case.question == qid)


def _reference(case: Case) -> InferenceModule:
    """The reference module: the same kind of filter for ``l2``, exact beliefs for ``tv``."""
    options = case.options if case.compare == "l2" else {}
    try:
        return make_inference(case.reference, **options)
    except GhostbustersError as exc:
        raise CheckError(f"cannot grade: reference {case.reference!r} unavailable ({exc})") from None


def _beliefs_case(case: Case, runner: StudentRunner, key: bytes) -> tuple[bool, str]:
    board, told, world_models, sensor = build_world(case)
    scenario = make_scenario(case, record_game(case, board, world_models, sensor))
    alive = living_per_check(scenario, len(told))
    joint = case.student == "JointParticleFilter"
    ref_module = _reference(case)
    seed = student_seed(key, case.seed)
    reference = [check_beliefs(b, p, a, joint=not isinstance(ref_module, PerGhost))
                 for (b, p), a in zip(run_calls(ref_module, board, told, sensor,
                                                student_rng(seed), scenario), alive)]
    problems = [r for r in reference if isinstance(r, str)]
    if problems:  # the project's own module misbehaved: never the student's fault
        raise CheckError(f"cannot grade: the reference {case.reference} gave bad beliefs "
                         f"({problems[0]})")
    expected = cast("list[np.ndarray]", reference)  # every entry an array: no problems
    runner.begin_case()  # the student's clock starts here
    student: list[np.ndarray] = []
    for k, (b, p) in enumerate(student_beliefs(runner, case, world_message(board, told, sensor),
                                               scenario, (len(told), board.n), seed)):
        checked = check_beliefs(b, p, alive[k], joint)
        if isinstance(checked, str):
            raise CaseFailed(f"{_step_name(scenario, k)}: {checked}")
        student.append(checked)
    if case.compare == "l2":
        miss = compare_l2(student, expected, alive, case.tolerance, scenario, board)
        detail = f"{len(student)} steps within L2 {case.tolerance:g} of the reference"
    else:
        miss = compare_tv(student, expected, alive, case, scenario, board)
        tv = tv_distances(student, expected, alive)
        detail = (f"{len(student)} steps; total-variation distance to exact: max "
                  f"{tv.max() if tv.size else 0:.3f} (<= {case.tv_step:g}), mean "
                  f"{tv.mean() if tv.size else 0:.4f} (<= {case.tv_mean:g})")
        if miss and case.calibration:
            miss += f" [bound: {case.calibration}]"
    return miss is None, miss or detail


def _game_case(case: Case, runner: StudentRunner, key: bytes) -> tuple[bool, str]:
    board, told, world_models, sensor = build_world(case)
    world = world_message(board, told, sensor)
    runner.begin_case()
    results = []
    for seed in range(case.seed, case.seed + case.games):
        # The grader plays the game: the worker only gets each turn's evidence.
        hunter = Hunter(RemoteModule(runner, case, world, seed, told, key),
                        make_agent(case.agent))
        session = GameSession(World(board, tuple(world_models), sensor, max(case.moves, 1)),
                              hunter, seed=seed)
        session.start()
        while not session.over:
            session.advance()
        assert session.result is not None
        results.append(session.result)
    wins = sum(1 for r in results if r.won)
    mean = float(np.mean([r.score for r in results]))
    detail = (f"{wins}/{case.games} games won (need {case.min_wins}), mean score {mean:.1f} "
              f"(need {case.min_mean_score:g})")
    return wins >= case.min_wins and mean >= case.min_mean_score, detail


def run_case(case: Case, runner: StudentRunner, key: bytes | None = None) -> CaseResult:
    """Grade one case with the student's worker, its streams keyed with ``key`` (the run's
    :func:`stream_key`; a fresh one when None). A failure of the student's code is a failed
    case; an error of the grader's own propagates."""
    key = stream_key() if key is None else key
    clock = time.perf_counter()
    where = f"map {map_name(case)}, seed {case.seed}"
    output = ""
    try:
        passed, message = (_beliefs_case if case.kind == "beliefs" else _game_case)(case, runner,
                                                                                     key)
    except (CheckError, CaseFailed) as exc:
        passed, message = False, str(exc)
        output = getattr(exc, "output", "")
    finally:
        output = runner.end_case() or output
    return CaseResult(case, passed, message, output, time.perf_counter() - clock, where)


def select_questions(questions: dict[str, Question], wanted: Iterable[str] | None
                     ) -> list[Question]:
    """The questions named in ``wanted`` (all when None), or a one-line error."""
    if wanted is None:
        return list(questions.values())
    names = [w.strip() for w in wanted if w.strip()]
    unknown = [w for w in names if w not in questions]
    if unknown or not names:
        raise GhostbustersError(f"unknown question {', '.join(unknown) or '(none given)'}; "
                                f"choose from {', '.join(questions)}")
    return [questions[q] for q in questions if q in names]


def check_student_path(path: str | Path) -> Path:
    """The student's file as a Path, or a one-line error."""
    p = check_input(path)
    if p.suffix != ".py":
        raise GhostbustersError(f"{p}: not a Python file (.py)")
    return p


class Interrupted(BaseException):  # noqa: N818 -- like KeyboardInterrupt
    """SIGTERM or SIGHUP while grading."""


@contextlib.contextmanager
def interrupt_on_signals() -> Iterator[None]:
    """SIGTERM and SIGHUP stop grading as Ctrl-C does (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum: int, frame: Any) -> None:
        raise Interrupted(signal.Signals(signum).name)

    previous = {s: signal.signal(s, stop) for s in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def grade(path: str | Path, questions: Iterable[str] | None = None, timeout: float = 20.0,
          folder: Path | None = None,
          progress: Callable[[CaseResult], None] | None = None,
          memory_mb: int = 4096, hide: tuple[Path, ...] = (),
          namespaces: bool = True, total_timeout: float | None = None,
          more: tuple[Path, ...] = ()) -> GradeReport:
    """Grade the student's file on the chosen questions.

    Parameters
    ----------
    path : the student's ``.py`` file.
    questions : question ids (default all).
    timeout : seconds per case (the worker's start-up and the file's import not counted).
    folder : a folder of case files instead of the shipped ones (hidden from the worker).
    more : folders of more question files, graded with those (hidden from the worker too).
    progress : called with each case's result as it is known.
    memory_mb : the memory of the whole submission, every process together.
    hide : more folders the worker must not see.
    namespaces : isolate the worker in namespaces where the kernel allows it (False tests the
        fallback).
    total_timeout : seconds for the whole run (None: no budget); the cases left when it is
        used up fail with that reason.

    Returns
    -------
    The report, always, with every student process gone. After Ctrl-C, SIGTERM or SIGHUP it
    has ``interrupted`` set, and after a grader-side error ``error``; the cases not graded
    then fail with the reason, so the caller can still print the summary and write the JSON.
    """
    p = check_student_path(path)
    chosen = select_questions(load_questions(folder, more), questions)
    report = GradeReport(path=str(p), questions=chosen,
                         cases_dir=str(folder) if folder is not None else None,
                         more_cases=tuple(str(m) for m in more))
    clock = time.perf_counter()
    cases = [c for q in chosen for c in q.cases]
    limits = Limits(memory_mb=memory_mb,
                    cpu_seconds=int(timeout * (len(cases) + 2)) + 10)
    stopped = ""
    key = stream_key()  # one secret per run, never sent to the worker
    with interrupt_on_signals():
        runner = StudentRunner(p, timeout=timeout, limits=limits,
                               hide=((folder,) if folder is not None else ()) + more + tuple(hide),
                               namespaces=namespaces, total_timeout=total_timeout)
        try:
            for case in cases:
                try:
                    result = run_case(case, runner, key)
                except RuntimeError as exc:  # the sandbox could not start
                    raise _StopError(f"grader error: {exc}") from None
                except Exception as exc:  # a grader-side bug: this case fails, grading goes on
                    result = CaseResult(case, False, f"grader error: {type(exc).__name__}: {exc}")
                report.results.append(result)
                if progress is not None:
                    progress(result)
        except (KeyboardInterrupt, Interrupted) as exc:
            report.interrupted = True
            stopped = NOT_RUN if isinstance(exc, KeyboardInterrupt) else f"{NOT_RUN} ({exc})"
        except _StopError as exc:
            report.error = stopped = f"not run: {exc}"
        finally:
            runner.close()  # every student process is gone before anything is written
        report.import_error = runner.import_error
        report.sandbox = runner.layers
    if stopped:
        done = {id(r.case) for r in report.results}
        report.results += [CaseResult(c, False, stopped) for c in cases if id(c) not in done]
    report.seconds = time.perf_counter() - clock
    return report


class _StopError(Exception):
    """Grading cannot go on (the reason is the message)."""
