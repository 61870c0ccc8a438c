"""A classroom: every student tab plays the class's current game; the instructor watches live.

The map of this module
----------------------
- :class:`Classroom` -- one class: its name, a join code (in the students' URL) and an
  instructor token (in the instructor's URL only), the current game (the instructor's choice
  of mode, map, ghosts, sensor and inference, and one seed for everyone), and the students by
  session. It is the session manager's observer (``on_join``, ``on_turn``, ``on_game_end``,
  ``on_leave``)
  and its ``setup_for`` (what a new session plays); each finished game is committed to the
  class's :class:`~ghostbusters.web.class_store.ClassStore` before the hook returns.
- :meth:`Classroom.next_game` -- the instructor's "next game": a new game number, seed and
  setup (chosen among :attr:`Classroom.choices`: names the server's command line allowed,
  never a path or a Python spec), announced to every listener (the app restarts each
  session on it).
- :meth:`Classroom.live` -- what the instructor page shows: how many are playing, each
  student's turn and score, the finished games of the current game (read back from the
  file, so a restarted server shows them too) and a histogram of busts and misses.
- :func:`check_student_name` -- a tab's name, cleaned (printable, at most 40 characters).

Restarting the server resumes the class's last game (same number, seed and setup): a
student who reloads after a restart plays on the same game.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ghostbusters.errors import GhostbustersError
from ghostbusters.web.class_store import ClassGame, ClassStore
from ghostbusters.web.session import GameSetup

#: The setup an instructor chooses, in the order the page shows it.
SETUP_KEYS = ("mode", "layout", "ghosts", "sensor", "inference")
#: Join codes avoid letters that read alike (0/O, 1/I/L).
_CODE_ALPHABET = "ABCDEFGHJKMNPQRSTUVWXYZ23456789"
JOIN_CODE_LENGTH = 6
MAX_NAME = 40
#: Seeds the class draws when the instructor gives none.
SEED_RANGE = 2**31


def new_join_code() -> str:
    return "".join(secrets.choice(_CODE_ALPHABET) for _ in range(JOIN_CODE_LENGTH))


def session_id(token: str) -> str:
    """A short public id of a session (the store and the instructor never see its token)."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()[:10]


def check_student_name(name: str, token: str) -> str:
    """``name`` stripped and cut to :data:`MAX_NAME` printable characters; an empty one is
    ``student-`` and the session's id."""
    text = "".join(c for c in str(name) if c.isprintable()).strip()[:MAX_NAME]
    return text or f"student-{session_id(token)[:4]}"


@dataclass
class Student:
    """One tab of the class, as the instructor sees it."""

    name: str
    sid: str
    game: int
    joined: float
    seen: float
    turn: int = 0
    score: int = 0
    over: bool = False
    finished: int = 0  # games finished in this session

    def row(self, now: float, idle_after: float) -> dict[str, Any]:
        status = "finished" if self.over else ("idle" if now - self.seen > idle_after else "playing")
        return {"name": self.name, "session": self.sid, "game": self.game, "turn": self.turn,
                "score": self.score, "status": status, "finished": self.finished}


def _count(result: Mapping[str, Any], seed: int) -> dict[str, Any]:
    """A game's result from the session (hunt: ``moves``, ``captured``; bust mode:
    ``turns``, ``misses``) as the store's row."""
    ghosts = int(result.get("ghosts", 0))
    won = bool(result.get("won", False))
    caught = result.get("captured", result.get("busted"))
    return {"score": int(result.get("score", 0)), "won": won,
            "turns": int(result.get("moves", result.get("turns", 0))),
            "caught": int(caught) if caught is not None else (ghosts if won else 0),
            "missed": int(result.get("misses", 0)), "ghosts": ghosts,
            "seed": int(result.get("seed", seed) if result.get("seed") is not None else seed)}


