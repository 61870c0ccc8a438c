"""The run-time guard around inference modules the package did not write.

- :class:`Guarded` -- wraps a module (a :class:`~ghostbusters.inference.wrapper.ModuleWrapper`:
  ``unwrapped`` is the module, its particles reach the display): each call runs through
  :func:`guarded_call`, and every read of ``beliefs`` is validated against the contract.
- :func:`guarded_call` -- one call of a module's code: every exception type caught (a
  ``BaseException``, ``SystemExit(0)``, a ``KeyboardInterrupt`` the module raised itself: a
  real Ctrl-C or SIGTERM still ends the run with 130 or 143), the step time limit kept by the
  :class:`Watchdog`, the world checked by its :class:`WorldSeal`, the handlers of SIGINT and
  SIGTERM checked; whatever went wrong is one :class:`ModuleError` line naming the module,
  the method and the turn (exit 2, whatever exit code the module's own exception carried).
- :class:`WorldSeal` -- the world, board, models, sensor and derived tables as a module was
  handed them: a change is a violation, and undone.
- :class:`Watchdog` -- a time limit the module cannot disarm (a thread, not a timer).
- :func:`belief_violations`, :func:`as_beliefs` -- the contract on one ``(G, n)`` beliefs
  array, as a list of one-line violations (shared with ``ghostbusters check``).
- :class:`ModuleError` -- the error: exit code 2, the original exception kept as its cause
  (``--debug`` prints its traceback).

The contract on beliefs: shape ``(G, n)``; finite; non-negative; each living ghost's row sums
to 1 within :data:`SUM_TOLERANCE`; a captured ghost's row is all zeros once an ``observe``
has been told of the capture (between ``elapse`` and ``observe`` it may still be the
prediction); after an ``observe``, no probability on a cell the evidence rules out.

What the module is handed cannot be changed either: the evidence is sealed (its arrays frozen,
:meth:`Evidence.sealed <ghostbusters.evidence.Evidence.sealed>`: a copy of the game's own,
which the package's modules read as it is), the board's tables are frozen
(:mod:`ghostbusters.tables`), the world is sealed. This is a guard against
mistakes and casual tampering, not a sandbox: code in the process can reach anything (``gc``,
``ctypes``); the grader runs untrusted code in its own sandbox (:mod:`ghostbusters.grading`).
"""

from __future__ import annotations

import functools
import os
import signal
import threading
import time
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np

from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import Evidence
from ghostbusters.inference.base import InferenceModule, ParticleSet
from ghostbusters.inference.wrapper import ModuleWrapper
from ghostbusters.world import World

#: How far a living ghost's belief may sum from 1.
SUM_TOLERANCE = 1e-9
#: Probability on a ruled-out cell above this is a violation (rounding allowed).
RULED_OUT_TOLERANCE = 1e-12

T = TypeVar("T")


class ModuleError(GhostbustersError):
    """An inference module broke the contract or raised (one line; exit code 2)."""


class StepTimeout(BaseException):  # noqa: N818 -- BaseException: a module's "except Exception" won't hide it
    """Raised inside a call that took longer than its limit."""


