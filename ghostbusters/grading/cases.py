"""Grading questions: one TOML file each, discovered in folders, loaded and checked here.

A new question is one file (plus the planted bug it must catch): nothing else names it.

The map of this module
----------------------
- :class:`Case` -- one test: the world (map, ghost model, sensor, seed, moves), the student
  class to test and its options, what to feed it, what to compare and the tolerance, points.
- :class:`Question` -- a titled group of cases (``q1`` ... ``q9``); its points are the sum of
  its cases' points; ``planted_bugs`` the submissions it must catch (:func:`planted_bug_paths`).
- :func:`load_questions` -- every ``*.toml`` of a folder (the shipped ``cases/`` by default)
  and of any more folders given (``grade --add-cases DIR``), validated: an unknown key, a
  missing key or a bad value is one line (:class:`GhostbustersError`) naming the file, the
  case and where it is, ``(at path/q1.toml:12: feed = "x")``.
- :func:`load_file` -- one question file, read through :func:`ghostbusters.files.read_text`.

A question file::

    [question]
    id = "q1"
    title = "Exact inference: observe"
    planted_bug = "bug_q1.py"   # the submission it must catch (or a list of them)
    student = "ExactInference"  # the module kind: a case key here is every case's default

    [[case]]
    name = "stationary ghost, sonar"
    kind = "beliefs"          # beliefs | game
    layout = "oneHunt"        # or map = '''...''' (inline map text)
    ghosts = "stationary"
    seed = 1
    moves = 12
    feed = "observe"          # observe | elapse | both | init
    compare = "l2"            # l2 (against reference) | tv (against exact)
    tolerance = 1e-4
    points = 1

The planted bug is a student file that must lose this question's points (and no other's):
the test suite grades it. A question in a folder of your own keeps it next to its file; the
shipped questions' bugs are the test suite's (``tests/grading_fixtures``), not shipped.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable, Sequence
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
from ghostbusters.values import elide, elide_path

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
    """A titled group of cases, from the file ``path`` (``source`` its name); ``planted_bugs``
    the file names of the submissions it must catch (:func:`planted_bug_paths`)."""

    id: str
    title: str
    cases: tuple[Case, ...]
    source: str
    path: Path | None = None
    planted_bugs: tuple[str, ...] = ()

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
#: The keys of ``[question]`` besides case defaults.
_QUESTION_KEYS = ("id", "title", "planted_bug")
#: A ``[[case]]`` header line, and a ``[question]`` one.
CASE_HEADER = re.compile(r"^\s*\[\[\s*case\s*\]\]\s*(#.*)?$")
QUESTION_HEADER = re.compile(r"^\s*\[\s*question\s*\]\s*(#.*)?$")
#: Where tomllib says an error is.
_TOML_AT = re.compile(r"\(at line (\d+), column (\d+)\)")

#: ``at(key)``: where ``key`` of a table is written, `` (at path:line: text)`` ("" if unknown).
Locate = Callable[[str | None], str]


@dataclass(frozen=True)
class _Table:
    """The lines of one table of a case file: its header is line ``start`` (0-based; None
    when it cannot be found), its keys up to line ``end``."""

    path: Path
    lines: Sequence[str]
    start: int | None
    end: int

    def line_of(self, key: str) -> int | None:
        if self.start is None:
            return None
        pattern = re.compile(rf"\s*{re.escape(key)}\s*=")
        return next((i for i in range(self.start + 1, self.end) if pattern.match(self.lines[i])),
                    None)

    def locator(self, defaults: _Table | None = None) -> Locate:
        """``at(key)``: the key's own line here, else its line in ``defaults`` (the
        ``[question]`` it takes its default from), else this table's header."""
        def at(key: str | None) -> str:
            table, i = self, None
            if key is not None:
                i = self.line_of(key)
                if i is None and defaults is not None and defaults.line_of(key) is not None:
                    table, i = defaults, defaults.line_of(key)
            i = table.start if i is None else i
            if i is None:
                return ""
            return f" (at {elide_path(table.path)}:{i + 1}: {elide(table.lines[i].strip())})"
        return at


def _checked_keys(raw: dict[str, Any], where: str, at: Locate) -> None:
    for key, value in raw.items():
        if key not in _TYPES:
            raise GhostbustersError(f"{where}: unknown key {key!r}{at(key)}")
        # bool is an int in Python; no field of a case is a flag
        if isinstance(value, bool) or not isinstance(value, _TYPES[key]):
            raise GhostbustersError(f"{where}: {key} must be {_TYPES[key][0].__name__}{at(key)}")


