"""The grader: questions made of TOML cases, each run side by side with a reference.

The map of this module
----------------------
- :func:`build_world` -- a case's board, the ghost models the filter is told, the models that
  really move the ghosts, and the sensor.
- :func:`make_scenario` -- the calls a belief case makes: a seeded game is played (Pacman
  moved by the case's ``agent``, never by the student) and its observations become
  ``observe`` and/or ``elapse`` calls, as the case's ``feed`` says.
- :func:`run_calls` -- feed a scenario to an inference module, recording beliefs after the
  calls that are checked. The reference runs here, in the grader's process; the student's
  class runs in the worker via :func:`student_beliefs` / :func:`student_games`.
- :func:`check_beliefs` -- the garbage test (shape, NaN, negative, not summing to 1).
- :func:`compare_l2`, :func:`compare_tv` -- the step-by-step comparisons.
- :func:`grade` -- run the chosen questions against a student's file; returns a
  :class:`GradeReport` (what :mod:`ghostbusters.grading.report` prints and writes).
- :func:`calibrate` -- run the reference particle filter many times on a ``tv`` case and
  summarise the distances, to set a case's ``tv_step`` / ``tv_mean``.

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

import inspect
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ghostbusters.analysis.metrics import tv_distance
from ghostbusters.board import Board, load_layout, parse_layout
from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import Evidence
from ghostbusters.game.agents import make_agent
from ghostbusters.game.loop import GameSession, Hunter
from ghostbusters.grading.cases import Case, Question, load_questions
from ghostbusters.grading.runner import StudentRunner
from ghostbusters.inference.base import GhostInference, InferenceModule, PerGhost
from ghostbusters.inference.exact import ExactInference
from ghostbusters.inference.spec import make_inference
from ghostbusters.models.ghosts import GhostModel, make_ghost_model
from ghostbusters.models.sensors import Sensor, make_sensor
from ghostbusters.world import World

#: How far a belief's sum may be from 1.
SUM_TOLERANCE = 1e-6
#: The reason given for the cases left when grading is interrupted.
NOT_RUN = "not run: grading was interrupted"
#: Calls are ("observe" | "elapse", Evidence).
Call = tuple[str, Evidence]


class CheckError(Exception):
    """A test failure with a plain reason (reported without a traceback summary)."""

    plain = True


# -- the world and the scenario -------------------------------------------------------------
@dataclass(frozen=True)
class CaseWorld:
    """What a worker needs to rebuild a case's world (plain data, cheap to send)."""

    text: str
    name: str
    ghosts: tuple[str, ...]
    sensor: str

    def build(self) -> World:
        board = parse_layout(self.text, source=self.name, name=self.name)
        return World(board, tuple(make_ghost_model(s) for s in self.ghosts),
                     make_sensor(self.sensor))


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


def world_of(case: Case, board: Board, told: Sequence[GhostModel], sensor: Sensor
             ) -> CaseWorld:
    return CaseWorld(board.text, board.name, tuple(m.spec() for m in told), sensor.spec())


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


def student_rng(seed: int) -> np.random.Generator:
    """The student's randomness for a case (fixed, so a grade is reproducible)."""
    return np.random.default_rng([seed, 1])


def _read(module: InferenceModule) -> Any:
    """The beliefs as raw float arrays, without trusting their shape."""
    if isinstance(module, PerGhost):
        out = []
        for g, m in enumerate(module.modules):
            if module.captured[g]:
                out.append(None)
                continue
            try:
                out.append(np.array(m.belief, dtype=np.float64, copy=True))
            except (TypeError, ValueError) as exc:
                raise CheckError(f"ghost {g}: belief is not an array of numbers ({exc})") from None
        return ("ghosts", out)
    try:
        return ("joint", np.array(module.beliefs, dtype=np.float64, copy=True))
    except (TypeError, ValueError) as exc:
        raise CheckError(f"beliefs is not an array of numbers ({exc})") from None


