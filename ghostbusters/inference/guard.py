"""The run-time guard around inference modules the package did not write.

- :class:`Guarded` -- wraps a module (a :class:`~ghostbusters.inference.wrapper.ModuleWrapper`:
  ``unwrapped`` is the module, its particles reach the display): every call's exception becomes
  one :class:`ModuleError` line naming the module, the method and the turn; a call longer than
  ``step_timeout`` seconds is stopped (where the platform has ``SIGALRM`` and this is the main
  thread); every read of ``beliefs`` is validated against the contract.
- :func:`belief_violations` -- the contract on one ``(G, n)`` beliefs array, as a list of
  one-line violations (shared with ``ghostbusters check``).
- :class:`ModuleError` -- the error: exit code 2, the original exception kept as its cause
  (``--debug`` prints its traceback).

The contract on beliefs: shape ``(G, n)``; finite; non-negative; each living ghost's row sums
to 1 within :data:`SUM_TOLERANCE`; a captured ghost's row is all zeros once an ``observe``
has been told of the capture (between ``elapse`` and ``observe`` it may still be the
prediction); after an ``observe``, no probability on a cell the evidence rules out.
"""

from __future__ import annotations

import functools
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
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


@contextmanager
def time_limit(seconds: float | None) -> Iterator[None]:
    """Raise :class:`StepTimeout` in the body after ``seconds`` (main thread, POSIX only)."""
    usable = (seconds is not None and hasattr(signal, "setitimer")
              and threading.current_thread() is threading.main_thread())
    if not usable:
        yield
        return

    def expire(signum: int, frame: Any) -> None:
        raise StepTimeout()

    old = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, float(cast(float, seconds)))  # usable: not None
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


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
        self._observed = False
        self._checked: np.ndarray | None = None

    def _call(self, method: str, fn: Callable[[], T]) -> T:
        turn = "" if self._evidence is None else f" at turn {self._evidence.turn}"
        try:
            with time_limit(self.step_timeout):
                return fn()
        except StepTimeout:
            raise ModuleError(f"inference {self.spec!r}: {method} took longer than "
                              f"{self.step_timeout:g} s{turn} (--step-timeout)") from None
        except GhostbustersError:
            raise
        except (Exception, SystemExit) as exc:
            error = ModuleError(f"inference {self.spec!r}: {method} raised "
                                f"{type(exc).__name__}: {exc}{turn}")
            raise error from exc

    def initialize(self, world: World, rng: np.random.Generator) -> None:
        self._evidence, self._observed, self._checked = None, False, None
        self._call("initialize", functools.partial(super().initialize, world, rng))

    def elapse(self, evidence: Evidence) -> None:
        self._evidence, self._observed, self._checked = evidence, False, None
        self._call("elapse", functools.partial(super().elapse, evidence))

    def observe(self, evidence: Evidence) -> None:
        self._evidence, self._observed, self._checked = evidence, True, None
        self._call("observe", functools.partial(super().observe, evidence))

    @property
    def beliefs(self) -> np.ndarray:
        if self._checked is None:
            raw = self._call("beliefs", lambda: self.inner.beliefs)
            problems = belief_violations(raw, self._evidence, self.num_ghosts, self.board.n,
                                         self._observed)
            if problems:
                turn = "" if self._evidence is None else f" at turn {self._evidence.turn}"
                after = "observe" if self._observed else "elapse"
                more = f" (and {len(problems) - 2} more)" if len(problems) > 2 else ""
                raise ModuleError(f"inference {self.spec!r}: beliefs after {after}{turn}: "
                                  + "; ".join(problems[:2]) + more)
            out = np.array(raw, dtype=np.float64)
            out.flags.writeable = False
            self._checked = out
        return self._checked

    def stats(self) -> dict[str, int]:
        try:
            stats = self.inner.stats()
            return {str(k): int(v) for k, v in dict(stats).items()}
        except Exception:
            return {}

    def particle_set(self) -> ParticleSet | None:
        found = self._call("particle_set", super().particle_set)
        if found is not None and not isinstance(found, ParticleSet):
            raise ModuleError(f"inference {self.spec!r}: particle_set returned "
                              f"{type(found).__name__}, not a ParticleSet or None")
        return found
