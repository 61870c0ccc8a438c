"""What one frame shows: the core every view has, plus overlays for the rest.

- :class:`Frame` -- frozen: ``beliefs`` (any ``(G, n)`` array: filtered, smoothed, a
  replay's, a stationary distribution; rows of zeros draw nothing), the status bar's
  ``readings``, ``turn``, ``score``, ``title``, ``note`` and ``status``, ``show_beliefs``,
  ``captured``, and ``overlays``: a tuple of the objects below, each drawn by its layer
  (:mod:`ghostbusters.display.layers`). A layer with no overlay in a frame draws nothing.
- The overlays: :class:`Pacman` (his cell and facing), :class:`TrueGhosts`, :class:`Paths`
  (one cell path per ghost, a Viterbi path), :class:`Particles` (one cell array per ghost,
  drawn as dots), :class:`Probes` (cell -> colour of a small dot: bust mode's readings),
  :class:`MostLikely` (each ghost's number on its most likely cell),
  :class:`Percentages` (every cell's total belief in percent), :class:`Axes` (coordinates on
  the board's edges) and :class:`Message` (lines the
  status bar shows instead of the turn and the readings).

``Frame(..., pacman=p, ghosts=g, ...)`` takes the common overlays by keyword too (the old
flat frame's spelling), and reads them back as properties (``frame.ghosts``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from ghostbusters.display.colours import Colour


@dataclass(frozen=True)
class Pacman:
    """Pacman on ``cell``, his mouth towards his last move ``facing`` (``None``: East)."""

    cell: int
    facing: int | None = None


@dataclass(frozen=True, eq=False)
class TrueGhosts:
    """The true ghost cells (``-1``: captured)."""

    cells: np.ndarray


@dataclass(frozen=True)
class Paths:
    """One sequence of cells per ghost (e.g. a Viterbi path)."""

    paths: Sequence[Sequence[int]]


@dataclass(frozen=True)
class Particles:
    """One array of cells per ghost (a particle filter's particles)."""

    cells: Sequence[np.ndarray]


@dataclass(frozen=True)
class Probes:
    """Cell -> the colour of a small dot (bust mode's probe readings, the advisor's cell)."""

    marks: dict[int, Colour]


@dataclass(frozen=True)
class MostLikely:
    """Each ghost's number on its most likely cell."""


@dataclass(frozen=True)
class Axes:
    """The board's coordinates on its edges (bust mode: where ``--probe x,y`` and the
    advisor's cells are)."""


@dataclass(frozen=True)
class Percentages:
    """Every visible cell's total belief in percent (bust mode)."""


@dataclass(frozen=True)
class Message:
    """Up to two lines of small text in the status bar, in place of the turn/score and the
    readings (which mean nothing to a stationary distribution)."""

    lines: tuple[str, ...]


Overlay = Any
_O = TypeVar("_O")
_NUMBERS = {"argmax": MostLikely, "all": Percentages}


@dataclass(frozen=True, init=False, eq=False)
class Frame:
    """One frame (see the module docstring).

    ``captured`` says which ghosts are caught (drawn in the jail); ``None``: the ghosts whose
    reading is ``None`` (the hunt's rule; bust mode says it explicitly). The keywords
    ``pacman``, ``facing``, ``ghosts``, ``paths``, ``particles``, ``marks`` and ``numbers``
    (``"off"``, ``"argmax"``, ``"all"``) add those overlays.
    """

    beliefs: np.ndarray
    readings: Sequence[int | None]
    turn: int
    score: int
    title: str
    note: str
    status: str
    show_beliefs: bool
    captured: Sequence[bool] | None
    overlays: tuple[Overlay, ...]

    def __init__(self, beliefs: np.ndarray, readings: Sequence[int | None] = (), turn: int = 0,
                 score: int = 0, title: str = "", note: str = "", status: str = "",
                 show_beliefs: bool = True, captured: Sequence[bool] | None = None,
                 overlays: Sequence[Overlay] = (), *, pacman: int | None = None,
                 facing: int | None = None, ghosts: np.ndarray | None = None,
                 paths: Sequence[Sequence[int]] | None = None,
                 particles: Sequence[np.ndarray] | None = None,
                 marks: dict[int, Colour] | None = None, numbers: str = "off") -> None:
        extra: list[Overlay] = []
        if pacman is not None:
            extra.append(Pacman(pacman, facing))
        if ghosts is not None:
            extra.append(TrueGhosts(ghosts))
        if paths:
            extra.append(Paths(paths))
        if particles is not None:
            extra.append(Particles(particles))
        if marks:
            extra.append(Probes(marks))
        if numbers != "off":
            extra.append(_NUMBERS[numbers]())
        for name, value in (("beliefs", beliefs), ("readings", readings), ("turn", turn),
                            ("score", score), ("title", title), ("note", note),
                            ("status", status), ("show_beliefs", show_beliefs),
                            ("captured", captured), ("overlays", (*overlays, *extra))):
            object.__setattr__(self, name, value)

    def overlay(self, kind: type[_O]) -> _O | None:
        """The overlay of type ``kind``, or ``None``."""
        for o in self.overlays:
            if isinstance(o, kind):
                return o
        return None

    def caught(self, num_ghosts: int) -> list[bool]:
        if self.captured is not None:
            return [bool(c) for c in self.captured][:num_ghosts]
        return [g < len(self.readings) and self.readings[g] is None for g in range(num_ghosts)]

    # -- the overlays by their old names ----------------------------------------------------

    @property
    def pacman(self) -> int | None:
        o = self.overlay(Pacman)
        return o.cell if o is not None else None

    @property
    def facing(self) -> int | None:
        o = self.overlay(Pacman)
        return o.facing if o is not None else None

    @property
    def ghosts(self) -> np.ndarray | None:
        o = self.overlay(TrueGhosts)
        return o.cells if o is not None else None

    @property
    def paths(self) -> Sequence[Sequence[int]] | None:
        o = self.overlay(Paths)
        return o.paths if o is not None else None

    @property
    def particles(self) -> Sequence[np.ndarray] | None:
        o = self.overlay(Particles)
        return o.cells if o is not None else None

    @property
    def marks(self) -> dict[int, Colour]:
        o = self.overlay(Probes)
        return o.marks if o is not None else {}

    @property
    def numbers(self) -> str:
        for name, kind in _NUMBERS.items():
            if self.overlay(kind) is not None:
                return name
        return "off"
