"""Game records: a played game as plain JSON, written by a listener and read back validated.

The map of this module
----------------------
- :class:`GameRecord` -- a game's :class:`~ghostbusters.world.World`, its seed and its
  evidence per turn, with the true ghost cells kept apart (for evaluation only).
- :class:`Recorder` -- a :class:`~ghostbusters.game.loop.Listener` that builds the record as
  the game is played and writes it when the game ends (or on :meth:`Recorder.save`).
- :func:`write_record`, :func:`read_record` -- to and from a file; :func:`record_to_dict`,
  :func:`record_from_dict` -- to and from the JSON value. Reading validates everything and
  raises :class:`~ghostbusters.errors.GhostbustersError` with a one-line message.
- :func:`record_path` -- the file of one game of many (``game.json`` -> ``game-17.json``).

The schema (version 1)
----------------------
One JSON object; cells are flat indices of the board that ``layout.text`` parses to (ordered
by ``y`` then ``x``, ``y = 0`` at the bottom), readings are the sensor's integer readings
(for the colour sensor, indices into its labels), ``null`` once a ghost is captured::

    {
      "format": "ghostbusters-record",       constant
      "version": 1,                          this schema
      "layout": {"name": str, "text": str, "cells": int},   cells = n, a consistency check
      "ghosts": [{"model": str, "params": {str: number}}, ...],   one per ghost, G >= 1
      "sensor": {"name": str, "params": {str: number}},
      "seed": int or null,
      "max_moves": int,
      "turns": {
        "pacman":   [int, ...],                  T >= 1: Pacman's cell at turn 0..T-1
        "readings": [[int or null, ...], ...]    T rows of G: the readings taken there
      },
      "truth": {"ghosts": [[int, ...], ...]}     optional; T rows of G true cells, -1 captured
      "result": {...} or null,                   optional; won, score, moves, captured
      "meta": {...}                              optional, free-form (e.g. agent, inference)
    }

Rules checked on reading: every key above with its type; ``T >= 1`` and every row of ``G``;
cells in ``0..n-1``; Pacman moves to a neighbouring cell or stays each turn; readings in the
sensor's range, never ``null`` at turn 0, and once ``null`` always ``null``; true cells in
``-1..n-1`` and ``-1`` exactly where the reading is ``null``. Inference gets only ``turns``;
``truth`` exists to score it afterwards. Before any of that, reading is capped: at most
:data:`MAX_RECORD_BYTES` and at most what the memory budget can parse are read, whatever the
file is (``/dev/zero`` too), and a whole number of more digits than Python reads (4,300), or
``NaN``/``Infinity``, is refused while parsing; whole numbers beyond int64 are out of range.
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np

from ghostbusters import budget
from ghostbusters.board import Board, parse_layout
from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import Evidence, hunt_sequence
from ghostbusters.files import read_capped, write_text
from ghostbusters.game.loop import GameResult, Listener, TurnEvent
from ghostbusters.game.rules import Game, Streams
from ghostbusters.models.ghosts import GhostModel, make_ghost_model
from ghostbusters.models.sensors import Sensor, make_sensor
from ghostbusters.values import elide, is_finite
from ghostbusters.world import World

FORMAT = "ghostbusters-record"
VERSION = 1
#: The largest record file read, in bytes.
MAX_RECORD_BYTES = 512 * 1024 * 1024


@dataclass(frozen=True, eq=False)
class GameRecord:
    """One game's world and evidence.

    Attributes
    ----------
    world : the world (board, ghost models -- equal specs share one object --, sensor,
        move limit).
    seed : the game's seed (``None`` if unseeded).
    pacman : (T,) Pacman's cell at each turn.
    readings : (T, G) each ghost's reading, ``-1`` once captured.
    truth : (T, G) the true ghost cells, ``-1`` once captured; ``None`` if not recorded.
    result : how the game ended (``won``, ``score``, ``moves``, ``captured``), if it did.
    meta : free-form notes (agent, inference, ...).
    """

    world: World
    seed: int | None
    pacman: np.ndarray
    readings: np.ndarray
    truth: np.ndarray | None = None
    result: dict[str, Any] | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def board(self) -> Board:
        return self.world.board

    @property
    def ghost_models(self) -> tuple[GhostModel, ...]:
        return self.world.ghost_models

    @property
    def sensor(self) -> Sensor:
        return self.world.sensor

    @property
    def max_moves(self) -> int:
        return self.world.max_moves

    @property
    def turns(self) -> int:
        return int(self.pacman.shape[0])

    @property
    def num_ghosts(self) -> int:
        return len(self.ghost_models)

    def evidence(self, t: int) -> Evidence:
        """What Pacman knew at turn ``t`` (exactly what the game gave him)."""
        readings = self.readings[t]
        return Evidence.hunt(self.board, self.sensor, t, int(self.pacman[t]), readings,
                             readings < 0)

    def evidences(self) -> list[Evidence]:
        """The evidence of every turn, in order."""
        evidences: list[Evidence] = hunt_sequence(self.board, self.sensor, self.pacman,
                                                  self.readings)
        return evidences


class Recorder(Listener):
    """Records a game as it is played; writes it to ``path`` (if given) when the game ends.

    The record so far is :attr:`record`; :meth:`save` writes it at any time (a front end that
    quits early saves a partial record with ``result`` null).
    """

    def __init__(self, path: str | os.PathLike[str] | None = None, seed: int | None = None,
                 meta: dict[str, Any] | None = None, force: bool = False,
                 make_parents: bool = False) -> None:
        self.path = Path(path) if path is not None else None
        self.force = force
        self.make_parents = make_parents
        self._wrote: Path | None = None  # the file this recorder last wrote
        self.seed = seed
        self.meta = dict(meta or {})
        self._game: Game | None = None
        self._pacman: list[int] = []
        self._readings: list[list[int]] = []
        self._truth: list[list[int]] = []
        self._result: dict[str, Any] | None = None

    def on_start(self, game: Game, streams: Streams) -> None:
        self._game = game
        self._pacman, self._readings, self._truth, self._result = [], [], [], None

    def on_turn(self, event: TurnEvent) -> None:
        ev = event.evidence
        self._pacman.append(cast(int, ev.pacman))  # a hunt's evidence: his cell, an int
        self._readings.append(ev.readings.tolist())
        self._truth.append([int(c) for c in event.ghosts.tolist()])

    def on_end(self, result: GameResult) -> None:
        if result.seed is not None:
            self.seed = result.seed
        self._result = {"won": bool(result.won), "score": int(result.score),
                        "moves": int(result.moves), "captured": int(result.captured)}
        if self.path is not None:
            self.save(self.path)

    @property
    def record(self) -> GameRecord:
        """The game recorded so far."""
        if self._game is None or not self._pacman:
            raise GhostbustersError("nothing recorded yet: the game has not started")
        game = self._game
        return GameRecord(
            world=game.world,
            seed=self.seed,
            pacman=np.array(self._pacman, dtype=np.int64),
            readings=np.array(self._readings, dtype=np.int64).reshape(len(self._pacman), -1),
            truth=np.array(self._truth, dtype=np.int64).reshape(len(self._pacman), -1),
            result=self._result,
            meta=self.meta,
        )

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the record so far; a file this recorder wrote before is replaced (a game left
        early and saved, then ended), any other only with ``force``."""
        force = self.force or self._wrote == Path(path)
        write_record(self.record, path, force=force, make_parents=self.make_parents)
        self._wrote = Path(path)


