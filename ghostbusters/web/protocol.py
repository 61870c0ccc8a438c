"""The websocket protocol between a page and ``ghostbusters serve``.

A page sends JSON text messages, each an object with a ``kind`` and exactly that kind's
fields (:data:`SCHEMA`); :func:`parse` checks one against its schema and raises
:class:`ProtocolError` (the reason the connection is closed with) for anything else: not
JSON, not an object, an unknown kind or field, a missing field, a wrong type, a number or a
string out of bounds, a message larger than the server's limit. No message names a file, a
module or a spec: what is played is the server's command line.

- ``hello`` -- the first message: ``token`` (the page's session, or ``null`` for a new one)
  and ``name`` (a player's name, may be empty).
- ``key`` -- a key press: pygame's key ``name`` (``"up"``, ``"d"``, ``"["``...), the
  character typed (``char``, may be empty) and ``shift``.
- ``mouse`` -- a button ``down``/``up`` or a ``move`` with a button held, at canvas pixel
  ``x``, ``y``; ``button`` 1 left, 2 middle, 3 right; ``shift`` (a shift-click busts).
- ``wheel`` -- ``dy`` notches (positive: zoom in) at ``x``, ``y``.
- ``resize`` -- the page's room for the board, ``w`` x ``h`` pixels.

The server answers ``welcome`` (the token, the view, its key table), then ``state`` (JSON,
:func:`state_message`) and the frame (a binary message: PNG bytes) after every input that
changed them, and ``bye`` (why the session ended) before it closes.
"""

from __future__ import annotations

import json
from typing import Any

#: Close codes (RFC 6455): a message broke the protocol; too large; the server is full.
POLICY, TOO_BIG, TRY_LATER, NORMAL = 1008, 1009, 1013, 1000
#: The largest message a page sends by default (every valid one is far smaller).
DEFAULT_MAX_MESSAGE = 1024
#: Canvas coordinates and sizes the server takes (a screen is far smaller).
MAX_PIXELS = 16384


class ProtocolError(ValueError):
    """A message that breaks the protocol; ``str()`` is the reason, ``code`` the close code."""

    def __init__(self, reason: str, code: int = POLICY) -> None:
        super().__init__(reason)
        self.code = code


def _text(most: int, least: int = 0) -> tuple[type, int, int]:
    return (str, least, most)


def _whole(low: int, high: int) -> tuple[type, int, int]:
    return (int, low, high)


_FLAG = (bool, 0, 1)
_X, _Y = _whole(-MAX_PIXELS, MAX_PIXELS), _whole(-MAX_PIXELS, MAX_PIXELS)

#: Each kind's fields: name -> (type, low, high); a string's bounds are on its length.
#: ``token`` may also be ``null`` (see :data:`NULLABLE`); ``action`` takes :data:`MOUSE_ACTIONS`.
SCHEMA: dict[str, dict[str, tuple[type, int, int]]] = {
    "hello": {"token": _text(64), "name": _text(40)},
    "key": {"name": _text(16, 1), "char": _text(1), "shift": _FLAG},
    "mouse": {"action": _text(4, 2), "x": _X, "y": _Y, "button": _whole(1, 3), "shift": _FLAG},
    "wheel": {"x": _X, "y": _Y, "dy": _whole(-10, 10)},
    "resize": {"w": _whole(100, MAX_PIXELS), "h": _whole(100, MAX_PIXELS)},
}
NULLABLE = frozenset({("hello", "token")})
MOUSE_ACTIONS = ("down", "move", "up")


def parse(raw: str | bytes | None, max_bytes: int = DEFAULT_MAX_MESSAGE) -> dict[str, Any]:
    """The message ``raw`` (a websocket text message) as a dict, checked against
    :data:`SCHEMA`; :class:`ProtocolError` naming what is wrong otherwise."""
    if raw is None:
        raise ProtocolError("an empty message")
    if isinstance(raw, (bytes, bytearray)):
        raise ProtocolError("binary messages are not accepted")
    if len(raw) > max_bytes or len(raw.encode("utf-8", "surrogatepass")) > max_bytes:
        raise ProtocolError(f"a message over {max_bytes} bytes", TOO_BIG)
    try:
        message = json.loads(raw, parse_constant=_no_constant)
    except (ValueError, RecursionError):
        raise ProtocolError("a message that is not JSON") from None
    if not isinstance(message, dict):
        raise ProtocolError("a message that is not a JSON object")
    kind = message.get("kind")
    if not isinstance(kind, str) or kind not in SCHEMA:
        raise ProtocolError(f"an unknown kind of message: {str(kind)[:20]!r}")
    fields = SCHEMA[kind]
    extra = sorted(set(message) - set(fields) - {"kind"})
    if extra:
        raise ProtocolError(f"{kind}: an unknown field {extra[0][:20]!r}")
    for name, (cls, low, high) in fields.items():
        if name not in message:
            raise ProtocolError(f"{kind}: the field {name!r} is missing")
        value = message[name]
        if value is None and (kind, name) in NULLABLE:
            continue
        # bool is an int in Python: a flag must be a bool, a number must not be one.
        if not isinstance(value, cls) or isinstance(value, bool) != (cls is bool):
            raise ProtocolError(f"{kind}.{name}: not a {cls.__name__}")
        size = len(value) if isinstance(value, str) else int(value) if isinstance(value, int) else 0
        if not low <= size <= high:
            what = "length" if cls is str else "value"
            raise ProtocolError(f"{kind}.{name}: {what} outside {low}..{high}")
        if isinstance(value, str) and not value.isprintable():
            raise ProtocolError(f"{kind}.{name}: unprintable characters")
    if kind == "mouse" and message["action"] not in MOUSE_ACTIONS:
        raise ProtocolError(f"mouse.action: not one of {', '.join(MOUSE_ACTIONS)}")
    return message


def _no_constant(name: str) -> Any:
    raise ValueError(name)  # NaN and Infinity are not JSON


def dumps(message: dict[str, Any]) -> str:
    """A server message as compact JSON text."""
    return json.dumps(message, separators=(",", ":"), allow_nan=False)
