"""Evidence: what one turn tells Pacman, and the only home of the hunt's rules of evidence.

The map of this module
----------------------
- :class:`Evidence` -- one turn's evidence about every ghost, built once by the game (or by a
  record, bust mode, the grader) through one of its constructors, and read by every filter,
  the smoother, Viterbi, exact-joint and the agents. Nobody else re-derives the rules.
- :class:`GhostEvidence` -- the same evidence seen by a filter of one ghost (the student
  interface): its reading, its likelihood, the ruled-out cells.
- :data:`NO_READING` -- the reading of a ghost that was not read (captured, or no probe).
- :class:`HuntTurns` -- one turn of ``B`` hunts at once, as arrays: the batch form of
  :meth:`Evidence.hunt`, read by the batched exact filter (``run`` of many games, the vector
  env's beliefs); its row ``b`` is game ``b``'s :class:`Evidence`.
- :class:`BustTurns` -- one step of ``B`` bust games at once: the batch form of
  :meth:`Evidence.passage`, :meth:`Evidence.probe` and :meth:`Evidence.busted`.
- :func:`reset_belief`, :func:`rule_out` -- the two rules every form of evidence applies: the
  reset belief (uniform over the cells not ruled out) and "a ruled-out cell, a captured
  ghost: likelihood 0".
- :func:`hunt_sequence` -- a hunt's evidence from arrays (Pacman's cells, readings).

The rules, in one place
-----------------------
:meth:`Evidence.hunt` (a turn of the hunt): the readings are taken on Pacman's cell; a
living ghost was not on Pacman's new cell before it moved (his move would have caught it:
``ruled_out_before``) nor is it there now (``ruled_out``); a captured ghost has left the
board (``captured``, its reading :data:`NO_READING`). :meth:`Evidence.probe` (bust mode): the
readings are taken on the probed cell and nothing is ruled out -- the ghost may sit on it.
:meth:`Evidence.passage` (time passes, no reading) and :meth:`Evidence.busted` (a bust:
nobody left alive is on the busted cell, and a hit captures the ghosts that were there).

What a filter does with it: ``elapse`` gives ``ruled_out_before`` probability 0, then moves
the belief; ``observe`` multiplies by :meth:`Evidence.likelihoods` (the sensor's likelihood of
each reading times 0 on ruled-out cells; all 1 for a living ghost that was not read; a zero
row for a captured ghost) and normalises; when nothing is left (impossible evidence) the
belief becomes :meth:`Evidence.uniform` (uniform over the cells not ruled out) and the filter
counts a reset. Filters that model captures as a state (``joint``, ``exact-joint``) also read
:attr:`Evidence.pacman`, the cell where Pacman catches a ghost during the move.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ghostbusters.board import MANHATTAN_TABLE_CELLS, Board
from ghostbusters.models.sensors import Sensor
from ghostbusters.tables import frozen_copy

#: The reading of a ghost that was not read this turn (captured, or no reading taken).
NO_READING = -1


class Evidence:
    """One turn's evidence (see the module docstring). Immutable; every array it hands out
    (readings, captured, likelihoods, the reset belief) is read-only. A *sealed* evidence's
    arrays are frozen: views of immutable memory that no module can make writeable again
    (:mod:`ghostbusters.tables`). Every constructor seals, but the game's own turn (the
    package's modules read it as it is, no copy a turn); the guard hands a plug-in
    :meth:`sealed`, so what a plug-in writes reaches no other module.

    Attributes
    ----------
    board, sensor : where and how the readings were taken.
    turn : 0 for the first evidence of a game, then one more per time step.
    pacman : Pacman's cell (where ghosts are caught during the move), ``None`` without Pacman.
    sensed_at : the cell the readings were taken on, ``None`` when none was taken.
    readings : (G,) int64, each ghost's reading, :data:`NO_READING` where it was not read.
    captured : (G,) bool, the ghosts captured so far (the one encoding of a capture).
    any_captured : ``captured.any()``.
    ruled_out_before : cells no living ghost was on before this turn's move.
    ruled_out : cells no living ghost is on now.
    """

    # The fields live in one tuple (read through properties, defined after the class): making
    # an evidence is then three slot stores, which the game does every turn.
    __slots__ = ("_f", "_like", "_uniform")
    _f: tuple[Any, ...]
    _like: np.ndarray | None
    _uniform: np.ndarray | None

    def __init__(self, board: Board, sensor: Sensor, turn: int, readings: Any, captured: Any,
                 *, pacman: int | None = None, sensed_at: int | None = None,
                 ruled_out_before: Sequence[int] = (), ruled_out: Sequence[int] = ()) -> None:
        pacman = None if pacman is None else int(pacman)
        sensed_at = None if sensed_at is None else int(sensed_at)
        # Arrays end up copied into immutable memory (:func:`~ghostbusters.tables.frozen_copy`).
        captured = np.asarray(captured, dtype=np.bool_)
        readings = np.asarray(readings, dtype=np.int64)
        if readings.shape != captured.shape or readings.ndim != 1:
            raise ValueError(f"{readings.shape} readings for {captured.shape} ghosts")
        any_captured = bool(captured.any())
        if sensed_at is None:
            readings = np.full(readings.shape, NO_READING, dtype=np.int64)
        elif any_captured and (readings[captured] != NO_READING).any():
            readings = readings.copy()
            readings[captured] = NO_READING
        readings, captured = frozen_copy(readings), frozen_copy(captured)
        # Living ghosts without a reading (none in the hunt, where every living ghost is read).
        unread = 0 if sensed_at is None else (
            int(np.count_nonzero(readings == NO_READING)) - int(np.count_nonzero(captured)))
        self._set((board, sensor, int(turn), pacman, sensed_at, readings, captured,
                   tuple(int(c) for c in ruled_out_before), tuple(int(c) for c in ruled_out),
                   any_captured, unread, True))

    def _set(self, fields: tuple[Any, ...]) -> None:
        store = object.__setattr__
        store(self, "_f", fields)
        store(self, "_like", None)
        store(self, "_uniform", None)

    def lean(self) -> Evidence:
        """The same evidence without what it has computed and cached (its likelihoods, its
        reset belief): what a history of many turns keeps, ``(G, n)`` smaller each turn."""
        ev = object.__new__(type(self))
        ev._set(self._f)
        return ev

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("Evidence is immutable")

    def __reduce__(self) -> tuple[Any, ...]:
        return (Evidence.from_plain, (self.board, self.sensor, self.to_plain()))

    # -- the fields (one tuple: see ``__slots__``) --------------------------------------------
    @property
    def board(self) -> Board:
        return self._f[0]  # type: ignore[no-any-return]

    @property
    def sensor(self) -> Sensor:
        return self._f[1]  # type: ignore[no-any-return]

    @property
    def turn(self) -> int:
        return self._f[2]  # type: ignore[no-any-return]

    @property
    def pacman(self) -> int | None:
        return self._f[3]  # type: ignore[no-any-return]

    @property
    def sensed_at(self) -> int | None:
        return self._f[4]  # type: ignore[no-any-return]

    @property
    def readings(self) -> np.ndarray:
        return self._f[5]  # type: ignore[no-any-return]

    @property
    def captured(self) -> np.ndarray:
        return self._f[6]  # type: ignore[no-any-return]

    @property
    def ruled_out_before(self) -> tuple[int, ...]:
        return self._f[7]  # type: ignore[no-any-return]

    @property
    def ruled_out(self) -> tuple[int, ...]:
        return self._f[8]  # type: ignore[no-any-return]

    @property
    def any_captured(self) -> bool:
        return self._f[9]  # type: ignore[no-any-return]

    @property
    def _unread(self) -> int:
        return self._f[10]  # type: ignore[no-any-return]

    @property
    def is_sealed(self) -> bool:
        """Whether every array it hands out is frozen (see the class docstring)."""
        return self._f[11]  # type: ignore[no-any-return]

    def sealed(self) -> Evidence:
        """This evidence with every array frozen: itself when it already is, else a copy
        (its likelihoods and reset belief, if computed, copied too: the same numbers)."""
        if self.is_sealed:
            return self
        f = self._f
        ev = object.__new__(type(self))
        ev._set((*f[:5], frozen_copy(f[5]), frozen_copy(f[6]), *f[7:11], True))
        for name in ("_like", "_uniform"):
            cached = object.__getattribute__(self, name)
            if cached is not None:
                object.__setattr__(ev, name, frozen_copy(cached))
        return ev

    # -- the rules -------------------------------------------------------------------------
    @classmethod
    def hunt(cls, board: Board, sensor: Sensor, turn: int, pacman: int, readings: Any,
             captured: Any, any_captured: bool | None = None, sealed: bool = True) -> Evidence:
        """A turn of the hunt: readings on Pacman's cell, one per living ghost (a captured
        ghost's entry is ignored); no living ghost there, before the move (from turn 1 on:
        there was a move) or now. ``any_captured`` may say ``captured.any()`` (the game
        knows it). ``sealed=False`` (the game's own turn) takes ``readings`` and ``captured``
        as they are, read-only arrays the caller never writes again, without a copy."""
        captured = np.asarray(captured, dtype=np.bool_)
        readings = np.asarray(readings, dtype=np.int64)
        if any_captured is None:
            any_captured = bool(captured.any())
        if readings.shape != captured.shape or readings.ndim != 1:
            raise ValueError(f"{readings.shape} readings for {captured.shape} ghosts")
        if any_captured and (readings[captured] != NO_READING).any():
            readings = np.where(captured, NO_READING, readings)
            readings.setflags(write=False)
        if sealed:  # copied into immutable memory: no module can make them writeable again
            readings, captured = frozen_copy(readings), frozen_copy(captured)
        pacman = int(pacman)
        ev = object.__new__(cls)
        ev._set((board, sensor, int(turn), pacman, pacman, readings, captured,
                 (pacman,) if turn > 0 else (), (pacman,),
                 any_captured, 0, sealed))  # every living ghost is read in the hunt
        return ev

    @classmethod
    def probe(cls, board: Board, sensor: Sensor, turn: int, cell: int, readings: Any,
              captured: Any) -> Evidence:
        """Bust mode: readings taken on a probed cell, which nothing rules out."""
        return cls(board, sensor, turn, readings, captured, sensed_at=cell)

    @classmethod
    def passage(cls, board: Board, sensor: Sensor, turn: int, captured: Any) -> Evidence:
        """Time passes with no reading (bust mode's time step)."""
        captured = np.asarray(captured, dtype=bool)
        return cls(board, sensor, turn, np.full(captured.shape, NO_READING), captured)

    @classmethod
    def busted(cls, board: Board, sensor: Sensor, turn: int, cell: int,
               captured: Any) -> Evidence:
        """A bust on ``cell``: the ghosts there are captured (in ``captured``), and no ghost
        still alive is on it (a missed bust rules the cell out)."""
        captured = np.asarray(captured, dtype=bool)
        return cls(board, sensor, turn, np.full(captured.shape, NO_READING), captured,
                   ruled_out=(cell,))

    # -- reading it ------------------------------------------------------------------------
    @property
    def num_ghosts(self) -> int:
        return int(self.captured.shape[0])

    @property
    def read(self) -> np.ndarray:
        """(G,) bool: the ghosts with a reading this turn."""
        read: np.ndarray = self.readings != NO_READING
        return read

    def reading(self, g: int) -> int | None:
        """Ghost ``g``'s reading, ``None`` when it was not read."""
        r = int(self.readings[g])
        return None if r == NO_READING else r

    def reading_list(self) -> list[int | None]:
        """Every ghost's reading, ``None`` where not read (for display and records)."""
        return [None if r == NO_READING else r for r in self.readings.tolist()]

    def likelihoods(self) -> np.ndarray:
        """(G, n) ``P(this turn's evidence | ghost on cell)``, computed once (read-only).

        The sensor's likelihood of the ghost's reading (all 1 when it was not read), 0 on the
        ruled-out cells; a zero row for a captured ghost.
        """
        if self._like is None:
            board = self.board
            if self.sensed_at is None:
                like = np.ones((self.num_ghosts, board.n))
            elif not self._unread:  # every living ghost read: the hunt (captured rows: below)
                readings = np.maximum(self.readings, 0) if self.any_captured else self.readings
                like = self.sensor.likelihoods(board, readings, self.sensed_at)
            else:
                read = self.read
                like = self.sensor.likelihoods(board, np.where(read, self.readings, 0),
                                               self.sensed_at)
                like[~read] = 1.0
            rule_out(like, (self.ruled_out,), self.captured if self.any_captured else None)
            like = _shared(like, self.is_sealed)  # every module of the turn reads it
            object.__setattr__(self, "_like", like)
            return like
        return self._like

    def likelihood(self, g: int) -> np.ndarray:
        """(n,) ghost ``g``'s row of :meth:`likelihoods`."""
        row: np.ndarray = self.likelihoods()[g]
        return row

    def likelihood_at(self, g: int | np.ndarray, cells: np.ndarray,
                      out: np.ndarray | None = None, work: Any = None) -> np.ndarray:
        """``P(evidence | cell)`` for an array of cells, ``O(cells)`` (the particle filters').

        ``g`` is one ghost (``cells`` any shape) or a ``(G,)`` array of ghosts (``cells``
        ``(G, N)``). The same numbers as :meth:`likelihoods` gives for those cells, computed
        without touching every cell; a captured ghost's cells get 0. ``out`` and ``work`` as
        in :meth:`~ghostbusters.models.sensors.Sensor.cell_likelihood`.
        """
        ghosts = np.asarray(g)
        readings = self.readings[ghosts]
        if self.sensed_at is None:
            like = np.ones(cells.shape) if out is None else _fill(out, 1.0)
            rest = self.ruled_out
        else:
            # Pacman's cell is ruled out in the hunt: a zero at distance 0 says it for free.
            zero_at = self.sensed_at in self.ruled_out
            like = self.sensor.cell_likelihood(self.board, cells, np.maximum(readings, 0),
                                               self.sensed_at, zero_at, out, work)
            rest = tuple(c for c in self.ruled_out if c != self.sensed_at) if zero_at \
                else self.ruled_out
            unread = readings == NO_READING
            if unread.any():
                if ghosts.ndim == 0:
                    like.fill(1.0)
                else:
                    like[unread] = 1.0
        for c in rest:
            like[cells == c] = 0.0
        dead = self.captured[ghosts]
        if dead.any():
            if ghosts.ndim == 0:
                like.fill(0.0)
            else:
                like[dead] = 0.0
        return like

    def uniform(self) -> np.ndarray:
        """(n,) the reset belief for impossible evidence: uniform over the cells not ruled out
        (read-only)."""
        if self._uniform is None:
            out = _shared(reset_belief(self.board.n, np.array([self.ruled_out], dtype=np.int64))[0],
                          self.is_sealed)
            object.__setattr__(self, "_uniform", out)
            return out
        return self._uniform

    def ghost(self, g: int) -> GhostEvidence:
        """The evidence about ghost ``g`` alone."""
        return GhostEvidence(self, g)

    def __repr__(self) -> str:
        return (f"Evidence(turn={self.turn}, pacman={self.pacman}, sensed_at={self.sensed_at}, "
                f"readings={self.reading_list()}, captured={self.captured.tolist()}, "
                f"ruled_out_before={self.ruled_out_before}, ruled_out={self.ruled_out})")

    def to_plain(self) -> dict[str, Any]:
        """The evidence as plain JSON data (everything but the board and sensor)."""
        return {"turn": self.turn, "pacman": self.pacman, "sensed_at": self.sensed_at,
                "readings": self.readings.tolist(), "captured": self.captured.tolist(),
                "ruled_out_before": list(self.ruled_out_before),
                "ruled_out": list(self.ruled_out)}

    @classmethod
    def from_plain(cls, board: Board, sensor: Sensor, data: dict[str, Any]) -> Evidence:
        """The inverse of :meth:`to_plain` (cells checked against the board)."""
        n = board.n

        def cell(v: Any) -> int:
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < n:
                raise ValueError(f"{v!r} is not a cell (0..{n - 1})")
            return v

        def maybe_cell(v: Any) -> int | None:
            return None if v is None else cell(v)

        return cls(board, sensor, int(data["turn"]), data["readings"], data["captured"],
                   pacman=maybe_cell(data.get("pacman")),
                   sensed_at=maybe_cell(data.get("sensed_at")),
                   ruled_out_before=[cell(c) for c in data.get("ruled_out_before", ())],
                   ruled_out=[cell(c) for c in data.get("ruled_out", ())])


def reset_belief(n: int, ruled_out: np.ndarray) -> np.ndarray:
    """(m, n) the belief a filter resets to after impossible evidence, one row per row of
    ``ruled_out`` ((m, k) cells, ``n`` for none): uniform over the cells not ruled out
    (over every cell if every cell is)."""
    out = np.ones((ruled_out.shape[0], n + 1))
    out[np.arange(ruled_out.shape[0])[:, None], ruled_out] = 0.0
    out = out[:, :n]
    out[~out.any(axis=1)] = 1.0
    belief: np.ndarray = out / out.sum(axis=1, keepdims=True)
    return belief


def rule_out(like: np.ndarray, cells: np.ndarray | Sequence[Sequence[int]],
             captured: np.ndarray | None) -> np.ndarray:
    """In place: likelihood 0 on the ruled-out ``cells`` ((B, k), ``n`` for none) of every
    ghost of ``like`` ((B, G, n); one game's may be (G, n), its ``captured`` (G,)), and on
    every cell of a ``captured`` ghost ((B, G))."""
    n = like.shape[-1]
    if len(cells) == 1:  # one game (the common call): a cell or two, no index arrays
        for c in (cells[0].tolist() if isinstance(cells, np.ndarray) else cells[0]):
            if c < n:
                like[..., c] = 0.0
    else:
        cells = np.asarray(cells)
        games = np.arange(cells.shape[0])
        for column in cells.T:  # a cell or two per game
            keep = column < n
            like[games[keep], :, column[keep]] = 0.0
    if captured is not None:
        like[captured] = 0.0
    return like


class HuntTurns:
    """One turn of ``B`` hunts at once (the batch form of :meth:`Evidence.hunt`).

    Attributes
    ----------
    board, sensor : where and how the readings were taken.
    pacman : (B,) Pacman's cell in each game (the readings are taken there).
    readings : (B, G) each ghost's reading, :data:`NO_READING` for a captured ghost.
    captured : (B, G) the ghosts captured so far.
    turn : (B,) each game's turn (0: no move made, so nothing was ruled out before).

    The arrays are the batch's own, read by the built-in batched exact filter; a module of one
    game is handed :meth:`game`'s evidence instead, whose arrays are frozen copies.
    """

    __slots__ = ("board", "captured", "pacman", "readings", "sensor", "turn")

    def __init__(self, board: Board, sensor: Sensor, pacman: np.ndarray, readings: np.ndarray,
                 captured: np.ndarray, turn: np.ndarray) -> None:
        self.board, self.sensor = board, sensor
        self.pacman, self.readings, self.captured, self.turn = pacman, readings, captured, turn

    def ruled_out(self) -> np.ndarray:
        """(B, 1) the cell no living ghost is on now: Pacman's (a ghost there is caught)."""
        return self.pacman[:, None]

    def ruled_out_before(self) -> np.ndarray:
        """(B, 1) the cell no living ghost was on before the move: Pacman's new cell (his move
        would have caught it); none at turn 0."""
        return np.where(self.turn > 0, self.pacman, self.board.n)[:, None]

    def reset_rows(self, games: np.ndarray) -> np.ndarray:
        """(m, n) the reset belief of each of ``games``."""
        return reset_belief(self.board.n, self.ruled_out()[games])

    def likelihoods(self, rows: np.ndarray | None = None) -> np.ndarray:
        """(B, G, n) ``P(this turn's evidence | ghost on cell)`` (or those of the games
        ``rows``): the sensor's likelihood of each reading, 0 on the ruled-out cells, a zero
        row for a captured ghost."""
        board = self.board
        pacman = self.pacman if rows is None else self.pacman[rows]
        captured = self.captured if rows is None else self.captured[rows]
        readings = self.readings if rows is None else self.readings[rows]
        if board.n <= MANHATTAN_TABLE_CELLS:
            dist = board.manhattan_table()[pacman]
        else:
            dist = np.stack([board.manhattan(int(c), keep=False) for c in pacman.tolist()])
        table = self.sensor.table(board)
        like = table[dist[:, None, :], np.where(captured, 0, readings)[:, :, None]]
        return rule_out(like, pacman[:, None], captured)

    def game(self, b: int) -> Evidence:
        """Game ``b``'s evidence (the evidence copies its rows into frozen memory)."""
        return Evidence.hunt(self.board, self.sensor, int(self.turn[b]), int(self.pacman[b]),
                             self.readings[b], self.captured[b])


class BustTurns:
    """One step of ``B`` bust games at once (the batch form of :meth:`Evidence.passage`,
    :meth:`Evidence.probe` and :meth:`Evidence.busted`, one kind of step for every row): row
    ``b`` is the :class:`Evidence` its constructor makes (:meth:`game`).

    Attributes
    ----------
    board, sensor : where and how the readings were taken.
    turn : (B,) each game's time step.
    captured : (B, G) the ghosts captured so far.
    readings : (B, G) each ghost's reading, :data:`NO_READING` where it was not read.
    sensed_at : (B,) the probed cell of each game (probes), else ``None``.
    busted_at : (B,) the busted cell of each game (busts: no living ghost is on it), else
        ``None``.
    """

    __slots__ = ("board", "busted_at", "captured", "readings", "sensed_at", "sensor", "turn")

    def __init__(self, board: Board, sensor: Sensor, turn: np.ndarray, captured: np.ndarray,
                 readings: np.ndarray | None = None, sensed_at: np.ndarray | None = None,
                 busted_at: np.ndarray | None = None) -> None:
        self.board, self.sensor, self.turn, self.captured = board, sensor, turn, captured
        if readings is None or sensed_at is None:
            readings = np.full(captured.shape, NO_READING, dtype=np.int64)
        else:  # a captured ghost is not read (as in the one game's constructors)
            readings = np.where(captured, NO_READING, readings)
        self.readings, self.sensed_at, self.busted_at = readings, sensed_at, busted_at

    def ruled_out_before(self) -> np.ndarray:
        """(B, 1) no cell (``n``): without Pacman nothing rules a cell out before a move."""
        return np.full((self.turn.shape[0], 1), self.board.n, dtype=np.int64)

    def ruled_out(self) -> np.ndarray:
        """(B, 1) the cell no living ghost is on now (the busted one), ``n`` for none."""
        if self.busted_at is None:
            return self.ruled_out_before()
        return np.asarray(self.busted_at, dtype=np.int64)[:, None]

    def reset_rows(self, games: np.ndarray) -> np.ndarray:
        """(m, n) the reset belief of each of ``games``."""
        return reset_belief(self.board.n, self.ruled_out()[games])

    def likelihoods(self) -> np.ndarray:
        """(B, G, n) ``P(this step's evidence | ghost on cell)``: the sensor's likelihood of
        each reading at the probed cell (all 1 without a probe), 0 on the busted cell, a zero
        row for a captured ghost."""
        board, b, g = self.board, self.turn.shape[0], self.captured.shape[1]
        if self.sensed_at is None:
            like = np.ones((b, g, board.n))
        else:
            at = np.asarray(self.sensed_at, dtype=np.int64)
            if board.n <= MANHATTAN_TABLE_CELLS:
                dist = board.manhattan_table()[at]
            else:
                dist = np.stack([board.manhattan(int(c), keep=False) for c in at.tolist()])
            table = self.sensor.table(board)
            like = table[dist[:, None, :], np.maximum(self.readings, 0)[:, :, None]]
        return rule_out(like, self.ruled_out(), self.captured)

    def game(self, b: int) -> Evidence:
        """Game ``b``'s evidence, by its one-game constructor (fresh arrays: it freezes them)."""
        turn, captured = int(self.turn[b]), self.captured[b].copy()
        if self.sensed_at is not None:
            return Evidence.probe(self.board, self.sensor, turn, int(self.sensed_at[b]),
                                  self.readings[b].copy(), captured)
        if self.busted_at is not None:
            return Evidence.busted(self.board, self.sensor, turn, int(self.busted_at[b]),
                                   captured)
        return Evidence.passage(self.board, self.sensor, turn, captured)


def _shared(a: np.ndarray, sealed: bool) -> np.ndarray:
    """A fresh array an evidence hands out: frozen when the evidence is sealed, else made
    read-only (the package's own modules do not write what they read)."""
    if sealed:
        return frozen_copy(a)
    a.setflags(write=False)
    return a


def _fill(out: np.ndarray, value: float) -> np.ndarray:
    out.fill(value)
    return out


class GhostEvidence:
    """The evidence about one ghost: what a :class:`~ghostbusters.inference.GhostInference`
    filter is given (see :class:`Evidence` for the meaning of each attribute)."""

    __slots__ = ("evidence", "ghost")

    def __init__(self, evidence: Evidence, ghost: int) -> None:
        self.evidence = evidence
        self.ghost = int(ghost)

    @property
    def turn(self) -> int:
        return self.evidence.turn

    @property
    def pacman(self) -> int | None:
        return self.evidence.pacman

    @property
    def sensed_at(self) -> int | None:
        return self.evidence.sensed_at

    @property
    def reading(self) -> int | None:
        """This ghost's reading, ``None`` if it was not read this turn."""
        return self.evidence.reading(self.ghost)

    @property
    def captured(self) -> bool:
        return bool(self.evidence.captured[self.ghost])

    @property
    def ruled_out_before(self) -> tuple[int, ...]:
        return self.evidence.ruled_out_before

    @property
    def ruled_out(self) -> tuple[int, ...]:
        return self.evidence.ruled_out

    @property
    def likelihood(self) -> np.ndarray:
        """(n,) ``P(evidence | ghost on cell)``: the sensor's likelihood, 0 on ruled-out cells."""
        return self.evidence.likelihood(self.ghost)

    def likelihood_at(self, cells: np.ndarray, out: np.ndarray | None = None,
                      work: Any = None) -> np.ndarray:
        """:attr:`likelihood` at an array of cells, ``O(cells)``."""
        return self.evidence.likelihood_at(self.ghost, cells, out, work)

    def uniform(self) -> np.ndarray:
        """(n,) the reset belief for impossible evidence."""
        return self.evidence.uniform()

    def __repr__(self) -> str:
        return f"GhostEvidence(ghost={self.ghost}, {self.evidence!r})"


def hunt_sequence(board: Board, sensor: Sensor, pacman: Sequence[int] | np.ndarray,
                  readings: np.ndarray) -> list[Evidence]:
    """The evidence of a hunt from Pacman's cell ``(T,)`` and the readings ``(T,)`` (one
    ghost) or ``(T, G)``, :data:`NO_READING` once a ghost is captured."""
    readings = np.asarray(readings, dtype=np.int64)
    if readings.ndim == 1:
        readings = readings[:, None]
    return [Evidence.hunt(board, sensor, t, int(p), row, row == NO_READING)
            for t, (p, row) in enumerate(zip(np.asarray(pacman).tolist(), readings))]
