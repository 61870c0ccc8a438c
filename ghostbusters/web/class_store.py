"""A class's games on disk: one SQLite file per class, a row committed as each game ends.

The map of this module
----------------------
- :func:`check_class_name` and :func:`class_path` -- a class's name (letters, digits, ``-``
  and ``_``: never a path) and where its file is: ``CLASS_DIR/NAME.sqlite3``.
- :class:`ClassStore` -- the open file: :meth:`~ClassStore.add_game` (the class's next game,
  the instructor's setup and seed), :meth:`~ClassStore.add_result` (a student's finished game,
  committed before it returns), :meth:`~ClassStore.results` and
  :meth:`~ClassStore.latest_game` (what a restarted server resumes).
- :func:`export_csv` -- every finished game of a class as CSV, written atomically through
  :mod:`ghostbusters.files` (never over a file without ``force``).

Why it survives a SIGKILL
-------------------------
The file is in WAL mode with ``synchronous=FULL``: a commit returns only after its WAL frames
are fsynced, so a process killed at any moment (or a machine losing power) keeps every game
whose :meth:`~ClassStore.add_result` returned; a game in progress is simply not there. The
standard library's ``sqlite3`` is all it needs; readers (an export while the class runs) never
block the writer.
"""

from __future__ import annotations

import json
import os
import re
import sqlite3
import stat
import threading
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from ghostbusters import files
from ghostbusters.errors import GhostbustersError
from ghostbusters.files import write_bytes
from ghostbusters.values import elide_path
from ghostbusters.web import DEFAULT_CLASS_DIR

SUFFIX = ".sqlite3"
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,63}")
#: ``PRAGMA user_version`` of a class file this module writes.
SCHEMA_VERSION = 1

_SCHEMA = """
CREATE TABLE IF NOT EXISTS games (
    number INTEGER PRIMARY KEY,   -- the class's game 1, 2, ... ("next game" adds one)
    seed INTEGER NOT NULL,
    setup TEXT NOT NULL,          -- JSON: mode, layout, ghosts, sensor, inference
    started TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS results (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    game INTEGER NOT NULL REFERENCES games(number),
    student TEXT NOT NULL,
    session TEXT NOT NULL,        -- a short id of the tab (never its secret token)
    seed INTEGER NOT NULL,        -- the seed played (the game's, unless the tab restarted)
    score INTEGER NOT NULL,
    won INTEGER NOT NULL,
    turns INTEGER NOT NULL,
    caught INTEGER NOT NULL,      -- ghosts caught (eaten in the hunt, busted in bust mode)
    missed INTEGER NOT NULL,      -- busts on an empty cell (bust mode, 0 in the hunt)
    ghosts INTEGER NOT NULL,
    ended TEXT NOT NULL
);
"""

#: The CSV's columns, in order: the class's game, its setup, then the student's result.
CSV_COLUMNS = ("game", "class_seed", "seed", "mode", "layout", "ghosts_spec", "sensor", "inference",
               "student", "session", "score", "won", "turns", "caught", "missed", "ghosts", "ended")
_SETUP_KEYS = ("mode", "layout", "ghosts", "sensor", "inference")
#: A spreadsheet runs a cell starting with one of these as a formula.
_FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def check_class_name(name: str) -> str:
    """``name`` if it can name a class (and its file); one line otherwise."""
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise GhostbustersError(f"--class {elide_path(name)!r}: a class name is 1 to 64 letters, "
                                "digits, '-' or '_', starting with a letter or digit")
    return name


def class_path(name: str, class_dir: files.PathLike = DEFAULT_CLASS_DIR) -> Path:
    """Where class ``name``'s file is (the name checked)."""
    return Path(class_dir) / f"{check_class_name(name)}{SUFFIX}"


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


@dataclass(frozen=True)
class ClassGame:
    """One of the class's games: its number, the instructor's setup and the seed all play."""

    number: int
    seed: int
    setup: dict[str, Any]


def _open_file(path: Path, create: bool) -> None:
    """Refuse a link, a folder or a special file at ``path``; create it (mode 0600, never
    through a link) when ``create`` and missing."""
    label = f"class file {elide_path(path)}"
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        if not create:
            raise GhostbustersError(f"{label}: no such class (no file there)") from None
        # an empty file (SQLite's own start), made by the project's writer: never through a
        # link, never over a file that appeared meanwhile, the class's eyes only
        write_bytes(path, b"", make_parents=True, what="class file", mode=0o600)
        return
    except OSError as exc:
        raise GhostbustersError(f"{label}: {files.os_error_message(exc)}") from None
    if stat.S_ISLNK(st.st_mode):
        raise GhostbustersError(f"{label} is a symbolic link; refusing to open through it")
    if not stat.S_ISREG(st.st_mode):
        raise GhostbustersError(f"{label} is not a regular file")


