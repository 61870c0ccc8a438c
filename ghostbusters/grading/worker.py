"""The student's side of grading: rebuild the world from plain data, call the student's class.

This runs in the sandbox (:mod:`ghostbusters.grading.launch`) on a minimal copy of the package:
the board, the models, the inference interface, :mod:`~ghostbusters.grading.protocol` and this
file -- not the project's filters. It decides nothing: it gets plain messages on file
descriptor 3, answers on 4 (:mod:`~ghostbusters.grading.protocol`), and the grader checks
every answer. It never sees a case file, the true ghost cells, a tolerance or a reference
belief.

The map of this module
----------------------
- :func:`main` -- import the student's file, then serve messages until ``quit`` or EOF.
- :func:`apply` -- THE adapter: one plain message becomes calls on the student's module
  (the only place that knows the student interface).
- :func:`read_beliefs` -- a module's beliefs as ``(G, n)`` float64 plus which rows are
  present (the grader uses it on its reference modules too, so both are read alike).
- :func:`describe_exception` -- an exception as one line, with the student's file:line.
- :class:`Clock` -- the time the grader gives a message, as an interval timer that stops the
  student's code in the call that overran, so the grader can name the turn.

The student's ``print`` goes to a bounded buffer (a flood fails the call); descriptors 0-2
are ``/dev/null``.
"""

from __future__ import annotations

import importlib.util
import io
import os
import signal
import sys
import traceback
from pathlib import Path
from typing import Any

import numpy as np

from ghostbusters.evidence import Evidence
from ghostbusters.grading.protocol import (
    MAX_BLOB,
    ProtocolError,
    beliefs_blob,
    read_frame,
    write_frame,
)
from ghostbusters.inference.base import GhostInference, InferenceModule, PerGhost
from ghostbusters.world import World

#: Characters of student output kept per call.
KEEP_OUTPUT = 2000
#: Characters the student's code may print in one call.
OUTPUT_LIMIT = 200_000
FROM_GRADER, TO_GRADER = 3, 4


class OutputFlood(BaseException):  # noqa: N818 -- BaseException so student "except Exception" won't hide it
    """Raised inside the worker when the student's code prints too much."""


class OutOfTime(BaseException):  # noqa: N818 -- BaseException, as OutputFlood
    """Raised inside the student's code when the time the grader gave a message is up."""


class Clock:
    """The grader's time for one message (``time_left``, seconds), as ``SIGALRM``.

    The grader's own deadline, a little later, still holds: code that catches
    :class:`OutOfTime`, ignores the signal or never returns from C is killed there, only
    without the turn named. The signal does nothing while the worker itself runs.
    """

    def __init__(self) -> None:
        self.armed = False
        signal.signal(signal.SIGALRM, self._ring)

    def _ring(self, signum: int, frame: Any) -> None:
        if self.armed:
            self.armed = False
            raise OutOfTime

    def start(self, seconds: Any) -> None:
        if isinstance(seconds, (int, float)) and not isinstance(seconds, bool) and seconds > 0:
            self.armed = True
            signal.setitimer(signal.ITIMER_REAL, float(seconds))

    def stop(self) -> None:
        self.armed = False
        signal.setitimer(signal.ITIMER_REAL, 0.0)


class BadBeliefsError(Exception):
    """Beliefs that are not an array of the right shape (reported as the reason)."""

    plain = True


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
    if getattr(exc, "plain", False):  # a verdict on the beliefs, not a crash
        return str(exc)
    if isinstance(exc, SystemExit):
        return f"the code called sys.exit({exc.code!r})"
    if isinstance(exc, OutputFlood):
        return f"output flood: the code {exc}"
    if isinstance(exc, OutOfTime):
        return "timed out"
    if isinstance(exc, MemoryError):
        return "MemoryError: the code ran out of memory"
    if isinstance(exc, ModuleNotFoundError) and (exc.name or "").startswith("ghostbusters."):
        return (f"ModuleNotFoundError: {exc.name} is not available to graded code: the grader "
                f"offers the interface (ghostbusters.inference.base), the board and the "
                f"models, not the project's own filters")
    if isinstance(exc, SyntaxError) and exc.lineno is not None:
        # the frames are importlib's; the place that matters is in the exception itself
        name = Path(exc.filename).name if exc.filename else "the file"
        text = f": {exc.text.strip()}" if exc.text and exc.text.strip() else ""
        return f"{type(exc).__name__}: {exc.msg} (at {name}:{exc.lineno}{text})"
    head = f"{type(exc).__name__}: {exc}".strip().rstrip(":")
    if len(head) > 300:
        head = head[:300] + "..."
    frames = traceback.extract_tb(exc.__traceback__)
    mine = [f for f in frames if student_file is not None
            and os.path.abspath(f.filename) == os.path.abspath(student_file)]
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


#: The name the student's file is imported under: its own file name could be a module the
#: worker or numpy needs (``json.py``, ``random.py``, ``queue.py``).
STUDENT_MODULE = "_ghostbusters_submission"