def belief_violations(beliefs: Any, evidence: Evidence | None, num_ghosts: int, n: int,
                      observed: bool = True) -> list[str]:
    """Every way ``beliefs`` breaks the contract (empty when it holds)."""
    try:
        b = np.asarray(beliefs, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        return [f"beliefs is not an array of numbers ({exc})"]
    if b.shape != (num_ghosts, n):
        return [f"beliefs has shape {b.shape}, expected {(num_ghosts, n)} (ghosts, cells)"]
    out = []
    finite = np.isfinite(b)
    broken = ~finite.all(axis=1)
    if broken.any():
        g = int(np.flatnonzero(broken)[0])
        out.append(f"ghost {g + 1}: belief holds NaN or infinity")
        b = np.where(finite, b, 0.0)
    if (b < 0).any():
        g = int(np.flatnonzero((b < 0).any(axis=1))[0])
        out.append(f"ghost {g + 1}: belief has a negative entry ({b[g].min():.3g})")
    captured = (evidence.captured if evidence is not None
                else np.zeros(num_ghosts, dtype=bool))
    sums = b.sum(axis=1)
    off = (np.abs(sums - 1.0) > SUM_TOLERANCE) & ~broken
    for g in np.flatnonzero(~captured & off).tolist():
        out.append(f"ghost {g + 1}: belief sums to {sums[g]:.12g}, not 1")
    # A capture is conditioned on by observe: between elapse and observe a ghost the evidence
    # reports captured may still have its predicted row.
    nonzero = np.abs(b).sum(axis=1) != 0
    for g in np.flatnonzero(captured & nonzero & (off if not observed else True)).tolist():
        out.append(f"ghost {g + 1}: captured, but its row of beliefs is not all zeros")
    if observed and evidence is not None and evidence.ruled_out:
        cells = list(evidence.ruled_out)
        bad = (b[:, cells] > RULED_OUT_TOLERANCE) & ~captured[:, None]
        for g, k in np.argwhere(bad).tolist():
            x, y = evidence.board.cell(cells[k])
            out.append(f"ghost {g + 1}: probability {b[g, cells[k]]:.3g} on cell ({x},{y}), "
                       "which the evidence rules out")
    return out


def as_beliefs(raw: Any) -> np.ndarray | str:
    """``raw`` as a new float64 array (a copy: the module keeps no handle on it), or what is
    wrong with it. Call it where the module's own code is guarded: ``__array__`` is its code."""
    try:
        return np.array(raw, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        return f"beliefs is not an array of numbers ({exc})"


# -- a world no module may change ----------------------------------------------------------
class WorldSeal:
    """What a module is handed of the world, as it was: checked after every call.

    The world's arrays are frozen (:mod:`ghostbusters.tables`), so what a module could still
    change is which objects the attributes hold: ``object.__setattr__(world.board,
    "pacman_start", ...)``, a rebound table, a swapped class. The seal keeps, for the world, its
    board, its models, its sensor, the board's cache of derived tables and every object in it,
    their type and attributes (by identity: a cheap check, no hashing of arrays).
    Attributes may be added (tables and ``cached_property`` values are made on first use);
    none may be rebound or removed. :meth:`check` names the first change and puts every
    sealed attribute back, so the next call and the other modules see the world as it was.

    Not sealed: the board's cache of per-cell distance rows (frozen arrays, but the cache
    itself is a plain dict), and anything a module reaches by other means (``gc``, frames):
    in-process code can do anything; the grader's sandbox is the boundary for untrusted code.
    """

    def __init__(self, world: World) -> None:
        board = world.board
        self._store = board.tables  # a rebound ``board.tables`` is caught on the board
        self._watched: list[tuple[str, Any, type, dict[str, Any]]] = []
        self._ids: set[int] = set()
        roots = [("world", world), ("board", board), ("sensor", world.sensor),
                 ("board.tables", board.tables)]
        roots += [(f"ghost model {g + 1}", m) for g, m in enumerate(world.ghost_models)]
        for name, obj in roots:
            self._watch(name, obj)
        self._tables: dict[Any, Any] = self._table_dict()
        self._table_snapshot = dict(self._tables)
        for key, value in self._table_snapshot.items():
            self._watch_table(key, value)

    def _watch(self, name: str, obj: Any) -> None:
        if id(obj) in self._ids or not hasattr(obj, "__dict__"):
            return
        self._ids.add(id(obj))
        self._watched.append((name, obj, type(obj), dict(vars(obj))))

    def _watch_table(self, key: Any, value: Any) -> None:
        self._watch(f"board table {key!r}", value)

    def _table_dict(self) -> dict[Any, Any]:
        tables: dict[Any, Any] = vars(self._store).get("_tables", {})
        return tables

    def check(self) -> str | None:
        """The first change since the seal was made (``None``: none), every change undone."""
        changed = None
        for name, obj, cls, snapshot in self._watched:
            what = _changed(obj, cls, snapshot)
            if what is not None:
                changed = changed or f"{name}.{what}"
                _restore(obj, cls, snapshot)
        tables = self._table_dict()
        if tables is not self._tables:  # the dict itself swapped: caught on board.tables
            tables = self._tables
        snap = self._table_snapshot
        if tables.keys() != snap.keys() or list(map(id, tables.values())) != list(map(id, snap.values())):
            for key, value in snap.items():
                if tables.get(key, value) is not value:
                    changed = changed or f"board table {key!r}"
                    tables[key] = value
            for key, value in tables.items():
                if key not in snap:  # made during the call (on first use): sealed from now on
                    snap[key] = value
                    self._watch_table(key, value)
        return changed


def _changed(obj: Any, cls: type, snapshot: dict[str, Any]) -> str | None:
    """Which attribute of ``obj`` no longer is what ``snapshot`` holds (new ones allowed)."""
    if type(obj) is not cls:
        return "__class__"
    now = vars(obj)
    if now.keys() == snapshot.keys() and list(map(id, now.values())) == list(map(id, snapshot.values())):
        return None
    for key, value in snapshot.items():
        if now.get(key, _MISSING) is not value:
            return str(key)
    for key, value in now.items():  # new attributes: made on first use, sealed from now on
        snapshot.setdefault(key, value)
    return None


def _restore(obj: Any, cls: type, snapshot: dict[str, Any]) -> None:
    if type(obj) is not cls:
        object.__setattr__(obj, "__class__", cls)
    object.__setattr__(obj, "__dict__", dict(snapshot))  # what the call added goes too


_MISSING = object()


def _evidence_state(evidence: Evidence) -> tuple[Any, ...]:
    get = object.__getattribute__
    return tuple(get(evidence, name) for name in Evidence.__slots__)


def _evidence_rebound(evidence: Evidence, before: tuple[Any, ...]) -> bool:
    """Whether the call rebound the evidence's fields (undone). Its caches (likelihoods, the
    reset belief) may have been filled by the call: they are emptied again, so the next
    reader computes its own rather than trust what the module stored."""
    now = _evidence_state(evidence)
    if all(a is b for a, b in zip(now, before)):
        return False
    for name, value in zip(Evidence.__slots__, before):
        object.__setattr__(evidence, name, value)
    return now[0] is not before[0]


# -- a time limit no module can disarm -----------------------------------------------------
class _Call:
    """One timed call: its deadline, whether the watchdog has signalled it and whether the
    handler has raised in it (once: a module that swallows it is ended by the thread)."""

    __slots__ = ("deadline", "fired", "message", "raised")

    def __init__(self, deadline: float, message: Callable[[], str]) -> None:
        self.deadline, self.message = deadline, message
        self.fired = self.raised = False


class Watchdog:
    """The step time limit, kept by a thread of its own (one per process).

    ``arm`` records the call's deadline; at the deadline the thread sends ``SIGALRM`` to the
    main thread (``signal.pthread_kill``: a sleep is woken), whose handler raises
    :class:`StepTimeout` in the module's code. Nothing the module does to the process's timers
    (``signal.setitimer``, ``signal.alarm``) reaches the deadline, and an alarm the module sets
    itself does nothing (the handler acts only on the watchdog's signal). A module that ignores
    or blocks the signal, swallows :class:`StepTimeout` or never returns from C code is stopped
    :data:`GRACE_SECONDS` later: the thread prints the timeout's one line and ends the process
    (exit 2). Main thread only (where Python runs signal handlers); elsewhere calls are not
    timed.
    """

    #: How long after the signal a call that is still running ends the process.
    GRACE_SECONDS = 1.0

    _instance: Watchdog | None = None

    def __init__(self) -> None:
        self._cond = threading.Condition(threading.Lock())
        self._calls: list[_Call] = []  # the timed calls running, outermost first (nested
        # guards: a module may build a guarded module of its own, each keeps its deadline)
        self._until: float | None = None  # what the thread waits for (None: idle)
        self._main = cast(int, threading.main_thread().ident)  # a started thread has one
        self._old_handler: Any = None
        self._pid = os.getpid()
        threading.Thread(target=self._run, name="ghostbusters-watchdog", daemon=True).start()

    @classmethod
    def get(cls) -> Watchdog | None:
        """The process's watchdog, or ``None`` off the main thread or without signals."""
        if (threading.current_thread() is not threading.main_thread()
                or not hasattr(signal, "pthread_kill")):
            return None
        if cls._instance is None or cls._instance._pid != os.getpid():
            cls._instance = Watchdog()  # a forked child has no thread: its own
        return cls._instance

    def arm(self, seconds: float, message: Callable[[], str]) -> _Call:
        """Start timing a call of at most ``seconds``."""
        old = signal.signal(signal.SIGALRM, self._expire)
        if old is not self._expire:
            self._old_handler = old
        call = _Call(time.monotonic() + seconds, message)
        with self._cond:
            self._calls.append(call)
            if self._until is None or call.deadline < self._until:
                self._cond.notify()
        return call

    def disarm(self, call: _Call) -> bool:
        """Stop timing ``call``; True when it ran past its deadline."""
        with self._cond:
            if call in self._calls:
                self._calls.remove(call)
            idle = not self._calls and not call.fired
        if idle:  # no signal is on its way: the old handler can go back
            signal.signal(signal.SIGALRM, self._old_handler)
        return call.fired

    def _expire(self, signum: int, frame: Any) -> None:
        for call in list(self._calls):
            if call.fired and not call.raised:
                call.raised = True
                raise StepTimeout()

    def _run(self) -> None:
        with self._cond:
            while True:
                call = min(self._calls, key=lambda c: c.deadline, default=None)
                now = time.monotonic()
                if call is None:
                    self._until = None
                    self._cond.wait()
                elif now < call.deadline:
                    self._until = call.deadline
                    self._cond.wait(call.deadline - now)
                elif not call.fired:
                    call.fired = True
                    call.deadline = now + self.GRACE_SECONDS
                    signal.pthread_kill(self._main, signal.SIGALRM)
                else:  # the module ignored the signal: the process ends here, one line
                    line = f"ghostbusters: error: {call.message()} and did not stop\n"
                    os.write(2, line.encode("utf-8", "replace"))
                    os._exit(2)


# -- exceptions: every type caught, real interrupts told apart -----------------------------
class _Signals:
    """Counts the SIGINTs (Ctrl-C) and SIGTERMs that really arrived, by wrapping the handlers
    installed for them: a ``KeyboardInterrupt`` or ``SystemExit`` a module raises itself is
    then a violation, while the user's still ends the run (exit 130, 143)."""

    NAMES: dict[int, str] = {signal.SIGINT: "SIGINT", signal.SIGTERM: "SIGTERM"}
    counts: dict[int, int] = dict.fromkeys(NAMES, 0)
    ours: dict[int, Any] = {}

    @classmethod
    def install(cls) -> None:
        """Wrap the current handlers (main thread; handlers that are Python functions)."""
        for sig in cls.NAMES:
            handler = signal.getsignal(sig)
            if callable(handler) and handler is not cls.ours.get(sig):
                cls.ours[sig] = cls._counting(sig, handler)
                signal.signal(sig, cls.ours[sig])

    @classmethod
    def _counting(cls, sig: int, handler: Callable[[int, Any], Any]) -> Callable[[int, Any], Any]:
        def counted(signum: int, frame: Any) -> Any:
            cls.counts[sig] += 1
            return handler(signum, frame)
        return counted

    @classmethod
    def snapshot(cls) -> tuple[int, ...]:
        return tuple(cls.counts.values())

    @classmethod
    def replaced(cls) -> str | None:
        """The signal whose handler a call replaced (put back), if any."""
        for sig, ours in cls.ours.items():
            if signal.getsignal(sig) is not ours:
                signal.signal(sig, ours)
                return cls.NAMES[sig]
        return None

    @classmethod
    def users(cls, exc: BaseException, before: tuple[int, ...]) -> bool:
        """True when ``exc`` is the user's: a Ctrl-C or SIGTERM that arrived during the call."""
        sig = (signal.SIGINT if isinstance(exc, KeyboardInterrupt)
               else signal.SIGTERM if isinstance(exc, SystemExit) else None)
        if sig is None:
            return False
        if sig not in cls.ours:  # no Python handler raises it: the module did
            return False
        return cls.counts[sig] != before[list(cls.NAMES).index(sig)]


class Guarded(ModuleWrapper):
    """A module behind the guard (see the module docstring).

    Parameters
    ----------
    inner : the module.
    spec : how the user named it (for messages; default: its name).
    step_timeout : seconds each call may take (``None``: no limit).
    """

    def __init__(self, inner: InferenceModule, spec: str | None = None,
                 step_timeout: float | None = None) -> None:
        super().__init__(inner)
        self.spec = spec if spec is not None else self.name
        self.step_timeout = step_timeout
        self._evidence: Evidence | None = None
        self._given: Evidence | None = None  # the evidence ``_evidence`` is the sealed copy of
        self._observed = False
        self._checked: np.ndarray | None = None
        self._seal: WorldSeal | None = None

    def _turn(self) -> str:
        return " before turn 0" if self._evidence is None else f" at turn {self._evidence.turn}"

    def _call(self, method: str, fn: Callable[[], T]) -> T:
        """``fn()``, the module's code: timed, every exception one line, the world checked."""
        def timeout() -> str:
            return (f"inference {self.spec!r}: {method} took longer than "
                    f"{self.step_timeout:g} s{self._turn()} (--step-timeout)")

        problem, cause = guarded_call(fn, self.step_timeout, self._seal, timeout, self._evidence)
        if problem is None:
            return cast(T, cause)
        error = ModuleError(timeout() if problem == "timeout" else
                            f"inference {self.spec!r}: {method} {problem}{self._turn()}")
        if isinstance(cause, BaseException):
            raise error from cause
        raise error from None

    def initialize(self, world: World, rng: np.random.Generator) -> None:
        self._evidence, self._given, self._observed, self._checked = None, None, False, None
        self._seal = WorldSeal(world)
        self._call("initialize", functools.partial(super().initialize, world, rng))

    def _sealed_copy(self, evidence: Evidence) -> Evidence:
        """The sealed copy of ``evidence`` the module is handed (one per turn: elapse and
        observe see the same object, as the package's modules do)."""
        if evidence is not self._given or self._evidence is None:
            self._given, self._evidence = evidence, evidence.sealed()
        return self._evidence

    def elapse(self, evidence: Evidence) -> None:
        sealed = self._sealed_copy(evidence)
        self._observed, self._checked = False, None
        self._call("elapse", functools.partial(super().elapse, sealed))

    def observe(self, evidence: Evidence) -> None:
        sealed = self._sealed_copy(evidence)
        self._observed, self._checked = True, None
        self._call("observe", functools.partial(super().observe, sealed))

    @property
    def beliefs(self) -> np.ndarray:
        if self._checked is None:
            out = self._call("beliefs", lambda: as_beliefs(self.inner.beliefs))
            problems = ([out] if isinstance(out, str) else
                        belief_violations(out, self._evidence, self.num_ghosts, self.board.n,
                                          self._observed))
            if problems:
                after = "observe" if self._observed else "elapse"
                more = f" (and {len(problems) - 2} more)" if len(problems) > 2 else ""
                raise ModuleError(f"inference {self.spec!r}: beliefs after {after}{self._turn()}: "
                                  + "; ".join(problems[:2]) + more)
            assert isinstance(out, np.ndarray)  # a str is a problem, raised above
            out.flags.writeable = False
            self._checked = out
        return self._checked

    def stats(self) -> dict[str, int]:
        def read() -> dict[str, int] | None:
            try:
                return {str(k): int(v) for k, v in dict(self.inner.stats()).items()}
            except Exception:  # counters are optional: a broken stats() reports none
                return None
        return self._call("stats", read) or {}

    def particle_set(self) -> ParticleSet | None:
        found = self._call("particle_set", super().particle_set)
        if found is not None and not isinstance(found, ParticleSet):
            raise ModuleError(f"inference {self.spec!r}: particle_set returned "
                              f"{type(found).__name__}, not a ParticleSet or None")
        return found


def guarded_call(fn: Callable[[], T], seconds: float | None, seal: WorldSeal | None,
                 timeout: Callable[[], str] = lambda: "a call took longer than its limit",
                 evidence: Evidence | None = None) -> tuple[str | None, Any]:
    """Run ``fn`` (a module's code) behind the guard: ``(None, its value)``, or what it did
    wrong (``"timeout"``, ``"raised X: ..."``, ``"changed the world (board.pacman_start)"``,
    ``"replaced the SIGINT handler"``) and the exception, if one caused it.

    Every exception type is caught, ``BaseException`` included; a Ctrl-C or SIGTERM that
    really arrived during the call goes on (the run ends with 130 or 143). ``timeout()`` is
    the line the watchdog prints if it has to end the process; ``evidence``, the evidence
    the module was handed (shared with the other modules), is checked too.
    """
    fields = None if evidence is None else _evidence_state(evidence)
    watchdog = Watchdog.get() if seconds is not None else None
    main = threading.current_thread() is threading.main_thread()
    if main:
        _Signals.install()
    before = _Signals.snapshot()
    problem: str | None = None
    value: Any = None
    call = None
    try:
        try:
            if watchdog is not None:
                call = watchdog.arm(float(cast(float, seconds)), timeout)
            value = fn()
        finally:
            if call is not None and watchdog is not None and watchdog.disarm(call):
                problem = "timeout"
    except StepTimeout as exc:
        problem, value = ("timeout", exc) if call is not None and call.fired else (
            raised(exc), exc)
    except BaseException as exc:  # noqa: BLE001 -- the module's code: every exception is its
        if _Signals.users(exc, before):
            raise
        # Past its deadline, whatever it raised on the way out (a nested guard's error) is
        # the timeout.
        problem, value = (problem, exc) if problem == "timeout" else (raised(exc), exc)
    changed = seal.check() if seal is not None else None
    if changed is not None:
        return f"changed the world ({changed})", None
    if fields is not None and _evidence_rebound(cast(Evidence, evidence), fields):
        return "changed the evidence", None
    replaced = _Signals.replaced() if main else None
    if replaced is not None:
        return f"replaced the {replaced} handler", None
    return problem, value


def raised(exc: BaseException) -> str:
    """``raised ValueError: its message`` (a message that cannot be printed is not printed)."""
    try:
        text = str(exc)
    except BaseException:  # noqa: BLE001 -- its __str__ is the module's code too
        text = "(a message that cannot be printed)"
    return f"raised {type(exc).__name__}" + (f": {text}" if text else "")
