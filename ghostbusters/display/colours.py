"""The display's colours, and beliefs turned into cell colours (numpy only, no pygame).

- The palette: :data:`BACKGROUND`, :data:`FLOOR`, :data:`WALL`, :data:`PACMAN`, text colours.
- :data:`PALETTES` -- the ghost hues by palette name: ``default``, the colour-blind-safe
  ``okabe-ito`` (Okabe & Ito's eight colours, black swapped for white on the dark board; also
  named ``okabe-ito``), and ``bright`` (:data:`GHOST_HUES`: further apart for normal colour
  vision, but under deuteranopia cyan and pink merge; the test of simulated colour vision
  keeps the default's every pair apart).
- :func:`ghost_colour` -- one distinct hue per ghost (cycling after the palette's hues).
- :data:`SCALES` -- how a belief becomes colour strength, relative to each ghost's most likely
  cell: ``linear`` (the default: brightness says probability, p / peak, with a small floor
  for cells of real mass, so only they glow) or ``log`` (a thousandth of the peak still
  faintly visible). :func:`intensity` applies one.
- :func:`blend` -- the ``(n, 3)`` cell colours of several ghosts' beliefs at once: each cell
  in the hue of its strongest ghost (hues never mix into ambiguous shades).
- :func:`second_ghost` -- per cell, the runner-up ghost strong enough to be outlined there.
- :data:`READING_COLOURS` -- the colour sensor's readings drawn as their own colours.
"""

from __future__ import annotations

import numpy as np

Colour = tuple[int, int, int]

BACKGROUND: Colour = (12, 12, 20)
FLOOR: Colour = (22, 24, 34)
#: Open squares that are not cells (no ghost can reach them; the CS188 "jail" strip).
DEAD_FLOOR: Colour = (16, 16, 22)
GRID: Colour = (34, 37, 50)
WALL: Colour = (24, 36, 112)
WALL_EDGE: Colour = (80, 115, 235)
PACMAN: Colour = (255, 222, 40)
TEXT: Colour = (225, 228, 236)
#: The bust advisor's suggested cell (key A in bust mode): white, unlike any reading colour.
ADVICE: Colour = (255, 255, 255)
DIM_TEXT: Colour = (140, 146, 160)
STATUS_BG: Colour = (8, 8, 14)
BANNER_WON: Colour = (70, 200, 110)
BANNER_LOST: Colour = (225, 80, 80)

#: Ghost hues, chosen far apart in hue and none close to the wall blue or Pacman yellow (the
#: ``bright`` palette; not colour-blind safe).
GHOST_HUES: tuple[Colour, ...] = (
    (255, 64, 64),     # red
    (40, 220, 230),    # cyan
    (255, 150, 30),    # orange
    (255, 100, 220),   # pink
    (120, 235, 70),    # green
    (170, 120, 255),   # violet
    (255, 255, 255),   # white
    (200, 160, 90),    # tan
)

#: Okabe-Ito: distinguishable under the common colour-vision deficiencies.
OKABE_ITO: tuple[Colour, ...] = (
    (230, 159, 0),     # orange
    (86, 180, 233),    # sky blue
    (0, 158, 115),     # bluish green
    (204, 121, 167),   # reddish purple
    (213, 94, 0),      # vermillion
    (0, 114, 178),     # blue
    (240, 228, 66),    # yellow
    (255, 255, 255),   # white (Okabe-Ito's black, on a dark board)
)

PALETTES: dict[str, tuple[Colour, ...]] = {"default": OKABE_ITO, "okabe-ito": OKABE_ITO,
                                           "bright": GHOST_HUES}

#: A runner-up ghost is outlined in a cell where its strength is at least this (0.7: at
#: least a tenth of its own peak belief).
OUTLINE_STRENGTH = 0.7

#: The colour sensor's readings in their own colours (red, orange, yellow, green).
READING_COLOURS: dict[str, Colour] = {
    "red": (240, 50, 50),
    "orange": (255, 150, 30),
    "yellow": (250, 230, 50),
    "green": (60, 210, 80),
}

#: The belief scales (``--belief-scale``, key L), the default first.
SCALES = ("linear", "log")
DEFAULT_SCALE = SCALES[0]
#: The log scale: how many powers of ten below a ghost's peak belief are still drawn.
DECADES = 3.0
#: The log scale's weakest visible strength: any cell with positive belief gets at least this.
FLOOR_STRENGTH = 0.10
#: The linear scale: a cell with at least ``LINEAR_CUTOFF`` of its ghost's peak belief (a
#: tenth: real mass, as for the runner-up's outline) gets ``LINEAR_FLOOR + (1 - LINEAR_FLOOR)
#: * p / peak``, so it is visibly lit; below that, ``p / peak`` itself (a thousandth of the
#: peak is the floor colour within a level of 255).
LINEAR_CUTOFF = 0.1
LINEAR_FLOOR = 0.08


def hues_of(palette: str) -> tuple[Colour, ...]:
    """The ghost hues of ``palette`` (a :data:`PALETTES` name; one-line error otherwise)."""
    if palette not in PALETTES:
        from ghostbusters.errors import GhostbustersError

        raise GhostbustersError(f"unknown palette {palette!r}; choose from {', '.join(PALETTES)}")
    return PALETTES[palette]


def ghost_colour(g: int, palette: str = "default") -> Colour:
    """The hue of ghost ``g`` (0-based)."""
    hues = hues_of(palette)
    return hues[g % len(hues)]