def load_student(path: str) -> Any:
    """Import the file at ``path`` as the module :data:`STUDENT_MODULE` (its folder is on
    ``sys.path`` after the standard library, for its helper files)."""
    spec = importlib.util.spec_from_file_location(STUDENT_MODULE, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load {path} as a Python module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[STUDENT_MODULE] = module
    spec.loader.exec_module(module)
    return module


def student_module(student: Any, cls_name: str, options: dict[str, Any]) -> InferenceModule:
    """The student's class ``cls_name`` as an InferenceModule (one per ghost if it is a
    GhostInference)."""
    cls = getattr(student, cls_name, None)
    if cls is None:
        raise BadBeliefsError(f"the module defines no class {cls_name}")
    if not isinstance(cls, type) or not issubclass(cls, GhostInference | InferenceModule):
        raise BadBeliefsError(f"{cls_name} is not a GhostInference or InferenceModule subclass")

    def build() -> Any:
        return cls(**options)

    return PerGhost(build) if issubclass(cls, GhostInference) else build()


def _name_the_ghost(module: Any, ghost: int, state: dict[str, Any]) -> None:
    """Wrap a per-ghost module's calls so that an error in them says which ghost it was."""
    for name in ("observe", "elapse"):
        call = getattr(module, name)

        def named(evidence: Any, _call: Any = call, _ghost: int = ghost) -> Any:
            state["ghost"] = _ghost
            out = _call(evidence)
            state["ghost"] = None
            return out

        try:
            setattr(module, name, named)
        except AttributeError:  # __slots__: the error just will not name the ghost
            pass


def apply(state: dict[str, Any], student: Any, message: dict[str, Any]) -> None:
    """THE adapter: one plain message -> calls on the student's module (``state`` holds it)."""
    op = message["op"]
    if op == "start":
        world = World.from_plain(message["world"], source="the case's world")
        module = student_module(student, str(message["class"]), dict(message["options"]))
        state.clear()
        state.update(world=world, ghosts=world.num_ghosts)
        module.initialize(world, np.random.default_rng([int(message["seed"]), 1]))
        state["module"] = module
        for g, one in enumerate(getattr(module, "modules", ()) if isinstance(module, PerGhost)
                                else ()):
            _name_the_ghost(one, g, state)
    elif op in ("observe", "elapse"):
        module, world = state["module"], state["world"]
        evidence = Evidence.from_plain(world.board, world.sensor, message["evidence"])
        (module.observe if op == "observe" else module.elapse)(evidence)
    else:
        raise ProtocolError(f"unknown op {op!r}")


def read_beliefs(module: InferenceModule, num_ghosts: int, n: int) -> tuple[np.ndarray, list[bool]]:
    """``(G, n)`` float64 beliefs and which rows are present (a captured ghost's per-ghost
    module is not read); :class:`BadBeliefsError` for anything that is not such an array."""
    out = np.zeros((num_ghosts, n))
    present = [True] * num_ghosts
    if isinstance(module, PerGhost):
        for g, m in enumerate(module.modules):
            if module.captured[g]:
                present[g] = False
                continue
            try:
                row = np.array(m.belief, dtype=np.float64, copy=True)
            except (TypeError, ValueError) as exc:
                raise BadBeliefsError(f"ghost {g + 1}: belief is not an array of numbers ({exc})") from None
            if row.shape != (n,):
                raise BadBeliefsError(f"ghost {g + 1}: belief has shape {row.shape}, expected ({n},) "
                                 f"(one entry per cell)")
            out[g] = row
        return out, present
    try:
        data = np.array(module.beliefs, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise BadBeliefsError(f"beliefs is not an array of numbers ({exc})") from None
    if data.shape != (num_ghosts, n):
        raise BadBeliefsError(f"beliefs has shape {data.shape}, expected {(num_ghosts, n)} "
                         f"(ghosts, cells)")
    return data, present


def _quiet_descriptors() -> None:
    devnull = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):
        os.dup2(devnull, fd)
    os.close(devnull)
    for fd in (FROM_GRADER, TO_GRADER):
        os.set_inheritable(fd, False)


def main(path: str) -> None:
    """Serve the grader: import ``path``, then answer one message at a time (a ``batch``
    runs its calls in order and answers once, with the beliefs of every call that asked for
    them stacked ``(K, G, n)``)."""
    _quiet_descriptors()
    writer = _BoundedWriter(OUTPUT_LIMIT)
    sys.stdout = sys.stderr = writer
    try:
        student = load_student(path)
    except BaseException as exc:  # the student's import: report whatever it was
        write_frame(TO_GRADER, {"status": "import-error", "message": describe_exception(exc, path),
                                "output": writer.text()})
        return
    write_frame(TO_GRADER, {"status": "ready", "output": writer.text()})
    state: dict[str, Any] = {}
    clock = Clock()
    while True:
        try:
            message, _ = read_frame(FROM_GRADER, max_json=MAX_BLOB)  # the grader is trusted
        except (ProtocolError, OSError):
            return
        if message.get("op") == "quit":
            return
        writer.reset()
        sys.stdout = sys.stderr = writer
        reply: dict[str, Any] = {"status": "ok"}
        blob = b""
        at = 0
        try:
            clock.start(message.get("time_left"))
            reads = []
            for k, call in enumerate(message["calls"] if message.get("op") == "batch"
                                     else [message]):
                at = k
                state["ghost"] = None
                if call["op"] != "read":
                    apply(state, student, call)
                if call.get("read"):
                    reads.append(read_beliefs(state["module"], state["ghosts"],
                                              state["world"].n))
            if reads:
                stacked = np.stack([b for b, _ in reads])
                reply["beliefs"] = {"shape": list(stacked.shape),
                                    "present": [p for _, p in reads]}
                blob = beliefs_blob(stacked)
            clock.stop()
        except BaseException as exc:  # student code: every failure becomes a reason
            clock.stop()
            ghost = state.get("ghost")
            reply, blob = {"status": "error", "message": describe_exception(exc, path),
                           "call": at, "ghost": None if ghost is None else ghost + 1}, b""
            if isinstance(exc, OutOfTime):
                reply["timeout"] = True
        reply["output"] = writer.text()
        write_frame(TO_GRADER, reply, blob)
