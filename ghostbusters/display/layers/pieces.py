"""The pieces: Pacman, the true ghosts and the jail of caught ghosts, and the shapes they are
drawn with (the legend draws the same shapes).

- :func:`draw_pacman`, :func:`draw_ghost`, :func:`draw_marker` -- the shapes.
- :class:`PacmanLayer`, :class:`GhostLayer` -- the :class:`~ghostbusters.display.frame.Pacman`
  and :class:`~ghostbusters.display.frame.TrueGhosts` overlays (a true ghost: a contrasting
  body in an outline of its hue, never camouflaged on its own belief); on a huge board's tiny cells
  a piece keeps at least :data:`~ghostbusters.display.camera.MIN_PIECE` pixels.
- :class:`JailLayer`, :func:`jail_squares` -- the CS188 jail (open squares no ghost can
  reach): caught ghost ``g`` is drawn in the ``g``-th square; on a map without one, only the
  status bar says so.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ghostbusters.board import Board
from ghostbusters.display import colours as pal
from ghostbusters.display.camera import MIN_PIECE, Camera
from ghostbusters.display.frame import Frame, Pacman, TrueGhosts
from ghostbusters.display.layers.base import Layer, LegendEntry
from ghostbusters.display.style import Style

#: Screen angle of the mouth for North, South, East, West (y grows downwards).
_MOUTH_ANGLE = {1: -90.0, 2: 90.0, 3: 0.0, 4: 180.0}


def draw_pacman(pg: Any, area: Any, at: tuple[int, int], facing: int | None, size: float) -> None:
    """Pacman centred at ``at``, ``size`` pixels wide, his mouth towards ``facing``."""
    cx, cy = at
    radius = max(2, int(size * 0.42))
    angle = _MOUTH_ANGLE.get(facing or 3, 0.0)
    mouth = 35.0
    steps = 24
    pts: list[tuple[float, float]] = [(cx, cy)]
    for k in range(steps + 1):
        a = math.radians(angle + mouth + (360 - 2 * mouth) * k / steps)
        pts.append((cx + radius * math.cos(a), cy + radius * math.sin(a)))
    pg.draw.polygon(area, pal.PACMAN, pts)
    pg.draw.polygon(area, (90, 70, 0), pts, 1)


def draw_ghost(pg: Any, area: Any, r: Any, colour: pal.Colour, outlined: bool = False) -> None:
    """A ghost icon filling the rect ``r`` (a cell, a jail square, a legend swatch): a body in
    ``colour``; ``outlined``, a body that contrasts with every hue (white, or dark for a light
    hue) inside a thick outline in ``colour`` -- the true ghost on its own belief's hue."""
    pad = max(1, r.width // 8)
    left, right = r.x + pad, r.right - pad
    top, bottom = r.y + pad, r.bottom - pad
    rad = (right - left) / 2
    cx = (left + right) / 2
    head = top + rad
    pts = [(cx + rad * math.cos(math.radians(a)), head - rad * math.sin(math.radians(a)))
           for a in range(180, -1, -15)]
    pts += [(right, bottom)]
    for k in range(1, 7):  # a wavy hem
        pts.append((right - (right - left) * k / 6, bottom - (rad * 0.35 if k % 2 else 0)))
    if outlined:
        pg.draw.polygon(area, ghost_body(colour), pts)
        pg.draw.polygon(area, colour, pts, max(2, r.width // 10))
    else:
        pg.draw.polygon(area, colour, pts)
    pg.draw.polygon(area, (0, 0, 0), pts, 1)
    eye = max(1, int(rad * 0.28))
    for ex in (cx - rad * 0.38, cx + rad * 0.38):
        pg.draw.circle(area, (255, 255, 255), (int(ex), int(head)), eye)
        pg.draw.circle(area, (20, 20, 60), (int(ex), int(head)), max(1, eye // 2))


def ghost_body(colour: pal.Colour) -> pal.Colour:
    """The body of an outlined ghost of ``colour``: white, or near-black for a light hue."""
    light = 0.2126 * colour[0] + 0.7152 * colour[1] + 0.0722 * colour[2] > 200
    return (24, 24, 36) if light else (250, 250, 250)


def marker_label(style: Style, g: int) -> Any:
    """Ghost ``g``'s number, in its hue (``None`` without fonts)."""
    return style.text(str(g + 1), style.ghost_colour(g), small=True)


def draw_marker(style: Style, area: Any, g: int, centre: tuple[int, int], radius: int) -> None:
    """Ghost ``g``'s number in a black disc of ``radius``."""
    label = marker_label(style, g)
    style.pg.draw.circle(area, (0, 0, 0), centre, radius)
    if label is not None:
        area.blit(label, label.get_rect(center=centre))


def jail_squares(board: Board) -> np.ndarray:
    """(k, 2) the ``(x, y)`` of the open squares no ghost can reach, top row first then by x."""
    def make() -> np.ndarray:
        # The squares that are no cell, then the open ones among them (few, on a huge board).
        holes = np.flatnonzero(board.index_grid < 0)
        xy = np.stack(np.unravel_index(holes, board.index_grid.shape), axis=1)
        xy = xy[~board.walls[xy[:, 0], xy[:, 1]]]
        order = np.lexsort((xy[:, 0], -xy[:, 1])) if len(xy) else np.arange(0)
        return xy[order]

    return board.tables.get(("display", "jail"), make)


class JailLayer(Layer):
    """Caught ghosts in the jail squares (ghost ``g`` in square ``g``)."""

    depth = 70

    def __init__(self, board: Board, style: Style, num_ghosts: int) -> None:
        super().__init__(board, style, num_ghosts)
        self.squares = jail_squares(board)

    def draw(self, surface: Any, camera: Camera, frame: Frame) -> None:
        jail = self.squares
        caught = frame.caught(self.num_ghosts)
        if not len(jail) or not any(caught):
            return
        for g, is_caught in enumerate(caught):
            if not is_caught:
                continue
            x, y = jail[min(g, len(jail) - 1)].tolist()
            px, py = camera.px(x, self.board.height - 1 - y)
            c = camera.cell
            draw_ghost(self.pg, surface, self.pg.Rect(px, py, c, c), self.style.ghost_colour(g))

    def legend(self) -> tuple[LegendEntry, ...]:
        return (LegendEntry("caught", self._icon),) if len(self.squares) else ()

    def _icon(self, target: Any, box: Any, line: int) -> None:
        target.fill(pal.DEAD_FLOOR, box)
        self.pg.draw.rect(target, pal.WALL_EDGE, box, 1)
        draw_ghost(self.pg, target, box.inflate(-2, -2), self.style.ghost_colour(0))


class GhostLayer(Layer):
    """The true ghosts (:class:`~ghostbusters.display.frame.TrueGhosts`), caught ones left out."""

    depth = 80

    def draw(self, surface: Any, camera: Camera, frame: Frame) -> None:
        ghosts = frame.overlay(TrueGhosts)
        if ghosts is None:
            return
        for g, cell in enumerate(np.asarray(ghosts.cells).tolist()):
            if cell >= 0:
                draw_ghost(self.pg, surface, camera.piece_rect(int(cell)), self.style.ghost_colour(g),
                           outlined=True)

    def legend(self) -> tuple[LegendEntry, ...]:
        return (LegendEntry("true ghost (G)", self._icon),)

    def _icon(self, target: Any, box: Any, line: int) -> None:
        draw_ghost(self.pg, target, box, self.style.ghost_colour(0), outlined=True)


class PacmanLayer(Layer):
    """Pacman (:class:`~ghostbusters.display.frame.Pacman`), his mouth towards his last move."""

    depth = 90

    def draw(self, surface: Any, camera: Camera, frame: Frame) -> None:
        pacman = frame.overlay(Pacman)
        if pacman is None:
            return
        draw_pacman(self.pg, surface, camera.piece_rect(pacman.cell).center, pacman.facing,
                    max(camera.scale, MIN_PIECE))

    def legend(self) -> tuple[LegendEntry, ...]:
        return (LegendEntry("Pacman", self._icon),)

    def _icon(self, target: Any, box: Any, line: int) -> None:
        draw_pacman(self.pg, target, box.center, 3, line * 0.9)
