"""Run a student's module in a separate process, one call at a time, with a time limit.

The map of this module
----------------------
- :class:`Outcome` -- how one call went: its value, or a one-line reason it failed, plus what
  the student's code printed (truncated).
- :class:`StudentRunner` -- owns one worker process (``multiprocessing``, ``spawn`` context)
  that imports the student's file once and then runs calls ``fn(module, *args)`` sent to it.
  A call that does not answer within ``timeout`` seconds kills the worker; a worker that dies
  (``os._exit``, a crash, running out of memory) is replaced before the next call, so one bad
  test never stops the others. A file that does not import fails every call with that reason.
- :func:`describe_exception` -- an exception as one line, with the innermost frames of the
  student's own file (file:line in function: source).

Inside the worker the student's ``print`` goes to a bounded buffer (a flood fails the call),
file descriptors 1 and 2 go to ``/dev/null``, and the address space is capped (Linux). This
protects the grader from mistakes, not from a deliberately hostile student: the worker is an
ordinary process with the grader's permissions.
"""

from __future__ import annotations

import importlib
import importlib.util
import io
import multiprocessing
import os
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: Characters of student output kept for the report.
KEEP_OUTPUT = 2000


@dataclass(frozen=True)
class Outcome:
    """The result of one call in the worker."""

    ok: bool
    value: Any = None
    error: str = ""
    output: str = ""
    seconds: float = 0.0


class OutputFlood(BaseException):  # noqa: N818 -- BaseException so student "except Exception" won't hide it
    """Raised inside the worker when the student's code prints too much."""


class _BoundedWriter(io.TextIOBase):
    """A text stream that keeps the first characters and raises once past ``limit``."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.reset()

    def reset(self) -> None:
        self.count = 0
        self.kept: list[str] = []
        self.kept_chars = 0

    def writable(self) -> bool:
        return True

    def write(self, text: str) -> int:
        text = str(text)
        self.count += len(text)
        if self.kept_chars < KEEP_OUTPUT:
            piece = text[: KEEP_OUTPUT - self.kept_chars]
            self.kept.append(piece)
            self.kept_chars += len(piece)
        if self.count > self.limit:
            raise OutputFlood(f"printed more than {self.limit} characters")
        return len(text)

    def text(self) -> str:
        out = "".join(self.kept)
        return out + ("\n[... output truncated]" if self.count > self.kept_chars else "")


def describe_exception(exc: BaseException, student_file: str | None = None) -> str:
    """One line: what went wrong and where in the student's file."""
    if getattr(exc, "plain", False):  # the grader's own verdict, not a crash
        return str(exc)
    if isinstance(exc, SystemExit):
        return f"the code called sys.exit({exc.code!r})"
    if isinstance(exc, OutputFlood):
        return f"output flood: the code {exc}"
    if isinstance(exc, MemoryError):
        return "MemoryError: the code ran out of memory"
    if isinstance(exc, SyntaxError) and exc.lineno is not None:
        # the frames are importlib's; the place that matters is in the exception itself
        name = Path(exc.filename).name if exc.filename else "the file"
        text = f": {exc.text.strip()}" if exc.text and exc.text.strip() else ""
        return f"{type(exc).__name__}: {exc.msg} (at {name}:{exc.lineno}{text})"
    head = f"{type(exc).__name__}: {exc}".strip().rstrip(":")
    if len(head) > 300:
        head = head[:300] + "..."
    frames = traceback.extract_tb(exc.__traceback__)
    if student_file is not None:
        mine = [f for f in frames if os.path.abspath(f.filename) == os.path.abspath(student_file)]
    else:
        mine = []
    if mine:
        where = "; ".join(
            f"{Path(f.filename).name}:{f.lineno} in {f.name}" + (f": {f.line.strip()}" if f.line else "")
            for f in mine[-2:]
        )
        return f"{head} (at {where})"
    if frames:
        last = frames[-1]
        return f"{head} (in {Path(last.filename).name}:{last.lineno} {last.name})"
    return head


def load_student(path: str) -> Any:
    """Import the file at ``path`` as a module (its folder goes on ``sys.path`` first)."""
    folder = os.path.dirname(os.path.abspath(path))
    if folder not in sys.path:
        sys.path.insert(0, folder)
    name = "student_" + Path(path).stem.replace("-", "_")
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load {path} as a Python module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def _resolve(target: str) -> Any:
    module_name, _, attr = target.partition(":")
    return getattr(importlib.import_module(module_name), attr)


def _limit_memory(megabytes: int | None) -> None:
    if not megabytes:
        return
    try:
        import resource
    except ImportError:  # not on this platform
        return
    limit = megabytes * 1024 * 1024
    try:
        _soft, hard = resource.getrlimit(resource.RLIMIT_AS)
        if hard != resource.RLIM_INFINITY:
            limit = min(limit, hard)
        resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    except (ValueError, OSError):
        pass


