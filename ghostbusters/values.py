"""The one reader of numbers a user writes: command-line options, spec values, record fields.

The map of this module
----------------------
- :func:`elide` -- a value as a message shows it: whole if short, else its first and last
  characters and its length (a 5,000-digit value is never echoed in full).
- :func:`elide_path` -- the same for a path, whole up to 200 characters; :func:`elide_words`
  every word of a message longer than that (the CLI's last guard before printing).
- :func:`number` -- text to a whole number or a finite number in a range, or one line
  (:class:`~ghostbusters.errors.GhostbustersError`) saying what was wanted.
- :func:`spec_value` -- one value of a ``name:key=value`` spec: a whole number, a finite
  number, or the text itself (``resampling=stratified``); ``nan``, ``inf``, a number too large
  for a float and more digits than Python reads are refused.
- :func:`is_finite` -- a parsed number (a float, or an int of any size) is a finite float.
"""

from __future__ import annotations

import math
import os
import re
import sys
from collections.abc import Callable
from typing import Any

from ghostbusters.errors import GhostbustersError

#: Values up to this many characters are shown whole in messages; paths up to PATH_SHOWN.
MAX_SHOWN, PATH_SHOWN = 60, 200


def elide(text: object, limit: int = MAX_SHOWN) -> str:
    """``text`` whole if at most ``limit`` characters, else ``123456789012...34567890 (5,000
    characters)``."""
    text = str(text)
    if len(text) <= limit:
        return text
    return f"{text[:12]}...{text[-8:]} ({len(text):,} characters)"


def elide_words(message: str) -> str:
    """``message`` with every word longer than :data:`PATH_SHOWN` characters elided: the last
    guard before a refusal is printed (a module's own message may quote a value whole)."""
    if len(message) <= PATH_SHOWN:
        return message
    long_word = re.compile(rf"\S{{{PATH_SHOWN + 1},}}")
    return long_word.sub(lambda m: elide(m.group(), PATH_SHOWN), message)


def elide_path(path: object) -> str:
    """A path as a message shows it: whole up to :data:`PATH_SHOWN` characters."""
    return elide(os.fspath(path) if isinstance(path, os.PathLike) else path, PATH_SHOWN)


def _digit_limit() -> int:
    return getattr(sys, "get_int_max_str_digits", lambda: 4300)() or 10**9


def is_finite(value: Any) -> bool:
    """True for an int or float that is a finite float (``10**400`` is not; bool is not)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an int beyond the largest float
        return False


def _whole_text(text: str) -> bool:
    return text.lstrip("+-").replace("_", "").isdigit()


def number(text: str, whole: bool = False, ok: Callable[[Any], bool] = lambda v: True,
           need: str = "") -> Any:
    """``text`` as an int (``whole``) or a finite float for which ``ok`` holds; else one line
    ``'…' is not a whole number`` / ``must be a finite number`` / ``must be {need}``."""
    kind = "a whole number" if whole else "a number"
    shown = repr(elide(text))
    try:
        value = int(text) if whole else float(text)
    except (ValueError, OverflowError):
        if whole and _whole_text(text.strip()):
            raise GhostbustersError(f"{shown} is not a whole number a program can read (more "
                                    f"than {_digit_limit():,} digits)") from None
        raise GhostbustersError(f"{shown} is not {kind}") from None
    if not is_finite(value):
        raise GhostbustersError(f"{shown} must be a finite number")
    if not whole and value != 0 and abs(value) < sys.float_info.min:
        raise GhostbustersError(f"{shown} is too small to compute with (below "
                                f"{sys.float_info.min:g})")
    if not ok(value):
        raise GhostbustersError(f"{shown} must be {need}")
    return value


#: The largest whole number a spec value may be (numpy's int64, as the command line's options).
MAX_INT = 2**63 - 1


def spec_value(text: str, where: str) -> Any:
    """One spec value (see the module docstring); ``where`` names it in a refusal
    (``"inference 'particle:nan'"``, ``"... : p"``)."""
    text = text.strip()
    shown = repr(elide(text))
    try:
        value: Any = int(text)
    except ValueError:
        if _whole_text(text):
            raise GhostbustersError(f"{where}: {shown} is not a whole number a program can "
                                    f"read (more than {_digit_limit():,} digits)") from None
    else:
        if abs(value) > MAX_INT:
            raise GhostbustersError(f"{where}: {shown} does not fit 64 bits")
        return value
    try:
        value = float(text)
    except ValueError:
        return text
    if not is_finite(value):
        raise GhostbustersError(f"{where}: {shown} must be a finite number")
    return value