class ClassStore:
    """A class's SQLite file, open (see the module docstring). Safe to call from any thread:
    one connection, one lock."""

    def __init__(self, path: files.PathLike, create: bool = True) -> None:
        self.path = Path(path)
        _open_file(self.path, create)
        self._lock = threading.Lock()
        try:
            self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
            self._db.row_factory = sqlite3.Row
            version = self._db.execute("PRAGMA user_version").fetchone()[0]
            tables = {r[0] for r in self._db.execute("SELECT name FROM sqlite_master")}
            if version not in (0, SCHEMA_VERSION) or version == 0 and tables:
                raise GhostbustersError(f"class file {elide_path(self.path)}: not a class file "
                                        f"of this version (user_version {version})")
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=FULL")
            self._db.execute("PRAGMA foreign_keys=ON")
            self._db.execute("PRAGMA busy_timeout=5000")
            if version == 0:
                with self._transaction():
                    for statement in _SCHEMA.split(";"):  # not executescript: it commits
                        if statement.strip():
                            self._db.execute(statement)
                    self._db.execute(f"PRAGMA user_version={SCHEMA_VERSION}")
        except sqlite3.Error as exc:
            raise GhostbustersError(f"class file {elide_path(self.path)}: not readable as a class "
                                    f"file ({exc})") from None

    def _transaction(self) -> Any:
        return _Transaction(self._db)

    def close(self) -> None:
        with self._lock:
            self._db.close()

    def __enter__(self) -> ClassStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def add_game(self, seed: int, setup: Mapping[str, Any]) -> ClassGame:
        """Start the class's next game (``setup``'s keys: mode, layout, ghosts, sensor,
        inference); committed before it returns."""
        plain = {k: setup[k] for k in _SETUP_KEYS if k in setup}
        with self._lock, self._transaction():
            row = self._db.execute("SELECT COALESCE(MAX(number), 0) + 1 FROM games").fetchone()
            number = int(row[0])
            self._db.execute("INSERT INTO games (number, seed, setup, started) VALUES (?, ?, ?, ?)",
                             (number, int(seed), json.dumps(plain, sort_keys=True), _now()))
        return ClassGame(number, int(seed), plain)

    def latest_game(self) -> ClassGame | None:
        """The class's current game (the last one started), or ``None`` for a new class."""
        with self._lock:
            row = self._db.execute("SELECT number, seed, setup FROM games "
                                   "ORDER BY number DESC LIMIT 1").fetchone()
        return None if row is None else ClassGame(int(row[0]), int(row[1]), json.loads(row[2]))

    def add_result(self, game: int, student: str, session: str, result: Mapping[str, Any]) -> int:
        """Store a student's finished game of the class's game ``game`` (``result``: score,
        won, turns, caught, missed, ghosts, and the seed played if not the game's); durable when
        it returns. Returns its row id."""
        with self._lock:
            row = self._db.execute("SELECT seed FROM games WHERE number = ?", (int(game),)).fetchone()
        if row is None:
            raise GhostbustersError(f"class file {elide_path(self.path)}: no game {game}")
        seed = result.get("seed")
        values = (int(game), str(student), str(session), int(row[0] if seed is None else seed),
                  int(result["score"]), int(bool(result["won"])),
                  int(result["turns"]), int(result.get("caught", 0)), int(result.get("missed", 0)),
                  int(result["ghosts"]), _now())
        with self._lock, self._transaction():
            cursor = self._db.execute(
                "INSERT INTO results (game, student, session, seed, score, won, turns, caught, "
                "missed, ghosts, ended) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", values)
        return int(cursor.lastrowid or 0)

    def count(self) -> int:
        """How many games have finished (without reading them: the instructor page asks every
        second)."""
        with self._lock:
            return int(self._db.execute("SELECT COUNT(*) FROM results").fetchone()[0])

    def results(self, game: int | None = None) -> list[dict[str, Any]]:
        """Every finished game (of the class's game ``game`` only, if given), oldest first, as
        :data:`CSV_COLUMNS` dicts."""
        query = ("SELECT r.*, g.seed AS class_seed, g.setup FROM results r "
                 "JOIN games g ON g.number = r.game"
                 + (" WHERE r.game = ?" if game is not None else "") + " ORDER BY r.id")
        with self._lock:
            rows = self._db.execute(query, () if game is None else (int(game),)).fetchall()
        out = []
        for row in rows:
            setup = json.loads(row["setup"])
            plain = dict(row)
            plain.update({"mode": setup.get("mode", ""), "layout": setup.get("layout", ""),
                          "ghosts_spec": setup.get("ghosts", ""), "sensor": setup.get("sensor", ""),
                          "inference": setup.get("inference", ""), "won": bool(row["won"])})
            out.append({k: plain[k] for k in CSV_COLUMNS})
        return out


class _Transaction:
    """``BEGIN IMMEDIATE`` ... ``COMMIT`` (``ROLLBACK`` on any way out by an exception)."""

    def __init__(self, db: sqlite3.Connection) -> None:
        self.db = db

    def __enter__(self) -> None:
        self.db.execute("BEGIN IMMEDIATE")

    def __exit__(self, kind: object, exc: object, tb: object) -> None:
        self.db.execute("ROLLBACK" if kind is not None else "COMMIT")


def _cell(value: Any) -> Any:
    """A text cell a spreadsheet would run as a formula, quoted so it is shown as text."""
    return "'" + value if isinstance(value, str) and value.startswith(_FORMULA_START) else value


def export_csv(name: str, out: files.PathLike, class_dir: files.PathLike = DEFAULT_CLASS_DIR,
               force: bool = False) -> int:
    """Write class ``name``'s finished games to the CSV ``out`` (a header and one row per game);
    returns how many. The class must exist; ``out`` is refused if it exists, without ``force``."""
    files.check_output(out, force=force, what="--export")
    with ClassStore(class_path(name, class_dir), create=False) as store:
        rows = store.results()
    files.write_csv(out, [{k: _cell(v) for k, v in row.items()} for row in rows],
                    fieldnames=CSV_COLUMNS, force=force, what="--export")
    return len(rows)