def run_calls(module: InferenceModule, board: Board, models: Sequence[GhostModel],
              sensor: Sensor, rng: np.random.Generator, scenario: Scenario,
              reader: Callable[[InferenceModule], Any] = _read) -> list[Any]:
    """Initialise ``module``, make the scenario's calls, and read beliefs where checked."""
    module.initialize(World(board, tuple(models), sensor), rng)
    out = [reader(module)] if scenario.check_initial else []
    for (kind, obs), check in zip(scenario.calls, scenario.checked):
        if kind == "observe":
            module.observe(obs)
        else:
            module.elapse(obs)
        if check:
            out.append(reader(module))
    return out


# -- the student's side (these run in the worker) -------------------------------------------
def _student_module(student: Any, cls_name: str, options: dict[str, Any]) -> InferenceModule:
    cls = getattr(student, cls_name, None)
    if cls is None:
        raise CheckError(f"the module defines no class {cls_name}")
    if not inspect.isclass(cls) or not issubclass(cls, GhostInference | InferenceModule):
        raise CheckError(f"{cls_name} is not a GhostInference or InferenceModule subclass")

    def build() -> Any:
        return cls(**options)

    return PerGhost(build) if issubclass(cls, GhostInference) else build()


def student_beliefs(student: Any, cls_name: str, options: dict[str, Any], world: CaseWorld,
                    seed: int, scenario: Scenario) -> list[Any]:
    """Worker: run the student's class on ``scenario``; the raw beliefs at checked steps."""
    built = world.build()
    module = _student_module(student, cls_name, options)
    return run_calls(module, built.board, built.ghost_models, built.sensor, student_rng(seed),
                     scenario)


def student_games(student: Any, cls_name: str, options: dict[str, Any], world: CaseWorld,
                  world_ghosts: tuple[str, ...], seeds: Sequence[int], agent: str,
                  max_moves: int) -> list[tuple[bool, int, int]]:
    """Worker: play seeded games with the student's class driving ``agent``.

    Returns ``(won, score, moves)`` per game; garbage beliefs fail the call.
    """
    built = world.build()
    board, models = built.board, built.ghost_models
    real = World(board, tuple(make_ghost_model(s) for s in world_ghosts), built.sensor,
                 max_moves)
    results = []
    for seed in seeds:
        module = _student_module(student, cls_name, options)
        # The filter is told ``models``; the world moves ghosts by ``real`` (the same here).
        hunter = Hunter(_Told(module, models), make_agent(agent))
        session = GameSession(real, hunter, seed=seed)
        event = session.start()
        while True:
            raw = _read(module)
            alive = ~event.evidence.captured
            problem = check_beliefs(raw, len(models), board.n, alive)
            if isinstance(problem, str):
                raise CheckError(f"game seed {seed}, turn {event.evidence.turn}: {problem}")
            if session.over:
                break
            event = session.advance()
        assert session.result is not None
        results.append((session.result.won, session.result.score, session.result.moves))
    return results


class _Told(InferenceModule):
    """Wraps a module so it is initialised with the models the case tells the filter."""

    def __init__(self, inner: InferenceModule, models: Sequence[GhostModel]) -> None:
        self.inner, self.models = inner, list(models)

    def initialize(self, world: World, rng: np.random.Generator) -> None:
        super().initialize(world, rng)
        self.inner.initialize(world.with_models(self.models), rng)

    def observe(self, evidence: Evidence) -> None:
        self.inner.observe(evidence)

    def elapse(self, evidence: Evidence) -> None:
        self.inner.elapse(evidence)

    @property
    def beliefs(self) -> np.ndarray:
        return self.inner.beliefs


