"""Grading test cases: TOML files shipped inside the package, loaded and checked here.

The map of this module
----------------------
- :class:`Case` -- one test: the world (map, ghost model, sensor, seed, moves), the student
  class to test and its options, what to feed it, what to compare and the tolerance, points.
- :class:`Question` -- a titled group of cases (``q1`` ... ``q9``); its points are the sum of
  its cases' points.
- :func:`load_questions` -- every ``*.toml`` of a folder (the shipped ``cases/`` by default),
  validated: an unknown key, a missing key or a bad value is a :class:`GhostbustersError`
  naming the file and the case.

A case file holds one question::

    [question]
    id = "q1"
    title = "Exact inference: observe"

    [[case]]
    name = "stationary ghost, sonar"
    kind = "beliefs"          # beliefs | game
    student = "ExactInference"
    layout = "oneHunt"        # or map = '''...''' (inline map text)
    ghosts = "stationary"
    seed = 1
    moves = 12
    feed = "observe"          # observe | elapse | both | init
    compare = "l2"            # l2 (against reference) | tv (against exact)
    tolerance = 1e-4
    points = 1
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

from ghostbusters.errors import GhostbustersError
from ghostbusters.files import read_text

KINDS = ("beliefs", "game")
FEEDS = ("init", "observe", "elapse", "both")
COMPARES = ("l2", "tv")
STUDENT_CLASSES = ("ExactInference", "ParticleFilter", "JointParticleFilter")
AGENTS = ("random", "stop", "greedy")


@dataclass(frozen=True)
class Case:
    """One grading test (see the module docstring for the file format).

    Attributes
    ----------
    question, number : the question id and this case's position in it (1-based).
    name, points : shown in reports; the points a pass earns.
    kind : ``beliefs`` (compare beliefs step by step) or ``game`` (play and score games).
    student : the student module's class to test; ``options`` its constructor arguments.
    layout, map : a layout spec for :func:`~ghostbusters.board.load_layout`, or map text.
    ghosts : the ghost model the filter is told; ``world_ghosts`` the one that really moves
        the ghosts (default the same; a different one makes impossible evidence on purpose).
    num_ghosts, sensor, seed, moves : the world; ``moves`` caps the game's length.
    agent : who moves Pacman while the scenario is recorded (``greedy`` follows exact beliefs).
    feed : which calls the student gets: ``init`` (none; the prior is checked), ``observe``
        only, ``elapse`` only, or ``both`` (a real game; checked after each reading).
    compare, tolerance : ``l2`` -- every step's L2 distance to ``reference`` <= ``tolerance``.
    tv_step, tv_mean : ``tv`` -- the total-variation distance to exact beliefs, at every step
        <= ``tv_step`` and on average over steps and ghosts <= ``tv_mean``.
    reference : the reference module (a :func:`~ghostbusters.inference.make_inference` spec).
    games, min_wins, min_mean_score : ``game`` cases -- games played from ``seed`` on.
    calibration : how the tolerance was found (shown with a failure).
    """

    question: str
    number: int
    name: str
    points: float
    kind: str
    student: str
    source: str
    options: dict[str, Any] = field(default_factory=dict)
    layout: str | None = None
    map: str | None = None
    ghosts: str = "clockwise"
    world_ghosts: str | None = None
    num_ghosts: int = 1
    sensor: str = "sonar"
    seed: int = 0
    moves: int = 20
    agent: str = "random"
    feed: str = "both"
    compare: str = "l2"
    tolerance: float = 1e-4
    tv_step: float | None = None
    tv_mean: float | None = None
    reference: str = "exact-ghost"
    games: int = 0
    min_wins: int = 0
    min_mean_score: float = float("-inf")
    calibration: str = ""

    @property
    def label(self) -> str:
        return f"{self.question}.{self.number} {self.name}"


@dataclass(frozen=True)
class Question:
    """A titled group of cases."""

    id: str
    title: str
    cases: tuple[Case, ...]
    source: str

    @property
    def points(self) -> float:
        return sum(c.points for c in self.cases)


_TYPES: dict[str, tuple[type, ...]] = {
    "name": (str,), "points": (int, float), "kind": (str,), "student": (str,),
    "options": (dict,), "layout": (str,), "map": (str,), "ghosts": (str,),
    "world_ghosts": (str,), "num_ghosts": (int,), "sensor": (str,), "seed": (int,),
    "moves": (int,), "agent": (str,), "feed": (str,), "compare": (str,),
    "tolerance": (int, float), "tv_step": (int, float), "tv_mean": (int, float),
    "reference": (str,), "games": (int,), "min_wins": (int,),
    "min_mean_score": (int, float), "calibration": (str,),
}
_REQUIRED = ("name", "points", "kind", "student")


def _case(raw: Any, question: str, number: int, source: str) -> Case:
    where = f"{source}: case {number}"
    if not isinstance(raw, dict):
        raise GhostbustersError(f"{where}: a case is a [[case]] table")
    if "name" in raw:
        where += f" ({raw['name']!r})"
    for key, value in raw.items():
        if key not in _TYPES:
            raise GhostbustersError(f"{where}: unknown key {key!r}")
        # bool is an int in Python; no field of a case is a flag
        if isinstance(value, bool) or not isinstance(value, _TYPES[key]):
            raise GhostbustersError(f"{where}: {key} must be {_TYPES[key][0].__name__}")
    for key in _REQUIRED:
        if key not in raw:
            raise GhostbustersError(f"{where}: missing key {key!r}")
    case = Case(question=question, number=number, source=source, **raw)

    def bad(message: str) -> GhostbustersError:
        return GhostbustersError(f"{where}: {message}")

    if case.kind not in KINDS:
        raise bad(f"kind must be one of {', '.join(KINDS)}")
    if case.student not in STUDENT_CLASSES:
        raise bad(f"student must be one of {', '.join(STUDENT_CLASSES)}")
    if (case.layout is None) == (case.map is None):
        raise bad("give exactly one of layout and map")
    if case.feed not in FEEDS:
        raise bad(f"feed must be one of {', '.join(FEEDS)}")
    if case.compare not in COMPARES:
        raise bad(f"compare must be one of {', '.join(COMPARES)}")
    if case.agent not in AGENTS:
        raise bad(f"agent must be one of {', '.join(AGENTS)}")
    if case.points < 0 or case.seed < 0 or case.moves < 0 or case.num_ghosts < 1:
        raise bad("points, seed and moves must be >= 0 and num_ghosts >= 1")
    if case.kind == "beliefs":
        if case.compare == "l2" and not case.tolerance > 0:
            raise bad("tolerance must be > 0")
        if case.compare == "tv" and not (case.tv_step and case.tv_mean):
            raise bad("compare = 'tv' needs tv_step and tv_mean (both > 0)")
    else:
        if case.games < 1:
            raise bad("a game case needs games >= 1")
        if not 0 <= case.min_wins <= case.games:
            raise bad("min_wins must be between 0 and games")
    return case


def load_file(path: Path) -> Question:
    """The :class:`Question` of one case file."""
    source = path.name
    text = read_text(path, "case file")  # capped; a link to /dev/zero refused unread
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise GhostbustersError(f"{source}: not valid TOML: {exc}") from None
    unknown = set(data) - {"question", "case"}
    if unknown:
        raise GhostbustersError(f"{source}: unknown table {', '.join(sorted(unknown))}")
    head = data.get("question")
    if not isinstance(head, dict) or not isinstance(head.get("id"), str) \
            or not isinstance(head.get("title"), str) or set(head) - {"id", "title"}:
        raise GhostbustersError(f"{source}: needs [question] with id and title (strings) only")
    raw_cases = data.get("case")
    if not isinstance(raw_cases, list) or not raw_cases:
        raise GhostbustersError(f"{source}: no [[case]] tables")
    cases = tuple(_case(raw, head["id"], k, source) for k, raw in enumerate(raw_cases, 1))
    return Question(id=head["id"], title=head["title"], cases=cases, source=source)


def cases_dir() -> Path:
    """The folder of the shipped case files."""
    return Path(str(resources.files("ghostbusters.grading") / "cases"))


def question_order(qid: str) -> tuple[int, str]:
    digits = "".join(ch for ch in qid if ch.isdigit())
    return (int(digits) if digits else 10**6, qid)


def load_questions(folder: Path | None = None) -> dict[str, Question]:
    """Every question of ``folder`` (default the shipped cases), ordered q1, q2, ..., q10."""
    folder = folder or cases_dir()
    questions: dict[str, Question] = {}
    for path in sorted(folder.glob("*.toml")):
        q = load_file(path)
        if q.id in questions:
            raise GhostbustersError(f"{path.name}: question {q.id} is also in "
                                    f"{questions[q.id].source}")
        questions[q.id] = q
    if not questions:
        raise GhostbustersError(f"{folder}: no case files (*.toml)")
    return dict(sorted(questions.items(), key=lambda kv: question_order(kv[0])))