def _case(raw: Any, question: str, number: int, source: str, defaults: dict[str, Any],
          at: Locate) -> Case:
    where = f"{source}: case {number}"
    if not isinstance(raw, dict):
        raise GhostbustersError(f"{where}: a case is a [[case]] table{at(None)}")
    if "name" in raw:
        where += f" ({raw['name']!r})"
    _checked_keys(raw, where, at)
    raw = {**defaults, **raw}
    for key in _REQUIRED:
        if key not in raw:
            raise GhostbustersError(f"{where}: missing key {key!r}{at(None)}")
    case = Case(question=question, number=number, source=source, **raw)

    def bad(message: str, key: str) -> GhostbustersError:
        return GhostbustersError(f"{where}: {message}{at(key)}")

    if case.kind not in KINDS:
        raise bad(f"kind must be one of {', '.join(KINDS)}", "kind")
    if case.student not in STUDENT_CLASSES:
        raise bad(f"student must be one of {', '.join(STUDENT_CLASSES)}", "student")
    if (case.layout is None) == (case.map is None):
        raise bad("give exactly one of layout and map", "layout" if case.layout else "map")
    if case.feed not in FEEDS:
        raise bad(f"feed must be one of {', '.join(FEEDS)}", "feed")
    if case.compare not in COMPARES:
        raise bad(f"compare must be one of {', '.join(COMPARES)}", "compare")
    if case.agent not in AGENTS:
        raise bad(f"agent must be one of {', '.join(AGENTS)}", "agent")
    for key in ("points", "seed", "moves", "num_ghosts"):
        if getattr(case, key) < (1 if key == "num_ghosts" else 0):
            raise bad("points, seed and moves must be >= 0 and num_ghosts >= 1", key)
    if case.kind == "beliefs":
        if case.compare == "l2" and not case.tolerance > 0:
            raise bad("tolerance must be > 0", "tolerance")
        if case.compare == "tv" and not (case.tv_step and case.tv_mean):
            raise bad("compare = 'tv' needs tv_step and tv_mean (both > 0)",
                      "tv_step" if not case.tv_step else "tv_mean")
    else:
        if case.games < 1:
            raise bad("a game case needs games >= 1", "games")
        if not 0 <= case.min_wins <= case.games:
            raise bad("min_wins must be between 0 and games", "min_wins")
    return case


def load_file(path: Path) -> Question:
    """The :class:`Question` of one case file."""
    source = path.name
    text = read_text(path, "case file")  # capped; a link to /dev/zero refused unread
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        message = _TOML_AT.sub(lambda m: f"(at {elide_path(path)}:{m[1]}:{m[2]})", str(exc))
        message = message.replace("(at end of document)", f"(at the end of {elide_path(path)})")
        raise GhostbustersError(f"{source}: not valid TOML: {message}") from None
    lines = text.splitlines()
    heads = [i for i, line in enumerate(lines) if QUESTION_HEADER.match(line)]
    starts = [i for i, line in enumerate(lines) if CASE_HEADER.match(line)]
    tables = sorted(heads + starts) + [len(lines)]

    def table(start: int | None) -> _Table:
        end = next((t for t in tables if start is not None and t > start), len(lines))
        return _Table(path, lines, start, end)

    question_table = table(heads[0] if len(heads) == 1 else None)
    at_head = question_table.locator()
    unknown = set(data) - {"question", "case"}
    if unknown:
        raise GhostbustersError(f"{source}: unknown table {', '.join(sorted(unknown))}")
    head = data.get("question")
    if not isinstance(head, dict) or not isinstance(head.get("id"), str) \
            or not isinstance(head.get("title"), str):
        raise GhostbustersError(f"{source}: needs [question] with id and title (strings)"
                                f"{at_head(None)}")
    planted = head.get("planted_bug", [])
    planted = [planted] if isinstance(planted, str) else planted
    if not isinstance(planted, list) or not all(
            isinstance(p, str) and p.endswith(".py") and Path(p).name == p for p in planted):
        raise GhostbustersError(f"{source}: planted_bug must be the name of a .py file (or a "
                                f"list of them) in the question's folder{at_head('planted_bug')}")
    defaults = {k: v for k, v in head.items() if k not in _QUESTION_KEYS}
    _checked_keys(defaults, f"{source}: [question]", at_head)
    raw_cases = data.get("case")
    if not isinstance(raw_cases, list) or not raw_cases:
        raise GhostbustersError(f"{source}: no [[case]] tables{at_head(None)}")
    # the k-th [[case]] header is case k's, unless a header-like line hides in a string
    located = len(starts) == len(raw_cases)
    cases = tuple(_case(raw, head["id"], k, source, defaults,
                        table(starts[k - 1] if located else None).locator(question_table))
                  for k, raw in enumerate(raw_cases, 1))
    return Question(id=head["id"], title=head["title"], cases=cases, source=source, path=path,
                    planted_bugs=tuple(planted))


def planted_bug_paths(question: Question, folder: Path | None = None) -> list[Path]:
    """The planted bugs ``question`` must catch: its ``planted_bug`` files in ``folder``
    (default the question file's own folder; the shipped questions' are in the test suite's
    ``tests/grading_fixtures``)."""
    base = folder if folder is not None else (question.path.parent if question.path else None)
    if base is None:
        raise GhostbustersError(f"{question.source}: the question's folder is not known")
    return [base / name for name in question.planted_bugs]


def cases_dir() -> Path:
    """The folder of the shipped case files."""
    return Path(str(resources.files("ghostbusters.grading") / "cases"))


def question_order(qid: str) -> tuple[int, str]:
    digits = "".join(ch for ch in qid if ch.isdigit())
    return (int(digits) if digits else 10**6, qid)


def load_questions(folder: Path | None = None,
                   more: Sequence[Path] = ()) -> dict[str, Question]:
    """Every question of ``folder`` (default the shipped cases) and of the folders ``more``,
    ordered q1, q2, ..., q10; a question id in two files is refused, naming both."""
    questions: dict[str, Question] = {}
    for where in (folder or cases_dir(), *more):
        found = sorted(where.glob("*.toml"))
        if not found:
            raise GhostbustersError(f"{elide_path(where)}: no case files (*.toml)")
        for path in found:
            q = load_file(path)
            if q.id in questions:
                other = questions[q.id]
                shown = other.source if other.path is None or other.path.parent == path.parent \
                    else elide_path(other.path)
                raise GhostbustersError(f"{path.name}: question {q.id} is also in {shown}")
            questions[q.id] = q
    return dict(sorted(questions.items(), key=lambda kv: question_order(kv[0])))