# -- checks ---------------------------------------------------------------------------------
def check_beliefs(raw: Any, num_ghosts: int, n: int, alive: np.ndarray) -> np.ndarray | str:
    """The ``(G, n)`` beliefs, or a reason they are garbage."""
    kind, data = raw
    out = np.zeros((num_ghosts, n))
    if kind == "joint":
        if data.shape != (num_ghosts, n):
            return f"beliefs has shape {data.shape}, expected {(num_ghosts, n)} (ghosts, cells)"
        rows = list(data)
    else:
        rows = data
    for g in range(num_ghosts):
        b = rows[g]
        if b is None:
            continue
        who = f"ghost {g}"
        if b.shape != (n,):
            return f"{who}: belief has shape {b.shape}, expected ({n},) (one entry per cell)"
        if not np.isfinite(b).all():
            return f"{who}: belief holds NaN or infinity"
        if (b < -1e-12).any():
            return f"{who}: belief has a negative entry ({b.min():.3g})"
        total = float(b.sum())
        if alive[g] and abs(total - 1.0) > SUM_TOLERANCE:
            return f"{who}: belief sums to {total:.6g}, not 1"
        if not alive[g] and kind == "joint" and total != 0.0:
            return f"{who}: captured, but its row of beliefs is not all zeros"
        out[g] = b
    return out


def _where(board: Board, cell: int) -> str:
    x, y = board.cell(cell)
    return f"({x},{y})"


def _step_name(scenario: Scenario, k: int) -> str:
    if scenario.check_initial and k == 0:
        return "after initialize"
    idx = [i for i, c in enumerate(scenario.checked) if c][k - int(scenario.check_initial)]
    kind, obs = scenario.calls[idx]
    return f"turn {obs.turn}, after {kind}"


def compare_l2(student: list[np.ndarray], reference: list[np.ndarray], alive: list[np.ndarray],
               tolerance: float, scenario: Scenario, board: Board) -> str | None:
    """None when every checked step is within ``tolerance`` (L2), else the first miss."""
    for k, (s, r, a) in enumerate(zip(student, reference, alive)):
        for g in np.flatnonzero(a):
            d = float(np.linalg.norm(s[g] - r[g]))
            if d > tolerance:
                worst = int(np.argmax(np.abs(s[g] - r[g])))
                return (f"{_step_name(scenario, k)}, ghost {g}: L2 distance {d:.3g} > "
                        f"{tolerance:g}; at {_where(board, worst)} the reference has "
                        f"{r[g, worst]:.4f}, yours {s[g, worst]:.4f}")
    return None


def tv_distances(student: list[np.ndarray], exact: list[np.ndarray],
                 alive: list[np.ndarray]) -> np.ndarray:
    """Total-variation distance per checked step and living ghost (flattened)."""
    out = [tv_distance(s[a], e[a]) for s, e, a in zip(student, exact, alive)]
    return np.concatenate(out) if out else np.zeros(0)


def compare_tv(student: list[np.ndarray], exact: list[np.ndarray], alive: list[np.ndarray],
               case: Case, scenario: Scenario) -> str | None:
    """None when TV is within ``tv_step`` at every step and ``tv_mean`` on average."""
    assert case.tv_step is not None and case.tv_mean is not None
    for k, (s, e, a) in enumerate(zip(student, exact, alive)):
        for g in np.flatnonzero(a):
            d = float(tv_distance(s[g], e[g]))
            if d > case.tv_step:
                return (f"{_step_name(scenario, k)}, ghost {g}: total-variation distance to "
                        f"exact beliefs {d:.3f} > {case.tv_step:g}")
    tv = tv_distances(student, exact, alive)
    if tv.size and tv.mean() > case.tv_mean:
        return (f"mean total-variation distance to exact beliefs {tv.mean():.4f} > "
                f"{case.tv_mean:g} over {tv.size} steps")
    return None


# -- grading --------------------------------------------------------------------------------
@dataclass(frozen=True)
class CaseResult:
    """How one case went."""

    case: Case
    passed: bool
    message: str
    output: str = ""
    seconds: float = 0.0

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
    #: True when grading stopped early (Ctrl-C); the cases not run then fail with that reason.
    interrupted: bool = False

    @property
    def score(self) -> float:
        return sum(r.score for r in self.results)

    @property
    def max_score(self) -> float:
        return sum(q.points for q in self.questions)

    def question_score(self, qid: str) -> float:
        return sum(r.score for r in self.results if r.case.question == qid)