@dataclass
class Classroom:
    """One class (see the module docstring).

    Parameters
    ----------
    name : the class's name (checked by :func:`~ghostbusters.web.class_store.check_class_name`).
    store : its open file.
    setup : the first game's setup (the server's command line), used when the file holds none.
    choices : per :data:`SETUP_KEYS` key, the names the instructor may pick from.
    seed : the first game's seed (``None``: drawn).
    check : raises a :class:`GhostbustersError` for a setup that cannot be played (a map
        with too few ghost starts, say); called before a game is started.
    options : a setup as the view maker's options (the server's parsed command line with the
        setup's names in it); ``None``: the sessions get the setup itself.
    idle_after : seconds without a turn after which a student shows as idle.
    """

    name: str
    store: ClassStore
    setup: Mapping[str, Any]
    choices: Mapping[str, Sequence[str]] = field(default_factory=dict)
    seed: int | None = None
    check: Callable[[Mapping[str, Any]], None] | None = None
    options: Callable[[Mapping[str, Any]], Any] | None = None
    idle_after: float = 120.0
    clock: Callable[[], float] = time.monotonic
    join_code: str = field(default_factory=new_join_code)
    instructor_token: str = field(default_factory=lambda: secrets.token_urlsafe(24))

    def __post_init__(self) -> None:
        self.students: dict[str, Student] = {}
        self.listeners: list[Callable[[ClassGame], None]] = []
        latest = self.store.latest_game()
        if latest is None:
            plain = {k: self.setup[k] for k in SETUP_KEYS if k in self.setup}
            latest = self.store.add_game(self._seed(self.seed), plain)
        self.game: ClassGame = latest
        # Each game's view options, kept for the server's life: the view maker knows an
        # options object by its id, which a freed object's successor could reuse.
        self._options: dict[int, Any] = {}

    @staticmethod
    def _seed(seed: int | None) -> int:
        return int(seed) if seed is not None else secrets.randbelow(SEED_RANGE)

    # -- who may come in ----------------------------------------------------------------------

    def admits(self, code: str | None) -> bool:
        """``code`` is the class's join code (compared in constant time; case-insensitive)."""
        return isinstance(code, str) and hmac.compare_digest(code.strip().upper().encode(),
                                                              self.join_code.encode())

    def is_instructor(self, token: str | None) -> bool:
        return isinstance(token, str) and hmac.compare_digest(token.encode(),
                                                              self.instructor_token.encode())

    # -- the session manager's hooks ------------------------------------------------------------

    def setup_for(self, token: str, name: str) -> GameSetup:
        """What a new session plays: the class's current game (the same options object for
        every session of a game, so that the view maker checks them once)."""
        game = self.game
        if game.number not in self._options:
            self._options[game.number] = self.options(game.setup) if self.options else dict(game.setup)
        return GameSetup(game.seed, self._options[game.number])

    def on_join(self, token: str, name: str) -> None:
        now = self.clock()
        self.students[token] = Student(check_student_name(name, token), session_id(token),
                                       self.game.number, now, now)

    def on_turn(self, token: str, state: Mapping[str, Any]) -> None:
        student = self.students.get(token)
        if student is None:
            return
        student.seen = self.clock()
        turn, score = state.get("turn"), state.get("score")
        student.turn = int(turn) if turn is not None else student.turn
        student.score = int(score) if score is not None else student.score
        student.over = bool(state.get("over", False))

    def on_game_end(self, token: str, result: Mapping[str, Any]) -> None:
        """Commit the finished game (durable before this returns)."""
        student = self.students.get(token)
        if student is None:
            return
        row = _count(result, self.game.seed)
        student.over, student.score, student.turn = True, row["score"], row["turns"]
        student.finished += 1
        self.store.add_result(student.game, student.name, student.sid, row)

    def on_leave(self, token: str) -> None:
        """The session ended (the idle timeout, or the player quit)."""
        self.students.pop(token, None)

    # -- the instructor -------------------------------------------------------------------------

    def next_game(self, choice: Mapping[str, Any] | None = None, seed: int | None = None) -> ClassGame:
        """Start the class's next game: the current setup with ``choice``'s keys changed (each
        one of :attr:`choices`), ``seed`` or a drawn one; every listener is told."""
        setup = dict(self.game.setup)
        for key, value in (choice or {}).items():
            if key not in SETUP_KEYS:
                raise GhostbustersError(f"next game: no setting {str(key)[:20]!r}")
            allowed = list(self.choices.get(key, ())) + [self.game.setup.get(key)]
            if value not in allowed:
                raise GhostbustersError(f"next game: {key} {str(value)[:40]!r} is not one of "
                                        "the server's choices")
            setup[key] = value
        if seed is not None and not (isinstance(seed, int) and 0 <= seed < 2**63):
            raise GhostbustersError("next game: a seed is a whole number >= 0")
        if self.check is not None:
            self.check(setup)
        self.game = self.store.add_game(self._seed(seed), setup)
        for student in self.students.values():
            student.game, student.turn, student.score, student.over = self.game.number, 0, 0, False
        for listener in list(self.listeners):
            listener(self.game)
        return self.game

    def live(self) -> dict[str, Any]:
        """The instructor page's state (see the module docstring)."""
        now = self.clock()
        rows = [s.row(now, self.idle_after) for s in self.students.values()]
        done = self.store.results(self.game.number)
        own = [r for r in done if r["seed"] == self.game.seed]  # not a tab's restarted game
        return {
            "class": self.name, "game": self.game.number, "seed": self.game.seed,
            "setup": dict(self.game.setup), "choices": {k: list(v) for k, v in self.choices.items()},
            "joined": len(rows), "playing": sum(r["status"] == "playing" for r in rows),
            "students": sorted(rows, key=lambda r: (-r["score"], r["name"])),
            "results": [{k: r[k] for k in ("student", "session", "seed", "score", "won", "turns",
                                           "caught", "missed", "ended")} for r in done],
            "histogram": {"caught": _histogram(r["caught"] for r in own),
                          "missed": _histogram(r["missed"] for r in own)},
            "finished_all": self.store.count(),
        }


def _histogram(values: Any) -> list[int]:
    """How many games had 0, 1, 2, ... of something (a list as long as the largest + 1)."""
    counts = Counter(int(v) for v in values)
    return [counts.get(i, 0) for i in range(max(counts, default=-1) + 1)]
