"""What a view shows unless told otherwise: one place for the window's, ``snapshot``'s and
``ghostbusters.show()``'s defaults.

- :data:`DEFAULTS` -- a :class:`ViewDefaults`: ``palette`` (the ghost hues,
  :data:`~ghostbusters.display.colours.PALETTES`), ``belief_scale`` (how a belief becomes
  brightness, :data:`~ghostbusters.display.colours.SCALES`; key L), ``numbers`` (each
  ghost's number on its most likely cell; key N), ``show_ghosts`` (the true ghosts; key G)
  and ``zoom`` (the cells' scale, 1: fit the screen).
"""

from __future__ import annotations

from dataclasses import dataclass

from ghostbusters.display.colours import DEFAULT_SCALE


@dataclass(frozen=True)
class ViewDefaults:
    """The options every view starts with (see the module docstring)."""

    palette: str = "default"
    belief_scale: str = DEFAULT_SCALE
    numbers: bool = True
    show_ghosts: bool = False
    zoom: float = 1.0


DEFAULTS = ViewDefaults()
