"""Read-only tables: arrays that code outside the project cannot make writeable again.

- :func:`freeze` -- a read-only copy of an array whose memory is an immutable ``bytes``
  object, so ``a.flags.writeable = True`` (or ``setflags(write=True)``) raises instead of
  handing a plug-in the game's own tables to rewrite. Views of it are read-only too.
- :class:`DerivedTables` -- the one cache of tables derived from a board (transition tables,
  sensor tables, alias tables, distances), keyed by ``(owner, what, parameters)``: built once,
  frozen, shared by the simulator and every inference module.

A plain ``flags.writeable = False`` is not enough for arrays handed to untrusted code: numpy
lets the owner of the memory set the flag back. An array over ``bytes`` owns nothing.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Any, TypeVar

import numpy as np

T = TypeVar("T")


def freeze(array: np.ndarray) -> np.ndarray:
    """A read-only copy of ``array`` backed by immutable memory (see the module docstring)."""
    a = np.asarray(array)
    if a.size == 0:
        out = np.empty(a.shape, dtype=a.dtype)
        out.flags.writeable = False
        return out
    # Keep a Fortran-ordered table Fortran-ordered: numpy's sums follow the memory order, so
    # the same layout gives bit-identical results.
    order = "F" if a.flags.f_contiguous and not a.flags.c_contiguous else "C"
    return np.frombuffer(a.tobytes(order=order), dtype=a.dtype).reshape(a.shape, order=order)


class DerivedTables:
    """Tables derived from one board, built on first use and kept (see the module docstring).

    Keys are tuples whose first entry names the owner (``"transition"``, ``"sensor"``, ...);
    values are whatever the builder returns, with every numpy array in it frozen.
    """

    def __init__(self) -> None:
        self._tables: dict[Hashable, Any] = {}

    def get(self, key: Hashable, build: Callable[[], T]) -> T:
        """The table under ``key``, built by ``build()`` the first time."""
        try:
            return self._tables[key]
        except KeyError:
            value = _freeze_all(build())
            self._tables[key] = value
            return value

    def __contains__(self, key: Hashable) -> bool:
        return key in self._tables

    def forget(self, key: Hashable) -> None:
        """Drop the table under ``key`` (the next ``get`` builds it again: benchmarks)."""
        self._tables.pop(key, None)


def _freeze_all(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return freeze(value)
    if isinstance(value, tuple) and not hasattr(value, "_fields"):
        return tuple(_freeze_all(v) for v in value)
    return value