def record_path(path: str | os.PathLike[str], seed: int | None) -> Path:
    """``game.json`` with the seed before the suffix: ``game-17.json`` (one file per game)."""
    p = Path(path)
    return p.with_name(f"{p.stem}-{seed if seed is not None else 'unseeded'}{p.suffix}")


def _model_entry(model: GhostModel | Sensor, key: str) -> dict[str, Any]:
    return {key: model.name, "params": {k: float(v) for k, v in model.params().items()}}


def record_to_dict(record: GameRecord) -> dict[str, Any]:
    """The JSON value of ``record`` (see the module docstring)."""
    data: dict[str, Any] = {
        "format": FORMAT,
        "version": VERSION,
        "layout": {"name": record.board.name, "text": record.board.text, "cells": record.board.n},
        "ghosts": [_model_entry(m, "model") for m in record.ghost_models],
        "sensor": _model_entry(record.sensor, "name"),
        "seed": record.seed,
        "max_moves": int(record.max_moves),
        "turns": {
            "pacman": record.pacman.tolist(),
            "readings": [[None if r < 0 else r for r in row] for row in record.readings.tolist()],
        },
    }
    if record.truth is not None:
        data["truth"] = {"ghosts": record.truth.tolist()}
    data["result"] = record.result
    data["meta"] = record.meta
    return data