def ghost_hues(count: int, palette: str = "default") -> np.ndarray:
    """(count, 3) float hues of ghosts ``0..count-1``."""
    return np.array([ghost_colour(g, palette) for g in range(count)],
                    dtype=np.float64).reshape(count, 3)


def scale_of(scale: str) -> str:
    """``scale`` if it is one of :data:`SCALES` (one-line error otherwise)."""
    if scale not in SCALES:
        from ghostbusters.errors import GhostbustersError

        raise GhostbustersError(f"unknown belief scale {scale!r}; choose from {', '.join(SCALES)}")
    return scale


def intensity(beliefs: np.ndarray, scale: str = DEFAULT_SCALE) -> np.ndarray:
    """(G, n) colour strength in ``[0, 1]`` for (G, n) beliefs on ``scale``.

    A ghost's most likely cell gets 1. ``linear``: ``p / max`` (from :data:`LINEAR_FLOOR` up
    for cells of at least :data:`LINEAR_CUTOFF` of the peak). ``log``: strength falls linearly
    in ``log10(p / max)`` down to :data:`FLOOR_STRENGTH` at ``DECADES`` powers of ten below the
    peak, and stays there for anything smaller but positive. A zero belief is 0 (no colour at
    all), as is a captured ghost's all-zero row.
    """
    b = np.asarray(beliefs, dtype=np.float64)
    peak = b.max(axis=1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(peak > 0, b / np.where(peak > 0, peak, 1.0), 0.0)
    return intensity_of_ratio(rel, scale)


def blend(beliefs: np.ndarray, floor: Colour = FLOOR, palette: str = "default",
          peak: np.ndarray | None = None, scale: str = DEFAULT_SCALE) -> np.ndarray:
    """(n, 3) uint8 colours of the cells for (G, n) beliefs.

    A cell takes the hue of its strongest ghost -- the one with the largest belief relative
    to its own peak (ties: the lower number) -- moved from the floor colour towards it by that
    ghost's :func:`intensity` on ``scale``; other ghosts there are drawn as outlines (:func:`second_ghost`),
    so overlapping beliefs never blend into a colour of no ghost. ``peak`` (G,) gives each
    ghost's peak when ``beliefs`` holds only some of the cells (a large board's visible part).
    Only the strongest ghost's strength is computed per cell: a frame of a million cells costs
    one logarithm per cell, not one per ghost and cell.
    """
    b = np.asarray(beliefs)
    g, n = b.shape
    if not g:
        return np.tile(np.asarray(floor, dtype=np.uint8), (n, 1))
    top_peak = (b.max(axis=1) if peak is None else np.asarray(peak, dtype=np.float64))
    inverse = np.where(top_peak > 0, 1.0 / np.where(top_peak > 0, top_peak, 1.0), 0.0)
    rel = b * inverse[:, None]
    # The strongest ghost per cell and its ratio, one ghost at a time (an argmax down the
    # few rows is a strided pass per cell); a strict ">" keeps the lower number on ties.
    top, r = None, rel[0]
    for k in range(1, g):
        stronger = rel[k] > r
        if top is None:
            top, r = np.zeros(n, dtype=np.intp), r.copy()
        top[stronger] = k
        np.maximum(r, rel[k], out=r)
    alpha = intensity_of_ratio(r, scale)
    hues = ghost_hues(g, palette)
    # Channel by channel, the same float operations as floor * (1 - alpha) + hue * alpha on
    # (n, 3) arrays (the same bits), with a third of the temporary memory.
    rest = 1.0 - alpha
    out = np.empty((n, 3), dtype=np.uint8)
    channel = np.empty(n)
    toward = np.empty(n)
    for c in range(3):
        np.multiply(float(floor[c]), rest, out=channel)
        hue = hues[0, c] if top is None else np.take(hues[:, c], top)
        np.multiply(hue, alpha, out=toward)
        channel += toward
        np.rint(channel, out=channel)
        np.clip(channel, 0, 255, out=channel)
        out[:, c] = channel
    return out


def intensity_of_ratio(rel: np.ndarray, scale: str = DEFAULT_SCALE) -> np.ndarray:
    """:func:`intensity` of beliefs already divided by their peak (values in ``[0, 1]``)."""
    if scale_of(scale) == "linear":
        level = np.clip(rel, 0.0, 1.0)  # a new array: ``rel`` is the caller's
        lit = level >= LINEAR_CUTOFF
        level[lit] = LINEAR_FLOOR + (1.0 - LINEAR_FLOOR) * level[lit]
        return level
    positive = rel > 0
    level = np.where(positive, rel, 1.0)
    # In place, in the order of 1 + log10(rel) / DECADES, clipped, scaled from the floor.
    np.log10(level, out=level)
    level /= DECADES
    level += 1.0
    np.clip(level, 0.0, 1.0, out=level)
    level *= 1.0 - FLOOR_STRENGTH
    level += FLOOR_STRENGTH
    level[~positive] = 0.0
    return level


def second_ghost(beliefs: np.ndarray, minimum: float = OUTLINE_STRENGTH) -> np.ndarray:
    """(n,) per cell the ghost with the second strongest colour there, if its strength is at
    least ``minimum`` on the log scale (0.7: a tenth of its peak, whatever scale the cells are
    drawn on); ``-1`` elsewhere (and everywhere with fewer than two ghosts)."""
    a = intensity(beliefs, "log")
    n = a.shape[1]
    if a.shape[0] < 2:
        return np.full(n, -1, dtype=np.int64)
    order = np.argsort(-a, axis=0, kind="stable")
    second = order[1]
    return np.where(a[second, np.arange(n)] >= minimum, second, -1)