def _reference(case: Case) -> InferenceModule:
    """The reference module: the same kind of filter for ``l2``, exact beliefs for ``tv``."""
    options = case.options if case.compare == "l2" else {}
    try:
        return make_inference(case.reference, **options)
    except GhostbustersError as exc:
        raise CheckError(f"cannot grade: reference {case.reference!r} unavailable ({exc})") from None


def _beliefs_case(case: Case, runner: StudentRunner) -> CaseResult:
    board, told, world_models, sensor = build_world(case)
    scenario = make_scenario(case, record_game(case, board, world_models, sensor))
    alive = living_per_check(scenario, len(told))
    try:
        ref_module = _reference(case)
    except CheckError as exc:
        return CaseResult(case, False, str(exc))
    reference = [check_beliefs(r, len(told), board.n, a) for r, a in zip(
        run_calls(ref_module, board, told, sensor, student_rng(case.seed), scenario), alive)]
    problems = [r for r in reference if isinstance(r, str)]
    if problems:  # the project's own module misbehaved: never the student's fault
        return CaseResult(case, False, f"cannot grade: the reference {case.reference} gave "
                                       f"bad beliefs ({problems[0]})")
    outcome = runner.run("ghostbusters.grading.grader:student_beliefs", case.student,
                         dict(case.options), world_of(case, board, told, sensor), case.seed,
                         scenario)
    if not outcome.ok:
        return CaseResult(case, False, outcome.error, outcome.output, outcome.seconds)
    student = []
    for k, (raw, a) in enumerate(zip(outcome.value, alive)):
        checked = check_beliefs(raw, len(told), board.n, a)
        if isinstance(checked, str):
            return CaseResult(case, False, f"{_step_name(scenario, k)}: {checked}",
                              outcome.output, outcome.seconds)
        student.append(checked)
    if len(student) != len(reference):
        return CaseResult(case, False, "the worker returned the wrong number of steps",
                          outcome.output, outcome.seconds)
    if case.compare == "l2":
        miss = compare_l2(student, reference, alive, case.tolerance, scenario, board)
        detail = f"{len(student)} steps within L2 {case.tolerance:g} of the reference"
    else:
        miss = compare_tv(student, reference, alive, case, scenario)
        tv = tv_distances(student, reference, alive)
        detail = (f"{len(student)} steps; total-variation distance to exact: max "
                  f"{tv.max() if tv.size else 0:.3f} (<= {case.tv_step:g}), mean "
                  f"{tv.mean() if tv.size else 0:.4f} (<= {case.tv_mean:g})")
        if miss and case.calibration:
            miss += f" [bound: {case.calibration}]"
    return CaseResult(case, miss is None, miss or detail, outcome.output, outcome.seconds)


def _game_case(case: Case, runner: StudentRunner) -> CaseResult:
    board, told, world_models, sensor = build_world(case)
    seeds = list(range(case.seed, case.seed + case.games))
    outcome = runner.run("ghostbusters.grading.grader:student_games", case.student,
                         dict(case.options), world_of(case, board, told, sensor),
                         tuple(m.spec() for m in world_models), seeds, case.agent,
                         max(case.moves, 1))
    if not outcome.ok:
        return CaseResult(case, False, outcome.error, outcome.output, outcome.seconds)
    wins = sum(1 for won, _, _ in outcome.value if won)
    mean = float(np.mean([score for _, score, _ in outcome.value]))
    detail = (f"{wins}/{case.games} games won (need {case.min_wins}), mean score {mean:.1f} "
              f"(need {case.min_mean_score:g})")
    passed = wins >= case.min_wins and mean >= case.min_mean_score
    return CaseResult(case, passed, detail, outcome.output, outcome.seconds)