def _worker(conn: Any, path: str, output_limit: int, memory_mb: int | None) -> None:
    """The worker process: import the student's file, then serve calls until told to stop."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    _limit_memory(memory_mb)
    writer = _BoundedWriter(output_limit)
    sys.stdout = sys.stderr = writer  # type: ignore[assignment]
    try:
        module = load_student(path)
    except BaseException as exc:  # the student's import: report whatever it was
        conn.send(("import-error", describe_exception(exc, path), writer.text()))
        return
    conn.send(("ready", None, writer.text()))
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return
        if message is None:
            return
        target, args = message
        writer.reset()
        sys.stdout = sys.stderr = writer  # type: ignore[assignment]
        try:
            value = _resolve(target)(module, *args)
            reply = ("ok", value, writer.text())
        except BaseException as exc:  # student code: every failure becomes a reason
            reply = ("error", describe_exception(exc, path), writer.text())
        try:
            conn.send(reply)
        except Exception as exc:
            conn.send(("error", f"the result could not be sent back: {exc}", writer.text()))


class StudentRunner:
    """A worker process for one student file; calls run there with a time limit.

    Parameters
    ----------
    path : the student's ``.py`` file.
    timeout : seconds allowed for each call (and for importing the file).
    output_limit : characters the student's code may print in one call.
    memory_mb : the worker's address-space cap in MiB (``None``: no cap).
    """

    def __init__(self, path: str | os.PathLike[str], timeout: float = 20.0,
                 output_limit: int = 200_000, memory_mb: int | None = 4096) -> None:
        self.path = str(path)
        self.timeout = float(timeout)
        self.output_limit = int(output_limit)
        self.memory_mb = memory_mb
        self.import_error: str | None = None
        self.import_output = ""
        self.starts = 0
        self._ctx = multiprocessing.get_context("spawn")
        self._proc: Any = None
        self._conn: Any = None

    def __enter__(self) -> StudentRunner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _kill(self) -> None:
        if self._proc is not None:
            if self._proc.is_alive():
                self._proc.kill()
            self._proc.join(5)
            self._proc = None
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    def close(self) -> None:
        """Stop the worker (politely, then by force)."""
        if self._conn is not None and self._proc is not None and self._proc.is_alive():
            try:
                self._conn.send(None)
                self._proc.join(2)
            except (OSError, BrokenPipeError):
                pass
        self._kill()

    def _start(self) -> bool:
        """Start a worker; False (with ``import_error`` set) if the file does not import."""
        parent, child = self._ctx.Pipe()
        proc = self._ctx.Process(
            target=_worker, args=(child, self.path, self.output_limit, self.memory_mb),
            daemon=True, name="ghostbusters-grade-worker",
        )
        proc.start()
        child.close()
        self._proc, self._conn = proc, parent
        self.starts += 1
        try:
            ready = parent.poll(self.timeout)
            status, detail, output = parent.recv() if ready else ("timeout", None, "")
        except (EOFError, OSError):
            proc.join(2)
            status, detail, output = "import-error", _died(proc.exitcode), ""
        self.import_output = output
        if status == "ready":
            return True
        self._kill()
        if status == "timeout":
            detail = f"importing the file took longer than {self.timeout:g} s"
        self.import_error = str(detail)
        return False

    def run(self, target: str, *args: Any, timeout: float | None = None) -> Outcome:
        """Run ``target(module, *args)`` in the worker (``target`` is ``"pkg.mod:function"``)."""
        if self.import_error is not None:
            return Outcome(False, error=f"the module does not import: {self.import_error}",
                           output=self.import_output)
        if self._proc is None or not self._proc.is_alive():
            self._kill()
            if not self._start():
                return self.run(target, *args)
        limit = self.timeout if timeout is None else float(timeout)
        clock = time.perf_counter()
        try:
            self._conn.send((target, args))
            if not self._conn.poll(limit):
                self._kill()
                return Outcome(False, error=f"timed out after {limit:g} s (an endless loop?)",
                               seconds=time.perf_counter() - clock)
            status, value, output = self._conn.recv()
        except (EOFError, OSError):
            proc = self._proc
            if proc is not None:
                proc.join(2)
            code = proc.exitcode if proc is not None else None
            self._kill()
            return Outcome(False, error=_died(code), seconds=time.perf_counter() - clock)
        seconds = time.perf_counter() - clock
        if status == "ok":
            return Outcome(True, value=value, output=output, seconds=seconds)
        return Outcome(False, error=str(value), output=output, seconds=seconds)


def _died(code: int | None) -> str:
    if code is not None and code < 0:
        return f"the worker process was killed by signal {-code} (a crash or out of memory?)"
    return f"the code ended the worker process (exit code {code}; os._exit?)"
