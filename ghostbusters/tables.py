"""Read-only tables: arrays that code outside the project cannot make writeable again.

- :func:`freeze` -- a read-only copy of an array whose memory is an immutable ``bytes``
  object, so ``a.flags.writeable = True`` (or ``setflags(write=True)``) raises instead of
  handing a plug-in the game's own tables to rewrite. Views of it are read-only too.
- :func:`frozen_copy` -- the same, always copying (for fresh arrays: no question asked).
- :func:`frozen_rows` -- the same, written block by block (no whole unfrozen copy first);
  :func:`is_frozen` says whether an array already is one.
- :class:`DerivedTables` -- the one cache of tables derived from a board (transition tables,
  sensor tables, alias tables, distances), keyed by ``(owner, what, parameters)``: built once,
  frozen, shared by the simulator and every inference module.

A plain ``flags.writeable = False`` is not enough for arrays handed to untrusted code: numpy
lets the owner of the memory set the flag back. An array over ``bytes`` owns nothing.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Hashable, Iterable
from typing import Any, Literal, TypeVar

import numpy as np

T = TypeVar("T")


def freeze(array: np.ndarray) -> np.ndarray:
    """A read-only copy of ``array`` backed by immutable memory (see the module docstring);
    an array that already is one is returned as it is."""
    a = np.asarray(array)
    return a if is_frozen(a) else frozen_copy(a)


def frozen_copy(a: np.ndarray) -> np.ndarray:
    """:func:`freeze` without asking first whether ``a`` already is frozen: always a copy,
    for the fresh arrays made every turn (an evidence's readings, its likelihoods)."""
    if a.ndim == 1 and a.size:  # the per-turn case first: one layout, no reshape
        return np.frombuffer(a.tobytes(), dtype=a.dtype)
    if a.size == 0:
        out = np.empty(a.shape, dtype=a.dtype)
        out.flags.writeable = False
        return out
    # Keep a Fortran-ordered table Fortran-ordered: numpy's sums follow the memory order, so
    # the same layout gives bit-identical results.
    order: Literal["F", "C"] = "F" if a.flags.f_contiguous and not a.flags.c_contiguous else "C"
    return np.frombuffer(a.tobytes(order=order), dtype=a.dtype).reshape(a.shape, order=order)


def is_frozen(a: np.ndarray) -> bool:
    """True when ``a`` is read-only over an immutable ``bytes`` object (nothing can make it
    writeable again)."""
    base: object = a
    while isinstance(base, np.ndarray):
        base = base.base
    return not a.flags.writeable and isinstance(base, bytes)


def frozen_rows(shape: tuple[int, ...], dtype: type, blocks: Iterable[np.ndarray]) -> np.ndarray:
    """A frozen C-ordered array of ``shape`` from its rows, given as consecutive blocks, each
    written once into immutable memory: no whole unfrozen copy ever exists (a million cells'
    ``(n, 5)`` table costs its own 40 MB, not twice that). The blocks go into an
    ``io.BytesIO``, whose ``getvalue()`` hands over its buffer as a ``bytes`` object."""
    buffer = io.BytesIO()
    for block in blocks:
        buffer.write(np.ascontiguousarray(block, dtype=dtype).data)
    data = buffer.getvalue()
    del buffer
    need = int(np.prod(shape)) * np.dtype(dtype).itemsize
    if len(data) != need:
        raise ValueError(f"frozen_rows: {len(data)} bytes of blocks for a {shape} table")
    return np.frombuffer(data, dtype=dtype).reshape(shape)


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
            table: T = self._tables[key]
        except KeyError:
            table = _freeze_all(build())
            self._tables[key] = table
        return table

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