def run_case(case: Case, runner: StudentRunner) -> CaseResult:
    """Grade one case with the student's worker."""
    clock = time.perf_counter()
    try:
        result = (_beliefs_case if case.kind == "beliefs" else _game_case)(case, runner)
    except CheckError as exc:
        result = CaseResult(case, False, str(exc))
    if not result.seconds:
        result = CaseResult(result.case, result.passed, result.message, result.output,
                            time.perf_counter() - clock)
    return result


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
    p = Path(path)
    if not p.exists():
        raise GhostbustersError(f"{p}: no such file")
    if not p.is_file():
        raise GhostbustersError(f"{p}: not a file")
    if p.suffix != ".py":
        raise GhostbustersError(f"{p}: not a Python file (.py)")
    return p


def grade(path: str | Path, questions: Iterable[str] | None = None, timeout: float = 20.0,
          folder: Path | None = None,
          progress: Callable[[CaseResult], None] | None = None) -> GradeReport:
    """Grade the student's file on the chosen questions.

    Parameters
    ----------
    path : the student's ``.py`` file.
    questions : question ids (default all).
    timeout : seconds per case (and for importing the file).
    folder : a folder of case files instead of the shipped ones.
    progress : called with each case's result as it is known.

    Returns
    -------
    The report. After Ctrl-C it has ``interrupted`` set and the cases not graded fail with
    :data:`NOT_RUN`, so the caller can still print the summary and write the JSON.
    """
    p = check_student_path(path)
    chosen = select_questions(load_questions(folder), questions)
    report = GradeReport(path=str(p), questions=chosen)
    clock = time.perf_counter()
    with StudentRunner(p, timeout=timeout) as runner:
        try:
            for q in chosen:
                for case in q.cases:
                    result = run_case(case, runner)
                    report.results.append(result)
                    if progress is not None:
                        progress(result)
        except KeyboardInterrupt:
            report.interrupted = True
            done = {id(r.case) for r in report.results}
            report.results += [CaseResult(c, False, NOT_RUN) for q in chosen for c in q.cases
                               if id(c) not in done]
        report.import_error = runner.import_error
    report.seconds = time.perf_counter() - clock
    return report


#: The project's filters that set the ``tv`` bounds, with the lecture's resampling (draw N
#: times with replacement): lower-variance schemes only make a correct filter pass more easily.
CALIBRATION_MODULES = {
    "ParticleFilter": "particle-ghost:resampling=multinomial",
    "JointParticleFilter": "joint:resampling=multinomial",
}


def calibrate(case: Case, runs: int = 1000) -> dict[str, float]:
    """Run the reference particle filter ``runs`` times on a ``tv`` case.

    The student's class names the project's filter that is run (:data:`CALIBRATION_MODULES`),
    with the case's options. Returns the mean, sd and max of the per-step maximum and the mean TV per run.
    """
    spec = CALIBRATION_MODULES[case.student]
    board, told, world_models, sensor = build_world(case)
    scenario = make_scenario(case, record_game(case, board, world_models, sensor))
    alive = living_per_check(scenario, len(told))
    exact = [check_beliefs(r, len(told), board.n, a) for r, a in zip(
        run_calls(make_inference(case.reference), board, told, sensor, student_rng(0),
                  scenario), alive)]
    problems = [x for x in exact if isinstance(x, str)]
    if problems:
        raise GhostbustersError(f"{case.label}: the reference gave bad beliefs ({problems[0]})")
    maxes, means = [], []
    for r in range(runs):
        module = make_inference(spec, **case.options)
        raw = run_calls(module, board, told, sensor, np.random.default_rng([case.seed, 1000 + r]),
                        scenario)
        beliefs = [check_beliefs(x, len(told), board.n, a) for x, a in zip(raw, alive)]
        tv = tv_distances(beliefs, exact, alive)  # type: ignore[arg-type]
        maxes.append(tv.max())
        means.append(tv.mean())
    mx, mn = np.array(maxes), np.array(means)
    return {"runs": runs, "steps": len(exact), "max_mean": mx.mean(), "max_sd": mx.std(),
            "max_max": mx.max(), "mean_mean": mn.mean(), "mean_sd": mn.std(),
            "mean_max": mn.max()}