def write_record(record: GameRecord, path: str | os.PathLike[str], force: bool = False,
                 make_parents: bool = False) -> None:
    """Write ``record`` as JSON through :func:`ghostbusters.files.write_text`: whole or not at
    all, never over an existing file unless ``force``, never through a symbolic link."""
    text = json.dumps(record_to_dict(record), separators=(",", ":")) + "\n"
    write_text(path, text, force=force, make_parents=make_parents)


class _Checker:
    """Type checks that name the offending key in a one-line error."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, message: str) -> GhostbustersError:
        return GhostbustersError(f"{self.source}: bad game record: {message}")

    def get(self, obj: dict[str, Any], key: str, where: str, kind: type | tuple[type, ...],
            optional: bool = False) -> Any:
        name = f"{where}.{key}" if where else key
        if key not in obj:
            if optional:
                return None
            raise self.fail(f"missing key {name!r}")
        value = obj[key]
        if optional and value is None:
            return None
        if not self.is_kind(value, kind):
            raise self.fail(f"{name!r} must be {self.kind_name(kind)}, not {type(value).__name__}")
        return value

    @staticmethod
    def is_kind(value: Any, kind: type | tuple[type, ...]) -> bool:
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if isinstance(value, bool) and bool not in kinds:
            return False  # JSON true is not a number here
        return isinstance(value, kinds)

    @staticmethod
    def kind_name(kind: type | tuple[type, ...]) -> str:
        names = {dict: "an object", list: "a list", str: "a string", int: "a whole number",
                 float: "a number", bool: "true or false"}
        kinds = kind if isinstance(kind, tuple) else (kind,)
        return " or ".join(names.get(k, k.__name__) for k in kinds)

    def params(self, obj: dict[str, Any], where: str) -> str:
        params = self.get(obj, "params", where, dict)
        for k, v in params.items():
            if not is_finite(v):  # 10**400 too: no float holds it
                raise self.fail(f"{where}.params.{elide(k)} = {elide(v)} must be a finite number")
        return ",".join(f"{k}={float(v)!r}" for k, v in params.items())

    def int_table(self, rows: Any, where: str, width: int, nullable: bool) -> np.ndarray:
        """A (len(rows), width) int array; ``null`` becomes -1 where allowed, and a negative
        number written where ``null`` is allowed becomes at most -2 (so that range checks
        refuse it: only ``null`` means captured)."""
        if not isinstance(rows, list):
            raise self.fail(f"{where!r} must be a list")
        fast = whole_numbers(rows, (len(rows), width), nullable)
        if fast is not None:
            return fast
        # Something is off: find the first offending entry, in order, for the message.
        out = np.empty((len(rows), width), dtype=np.int64)
        for t, row in enumerate(rows):
            if not isinstance(row, list):
                raise self.fail(f"{where}[{t}] must be a list")
            if len(row) != width:
                raise self.fail(f"{where}[{t}] has {len(row)} entries for {width} ghosts")
            for g, v in enumerate(row):
                if v is None and nullable:
                    out[t, g] = -1
                elif self.is_kind(v, int):
                    out[t, g] = min(clamp_int64(v), -2) if nullable and v < 0 else clamp_int64(v)
                else:
                    raise self.fail(f"{where}[{t}][{g}] must be a whole number"
                                    + (" or null" if nullable else ""))
        return out


def record_from_dict(data: Any, source: str = "<record>") -> GameRecord:
    """A validated :class:`GameRecord` from a JSON value; a one-line error if anything is off."""
    c = _Checker(source)
    if not isinstance(data, dict):
        raise c.fail("the top level must be a JSON object")
    if data.get("format") != FORMAT:
        raise c.fail(f"'format' must be {FORMAT!r} (is this a game record?)")
    version = c.get(data, "version", "", int)
    if version != VERSION:
        raise c.fail(f"unsupported version {version} (this ghostbusters reads version {VERSION})")

    layout = c.get(data, "layout", "", dict)
    text = c.get(layout, "text", "layout", str)
    name = c.get(layout, "name", "layout", str)
    cells = c.get(layout, "cells", "layout", int)
    try:
        board = parse_layout(text, source=f"{source}:layout", name=name)
    except GhostbustersError as exc:
        raise c.fail(f"its map does not parse: {exc}") from None
    if cells != board.n:
        raise c.fail(f"layout.cells is {cells} but the map has {board.n} cells")

    entries = c.get(data, "ghosts", "", list)
    if not entries:
        raise c.fail("'ghosts' is empty")
    models: dict[str, GhostModel] = {}
    ghost_models = []
    for g, entry in enumerate(entries):
        where = f"ghosts[{g}]"
        if not isinstance(entry, dict):
            raise c.fail(f"{where} must be an object")
        spec = c.get(entry, "model", where, str)
        params = c.params(entry, where)
        spec = f"{spec}:{params}" if params else spec
        if spec not in models:
            try:
                models[spec] = make_ghost_model(spec)
            except GhostbustersError as exc:
                raise c.fail(f"{where}: {exc}") from None
        ghost_models.append(models[spec])
    if len(ghost_models) > len(board.ghost_starts):
        raise c.fail(f"{len(ghost_models)} ghosts on a map with {len(board.ghost_starts)} starts")
    num_ghosts = len(ghost_models)

    entry = c.get(data, "sensor", "", dict)
    params = c.params(entry, "sensor")
    spec = c.get(entry, "name", "sensor", str)
    try:
        sensor = make_sensor(f"{spec}:{params}" if params else spec)
    except GhostbustersError as exc:
        raise c.fail(f"sensor: {exc}") from None

    seed = c.get(data, "seed", "", int, optional=True)
    if seed is not None and seed < 0:
        raise c.fail("'seed' must be 0 or more")
    max_moves = c.get(data, "max_moves", "", int)
    if max_moves < 1:
        raise c.fail("'max_moves' must be at least 1")

    turns = c.get(data, "turns", "", dict)
    pacman_list = c.get(turns, "pacman", "turns", list)
    if not pacman_list:
        raise c.fail("'turns.pacman' is empty: a record has at least turn 0")
    pacman = whole_numbers(pacman_list, (len(pacman_list),), nullable=False)
    if pacman is None:
        if not all(c.is_kind(v, int) for v in pacman_list):
            raise c.fail("'turns.pacman' must hold whole numbers")
        pacman = np.array([clamp_int64(v) for v in pacman_list], dtype=np.int64)
    steps = len(pacman)
    raw = c.get(turns, "readings", "turns", list)
    if len(raw) != steps:
        raise c.fail(f"'turns.readings' has {len(raw)} rows for {steps} turns")
    readings = c.int_table(raw, "turns.readings", num_ghosts, nullable=True)

    bad = np.flatnonzero((pacman < 0) | (pacman >= board.n))
    if bad.size:
        t = int(bad[0])
        raise c.fail(f"turns.pacman[{t}] = {pacman[t]} is not a cell (0..{board.n - 1})")
    steps_ok = (board.neighbours[pacman[:-1]] == pacman[1:, None]).any(axis=1)
    if not steps_ok.all():
        t = int(np.flatnonzero(~steps_ok)[0]) + 1
        raise c.fail(f"turns.pacman[{t}]: Pacman cannot move from cell {pacman[t - 1]} "
                     f"to {pacman[t]} in one turn")
    limit = sensor.table(board).shape[1]
    bad_r = np.argwhere((readings < -1) | (readings >= limit))
    if bad_r.size:
        t, g = (int(v) for v in bad_r[0])
        raise c.fail(f"turns.readings[{t}][{g}] = {raw[t][g]} is not a {sensor.name} reading "
                     f"(0..{limit - 1})")
    if (readings[0] < 0).any():
        raise c.fail("a ghost has no reading at turn 0 (ghosts start alive)")
    revived = (readings[1:] >= 0) & (readings[:-1] < 0)
    if revived.any():
        t, g = (int(v) for v in np.argwhere(revived)[0])
        raise c.fail(f"turns.readings[{t + 1}][{g}]: ghost {g + 1} has a reading after its capture")

    truth = None
    truth_obj = c.get(data, "truth", "", dict, optional=True)
    if truth_obj is not None:
        rows = c.get(truth_obj, "ghosts", "truth", list)
        if len(rows) != steps:
            raise c.fail(f"'truth.ghosts' has {len(rows)} rows for {steps} turns")
        truth = c.int_table(rows, "truth.ghosts", num_ghosts, nullable=False)
        bad_t = np.argwhere((truth < -1) | (truth >= board.n))
        if bad_t.size:
            t, g = (int(v) for v in bad_t[0])
            raise c.fail(f"truth.ghosts[{t}][{g}] = {truth[t, g]} is not a cell (-1..{board.n - 1})")
        mismatch = np.argwhere((truth < 0) != (readings < 0))
        if mismatch.size:
            t, g = (int(v) for v in mismatch[0])
            raise c.fail(f"truth.ghosts[{t}][{g}] and turns.readings[{t}][{g}] disagree on "
                         "whether the ghost is captured")

    result = c.get(data, "result", "", dict, optional=True)
    meta = c.get(data, "meta", "", dict, optional=True) or {}
    for a in (pacman, readings) + ((truth,) if truth is not None else ()):
        a.flags.writeable = False
    world = World(board, tuple(ghost_models), sensor, max_moves)
    return GameRecord(world=world, seed=seed, pacman=pacman, readings=readings, truth=truth,
                      result=result, meta=meta)


def clamp_int64(value: int) -> int:
    """A JSON integer brought into int64 range: one too large is out of range all the same."""
    return max(-(2**62), min(2**62, value))


#: The object types of JSON values, for :func:`whole_numbers`' vectorised type check.
_TYPE_OF = np.frompyfunc(type, 1, 1)
_INT, _NONE = np.array(int, dtype=object), np.array(type(None), dtype=object)


def whole_numbers(values: list[Any], shape: tuple[int, ...], nullable: bool) -> np.ndarray | None:
    """``values`` (nested lists of JSON ints, and ``null`` where ``nullable``) as an int64 array
    of ``shape`` in a few vectorised steps; ``None`` if anything does not fit (a ragged row, a
    bool, a float, a number beyond int64), for the caller's entry-by-entry check to name it.
    ``null`` becomes -1; a negative number where ``null`` is allowed, at most -2."""
    try:
        obj = np.array(values, dtype=object)
    except ValueError:  # ragged
        return None
    if obj.shape != shape:
        return None
    kinds = _TYPE_OF(obj)
    ints = np.asarray(kinds == _INT, dtype=bool)  # exactly int: bool is not a number here
    nulls = np.asarray(kinds == _NONE, dtype=bool) if nullable else np.zeros(shape, bool)
    if not (ints | nulls).all():
        return None
    out = np.full(shape, -1, dtype=np.int64)
    try:
        out[ints] = obj[ints].astype(np.int64)
    except OverflowError:
        return None
    if nullable:
        np.minimum(out, -2, out=out, where=ints & (out < 0))
    return out


def read_record(path: str | os.PathLike[str]) -> GameRecord:
    """Read and validate a record file; a one-line :class:`GhostbustersError` if it is bad."""
    source = str(path)
    # Parsing JSON takes many times the text's size: the budget caps what is read.
    affordable = budget.get_budget() // budget.JSON_BYTES_PER_BYTE
    limit = min(MAX_RECORD_BYTES, affordable)
    why = ("the most a record may be" if limit == MAX_RECORD_BYTES else
           f"the most the memory budget of {budget.human(budget.get_budget())} lets a record "
           "be parsed from (--memory-budget SIZE to change it)")
    raw = read_capped(path, limit, what="record", why=why)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise GhostbustersError(f"{source}: not a game record (not UTF-8 text)") from None
    if not text.strip():
        raise GhostbustersError(f"{source}: the file is empty, not a game record")
    try:
        data = json.loads(text, parse_constant=_parse_constant)
    except json.JSONDecodeError as exc:
        if exc.pos >= len(text.rstrip()):
            raise GhostbustersError(
                f"{source}: the record ends early (truncated?) at line {exc.lineno}"
            ) from None
        raise GhostbustersError(
            f"{source}: not a JSON game record: {exc.msg} at line {exc.lineno} col {exc.colno}"
        ) from None
    except RecursionError:
        raise GhostbustersError(f"{source}: not a game record (nested too deeply)") from None
    except _NumberError as exc:
        raise GhostbustersError(f"{source}: bad game record: {exc}") from None
    except ValueError:  # Python's limit on the digits of an int (4,300 by default)
        raise GhostbustersError(f"{source}: bad game record: a whole number too long to read "
                                f"(more than {_int_digit_limit():,} digits)") from None
    return record_from_dict(data, source)


class _NumberError(ValueError):
    """A number no record holds (raised from inside the JSON parser)."""


def _int_digit_limit() -> int:
    return getattr(sys, "get_int_max_str_digits", lambda: 4300)()


def _parse_constant(text: str) -> float:
    raise _NumberError(f"{text} is not a finite number (nor JSON)")
