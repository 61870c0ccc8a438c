"""The grader <-> worker wire format: length-prefixed frames of JSON and raw float64 (no pickle).

A frame is an 8-byte header ``>II`` (JSON length, blob length), then the JSON object (UTF-8),
then the blob. The blob is empty except when a reply carries beliefs: then the JSON says
``"beliefs": {"shape": [K, G, n], "present": [[bool] * G] * K}`` (the beliefs after each of
the ``K`` calls that asked for them) and the blob is exactly ``K * G * n`` little-endian
float64 values, row-major. Both sides refuse a frame over their size caps, JSON
that is not one object, JSON nested deeper than :data:`MAX_DEPTH` (no message needs more;
deeper would exhaust the parser's recursion), and ``NaN``/``Infinity`` literals in JSON
(beliefs travel in the blob, where the grader checks them). A refused reply is the
submission's fault: its test fails, the grader goes on.

Messages, grader to worker (``op``):

- ``start`` -- ``class`` (``ExactInference`` ...), ``options`` (constructor keywords),
  ``world`` (``map`` text, ``name``, ``ghosts``: one model spec per ghost, ``sensor``: spec),
  ``seed`` (of the student's random stream: a keyed hash of the case's seed, never the
  game's), ``read`` (reply with beliefs). A new module replaces
  the previous one.
- ``observe`` / ``elapse`` -- ``evidence``: ``turn``, ``pacman`` (Pacman's cell, where ghosts
  get caught), ``sensed_at`` (the cell the readings were taken at, or null), ``readings`` (one
  int per ghost, :data:`NO_READING` for no reading / captured), ``captured`` (bool per ghost),
  ``ruled_out_before`` / ``ruled_out`` (cells no living ghost was on before the move / is on
  now); ``read`` as above. ``read`` alone reads the beliefs.
- ``batch`` -- ``calls``: such messages, run in order, answered once (one round trip for a
  whole scenario, or for a game turn's elapse and observe).
- ``quit``.

Worker to grader (``status``): ``ready`` after importing the student's file, or
``import-error`` with ``message``; per call ``ok`` (``output``: what the code printed,
truncated; ``beliefs`` + blob when asked) or ``error`` (``message``, ``output``, ``call``: the
position in the batch of the call that failed, ``ghost``: which ghost's module, from 1, or
null).

This module uses only the standard library and numpy: it is copied into the worker's sandbox.
"""

from __future__ import annotations

import json
import os
import select
import struct
import time
from typing import Any

import numpy as np

HEADER = struct.Struct(">II")
#: The reading of a ghost that gave none (captured, or not read this turn).
NO_READING = -1
#: Largest JSON part either side accepts (bytes).
MAX_JSON = 1 << 16
#: Largest blob either side accepts (bytes): 64 MiB of float64.
MAX_BLOB = 1 << 26
#: The deepest nesting of JSON arrays and objects either side accepts (the deepest message,
#: a batch's evidence's readings, nests 5).
MAX_DEPTH = 8


class ProtocolError(Exception):
    """A frame that breaks the format, or a peer that went away."""


class PeerGone(ProtocolError):  # noqa: N818 -- an event, not a bug
    """The other end closed the pipe or its process ended."""


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not allowed")


def encode(message: dict[str, Any], blob: bytes = b"") -> bytes:
    """One frame."""
    data = json.dumps(message, allow_nan=False, separators=(",", ":")).encode("utf-8")
    return HEADER.pack(len(data), len(blob)) + data + blob


def _depth(value: Any) -> int:
    """How deep ``value`` nests lists and dicts (level by level, without recursion; counting
    stops one past :data:`MAX_DEPTH`)."""
    depth, level = 0, [value]
    while depth <= MAX_DEPTH:
        containers = [x for x in level if isinstance(x, (list, dict))]
        if not containers:
            break
        depth += 1
        level = [v for x in containers for v in (x.values() if isinstance(x, dict) else x)]
    return depth


def decode_json(data: bytes) -> dict[str, Any]:
    """The JSON object of a frame, strictly."""
    try:
        value = json.loads(data.decode("utf-8"), parse_constant=_reject_constant)
    except RecursionError:
        raise ProtocolError(f"JSON nested deeper than {MAX_DEPTH}") from None
    except (UnicodeDecodeError, ValueError) as exc:
        raise ProtocolError(f"not a JSON message ({exc})") from None
    if not isinstance(value, dict):
        raise ProtocolError("a message must be a JSON object")
    if _depth(value) > MAX_DEPTH:
        raise ProtocolError(f"JSON nested deeper than {MAX_DEPTH}")
    return value


def beliefs_blob(beliefs: np.ndarray) -> bytes:
    """The blob of a ``(G, n)`` float64 array."""
    return np.ascontiguousarray(beliefs, dtype="<f8").tobytes()


def write_frame(fd: int, message: dict[str, Any], blob: bytes = b"") -> None:
    """Write one frame to ``fd`` (blocking)."""
    view = memoryview(encode(message, blob))
    while view:
        view = view[os.write(fd, view):]


def _read_exactly(fd: int, size: int, deadline: float | None,
                  alive: Any = None) -> bytes:
    chunks, got = [], 0
    poller = select.poll()
    poller.register(fd, select.POLLIN | select.POLLHUP | select.POLLERR)
    while got < size:
        if deadline is not None:
            while True:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError
                if poller.poll(min(left, 0.05) * 1000):
                    break
                if alive is not None and not alive():
                    raise PeerGone("the worker process ended")
        chunk = os.read(fd, min(size - got, 1 << 20))
        if not chunk:
            raise PeerGone("the worker process ended")
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


def read_frame(fd: int, deadline: float | None = None, max_json: int = MAX_JSON,
               max_blob: int = MAX_BLOB, alive: Any = None) -> tuple[dict[str, Any], bytes]:
    """One frame from ``fd``: (message, blob).

    ``deadline`` is a ``time.monotonic()`` time (``TimeoutError`` past it); ``alive`` a
    callable polled while waiting (a dead peer is a :class:`ProtocolError` at once).
    """
    json_len, blob_len = HEADER.unpack(_read_exactly(fd, HEADER.size, deadline, alive))
    if json_len > max_json:
        raise ProtocolError(f"a message of {json_len} bytes (at most {max_json})")
    if blob_len > max_blob:
        raise ProtocolError(f"an array of {blob_len} bytes (at most {max_blob})")
    message = decode_json(_read_exactly(fd, json_len, deadline, alive))
    blob = _read_exactly(fd, blob_len, deadline, alive) if blob_len else b""
    return message, blob
