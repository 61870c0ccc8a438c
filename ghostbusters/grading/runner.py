"""The grader's end of the wire: one sandboxed worker per student file, cases run through it.

The map of this module
----------------------
- :class:`CaseFailed` -- a test failure with its one-line reason and what the code printed.
- :class:`StudentRunner` -- owns the :class:`~ghostbusters.grading.sandbox.Sandbox` and its
  worker. :meth:`StudentRunner.begin_case` makes sure a worker is up (its start-up and the
  student's import do not count against the test's time), kills whatever processes the
  previous test left, and starts the test's clock; :meth:`StudentRunner.call` sends one
  message (a batch of calls) and returns the validated reply before the test's deadline. A worker that times
  out, dies or sends a malformed frame is killed with every process of the submission and
  replaced at the next test. A file that does not import fails every test with that reason
  (and the report says it once).

The whole run has a time budget (``total_timeout``, ``--total-timeout``): each test's deadline is
cut to it, and once it is used up every test left fails at once with that reason, so the
results are written before a platform (Gradescope) kills the run without any.

Every reply is parsed strictly: only the fields of the wire format, a ``status`` it knows,
strings where strings belong, and beliefs of exactly the shape asked for, as raw float64.
"""

from __future__ import annotations

import os
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ghostbusters.grading.protocol import (
    MAX_JSON,
    PeerGone,
    ProtocolError,
    read_frame,
    write_frame,
)
from ghostbusters.grading.sandbox import (
    Limits,
    NotRegularFileError,
    Sandbox,
    protect_grader,
    sandbox_ids,
)
from ghostbusters.grading.worker import KEEP_OUTPUT


class CaseFailed(Exception):  # noqa: N818 -- a verdict, not an error
    """A test failure: a plain reason, the student's output so far and, for an error in the
    student's code, which call of the batch raised it."""

    def __init__(self, reason: str, output: str = "", call: int | None = None,
                 ghost: int | None = None) -> None:
        super().__init__(reason)
        self.reason, self.output, self.call, self.ghost = reason, output, call, ghost

    @property
    def ghost_part(self) -> str:
        """``, ghost G`` when the error came from one ghost's module."""
        return "" if self.ghost is None else f", ghost {self.ghost}"


def _died(code: int | None) -> str:
    if code is not None and code > 128:
        return (f"the worker process was killed by signal {code - 128} (a crash, the CPU "
                f"limit or out of memory?)")
    if code is not None and code < 0:
        return f"the worker process was killed by signal {-code} (a crash or out of memory?)"
    return f"the code ended the worker process (exit code {code}; os._exit?)"


@dataclass
class Reply:
    """A validated reply: what the code printed, and the beliefs when they were asked for."""

    output: str
    beliefs: np.ndarray | None = None  # (K, G, n)
    present: np.ndarray | None = None  # (K, G)


class StudentRunner:
    """A sandboxed worker for one student file.

    Parameters
    ----------
    path : the student's ``.py`` file.
    timeout : seconds allowed for each test (and, separately, for starting and importing).
    limits : the worker's hard resource limits.
    hide : more folders the worker must not see (hidden case folders).
    namespaces : use PID, network and mount namespaces where the kernel allows (False: the
        fallback layers only, for tests of the fallback).
    total_timeout : seconds for the whole run, from now (None: no budget).
    """

    def __init__(self, path: str | os.PathLike[str], timeout: float = 20.0,
                 limits: Limits | None = None, hide: tuple[Path, ...] = (),
                 namespaces: bool = True, total_timeout: float | None = None) -> None:
        self.path = Path(path)
        self.timeout = float(timeout)
        self.total_timeout = total_timeout
        self._run_deadline = (None if total_timeout is None
                              else time.monotonic() + float(total_timeout))
        #: one user and group for every worker of this run (a root grader)
        self.ids = sandbox_ids()
        #: files of the student's folder not copied into the sandbox ("name (why)")
        self.skipped: list[str] = []
        self.limits = limits or Limits()
        self.hide = tuple(hide)
        self.namespaces = namespaces
        self.import_error: str | None = None
        self.import_output = ""
        self.starts = 0
        self.layers: tuple[list[str], list[str]] | None = None
        self._box: Sandbox | None = None
        self._deadline: float | None = None
        self._limit = self.timeout
        self._cut = False  # this test's deadline is the run's
        self._output: list[str] = []
        protect_grader()

    def __enter__(self) -> StudentRunner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop the worker and every process of the submission; remove the sandbox folder."""
        box, self._box = self._box, None
        if box is not None:
            try:
                write_frame(box.to_worker, {"op": "quit"})
            except OSError:
                pass
            box.close()

    def _kill(self) -> int | None:
        box, self._box = self._box, None
        if box is None:
            return None
        box.close()
        return box.returncode

    def _start(self) -> bool:
        """A fresh worker; False (``import_error`` set) if the file does not import."""
        try:
            box = Sandbox(self.path, self.limits, self.hide, self.namespaces, ids=self.ids)
        except NotRegularFileError as exc:
            self.import_error = str(exc)
            return False
        self.skipped = box.skipped
        box.start()
        self._box = box
        self.starts += 1
        if self.layers is None:
            held, missing = box.layers()
            if self.total_timeout is not None:
                held = [*held, f"whole-run time budget {self.total_timeout:g} s"]
            self.layers = held, missing
        deadline = time.monotonic() + self.timeout
        cut = self._run_deadline is not None and self._run_deadline < deadline
        try:
            message, _ = read_frame(box.from_worker, min(deadline, self._run_deadline or deadline),
                                    alive=box.alive)
        except TimeoutError:
            self._kill()
            self.import_error = (self._budget_reason("while the file was imported") if cut
                                 else f"importing the file took longer than {self.timeout:g} s")
            return False
        except ProtocolError:
            code = self._wait_and_kill(box)
            self.import_error = _died(code)
            return False
        status, output = message.get("status"), message.get("output")
        self.import_output = output[:KEEP_OUTPUT] if isinstance(output, str) else ""
        if status == "ready":
            return True
        self._kill()
        detail = message.get("message")
        self.import_error = (detail[:2000] if status == "import-error" and isinstance(detail, str)
                             else "the worker did not start properly")
        if self.skipped:  # a helper it imports may be one of them
            self.import_error += f" (not copied into the sandbox: {'; '.join(self.skipped)})"
        return False

    def _budget_reason(self, when: str) -> str:
        return (f"the whole run's time budget ({self.total_timeout:g} s, --total-timeout) ran "
                f"out {when}")

    def out_of_time(self) -> bool:
        """Whether the whole run's time budget is used up."""
        return self._run_deadline is not None and time.monotonic() >= self._run_deadline

    # -- one test ------------------------------------------------------------------------
    def begin_case(self, timeout: float | None = None) -> None:
        """Get a worker ready, clear up after the last test, start this test's clock.

        Raises :class:`CaseFailed` when the whole run's time budget is used up, or the file does
        not import.
        """
        if self.out_of_time():
            raise CaseFailed(f"not run: the whole run's time budget ({self.total_timeout:g} s, "
                             f"--total-timeout) was used up")
        if self.import_error is None and (self._box is None or not self._box.alive()):
            self._kill()
            self._start()
        if self.import_error is not None:
            raise CaseFailed("not graded: the module does not import (the error is shown "
                             "once, with the total)",
                             self.import_output)
        assert self._box is not None
        self._box.sweep()
        self._limit = self.timeout if timeout is None else float(timeout)
        self._deadline = time.monotonic() + self._limit
        self._cut = self._run_deadline is not None and self._run_deadline < self._deadline
        if self._cut:
            self._deadline = self._run_deadline
        self._output = []

    def end_case(self) -> str:
        """Kill what the test left behind; returns what the code printed during it."""
        if self._box is not None:
            self._box.sweep()
        self._deadline = None
        text = "".join(self._output)
        return text[:KEEP_OUTPUT] + ("\n[... output truncated]" if len(text) > KEEP_OUTPUT else "")

    def call(self, message: dict[str, Any], reads: int = 0,
             shape: tuple[int, int] | None = None) -> Reply:
        """Send ``message`` (a ``batch`` or one call); the reply must carry ``reads`` beliefs
        of shape ``shape`` ``(G, n)``, stacked.

        Raises :class:`CaseFailed` for an error in the student's code, a timeout, a dead worker
        or a malformed reply.
        """
        box = self._box
        assert box is not None and self._deadline is not None
        want = (reads, *shape) if reads and shape is not None else None
        # The worker stops the code a little before the deadline, in the call that overran,
        # and says which call it was; the deadline itself still holds.
        left = self._deadline - time.monotonic()
        message = {**message, "time_left": round(max(left - min(1.0, 0.1 * self._limit), 0.01), 3)}
        try:
            write_frame(box.to_worker, message)
            max_blob = int(np.prod(want)) * 8 if want is not None else 0
            reply, blob = read_frame(box.from_worker, self._deadline, max_json=MAX_JSON,
                                     max_blob=max_blob, alive=box.alive)
            return self._validate(reply, blob, want)
        except TimeoutError:
            self._kill()
            raise CaseFailed(self._timed_out(), "".join(self._output)) from None
        except (PeerGone, BrokenPipeError):
            code = self._wait_and_kill(box)
            raise CaseFailed(_died(code), "".join(self._output)) from None
        except (ProtocolError, OSError) as exc:
            self._kill()
            raise CaseFailed(f"the worker sent a malformed reply ({exc})",
                             "".join(self._output)) from None

    def _timed_out(self) -> str:
        if self._cut:
            return self._budget_reason("during this test")
        return f"timed out after {self._limit:g} s (an endless loop?)"

    def _wait_and_kill(self, box: Sandbox) -> int | None:
        """The exit status of a worker that went away (waiting briefly for it)."""
        if box.proc is not None:
            try:
                box.proc.wait(2)
            except subprocess.TimeoutExpired:
                pass
        return self._kill()

    def _validate(self, reply: dict[str, Any], blob: bytes,
                  want: tuple[int, int, int] | None) -> Reply:
        output = reply.get("output", "")
        if not isinstance(output, str):
            raise ProtocolError("output is not text")
        self._output.append(output[:KEEP_OUTPUT])
        status = reply.get("status")
        if status == "error":
            reason, at, ghost = reply.get("message"), reply.get("call", 0), reply.get("ghost")
            if not isinstance(reason, str) or isinstance(at, bool) or not isinstance(at, int) \
                    or not (ghost is None or (isinstance(ghost, int) and not isinstance(ghost, bool))):
                raise ProtocolError("an error without a message")
            if reply.get("timeout") is True:
                reason = self._timed_out()
            raise CaseFailed(reason[:2000], "".join(self._output), call=at, ghost=ghost)
        if status != "ok" or set(reply) - {"status", "output", "beliefs"}:
            raise ProtocolError(f"unexpected reply {sorted(reply)!r}")
        if want is None:
            if blob or "beliefs" in reply:
                raise ProtocolError("beliefs that were not asked for")
            return Reply(output)
        meta = reply.get("beliefs")
        if not isinstance(meta, dict) or set(meta) != {"shape", "present"}:
            raise ProtocolError("no beliefs in the reply")
        if meta["shape"] != list(want) or len(blob) != int(np.prod(want)) * 8:
            raise ProtocolError(f"beliefs of shape {meta['shape']!r}, expected {list(want)}")
        present = meta["present"]
        if not (isinstance(present, list) and len(present) == want[0]
                and all(isinstance(row, list) and len(row) == want[1]
                        and all(isinstance(p, bool) for p in row) for row in present)):
            raise ProtocolError("present is not one bool per ghost and step")
        beliefs = np.frombuffer(blob, dtype="<f8").reshape(want).astype(np.float64)
        return Reply(output, beliefs, np.array(present, dtype=bool))
