"""The board itself: beliefs as colours, the walls' rims and grid, the runner-up's outlines.

- :class:`BeliefLayer` -- a numpy image of the visible cells (walls, floor, jail and beliefs),
  one pixel a cell, or on a board seen at under a pixel a cell the cells under the view's
  pixels: only those cells are coloured (a lookup into their colours, the dead floor's and
  the wall's), put on a Surface with ``pygame.surfarray`` and scaled up. Its legend entry is
  the strength scale.
- :class:`WallLayer` -- on boards drawn whole at :data:`DETAIL_CELL`\\ + pixels a cell, wall
  rims and grid lines (kept in ``board.tables``) over the beliefs.
- :class:`OutlineLayer` -- overlapping ghosts: a cell is drawn in its strongest ghost's hue;
  a runner-up ghost strong there too gets an outline of its hue
  (:func:`~ghostbusters.display.colours.second_ghost`).
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np

from ghostbusters.board import Board
from ghostbusters.display import colours as pal
from ghostbusters.display.camera import Camera
from ghostbusters.display.frame import Frame
from ghostbusters.display.layers.base import Layer, LegendEntry
from ghostbusters.display.style import Style

#: Boards drawn whole at this many pixels a cell or more get wall rims and grid lines.
DETAIL_CELL = 6
#: Cells coloured per block (bounds the colouring's temporary memory on huge boards).
BLEND_BLOCK = 1 << 16
#: Outlines of a second ghost are drawn on cells of this many pixels or more, at most
#: ``MAX_OUTLINES`` of them (they mark where two beliefs meet, a few cells in play).
OUTLINE_CELL, MAX_OUTLINES = 8, 600
_COLORKEY = (255, 0, 255)


def beliefs_of(frame: Frame) -> np.ndarray:
    return np.asarray(frame.beliefs, dtype=np.float64)


def beliefs_key(frame: Frame, beliefs: np.ndarray) -> tuple:
    """What tells one frame's beliefs from another's without reading every cell: the turn,
    the array's identity and shape, and a sum over about a hundred columns of it."""
    n = beliefs.shape[1] if beliefs.ndim == 2 else beliefs.size
    return (frame.turn, id(frame.beliefs), beliefs.shape,
            float(beliefs[:, :: max(1, n // 97)].sum()) if beliefs.size else 0.0)


class BeliefLayer(Layer):
    """The cells coloured by the frame's beliefs (floor colour with ``show_beliefs`` off)."""

    depth = 0

    def __init__(self, board: Board, style: Style, num_ghosts: int) -> None:
        super().__init__(board, style, num_ghosts)
        self._paint = board.tables.get(("display", "paint"), self._draw_paint)
        self._image: np.ndarray | None = None
        self._image_key: tuple | None = None
        self._held: tuple | None = None
        self._peak: np.ndarray | None = None
        self._peak_key: tuple | None = None
        self._small: Any = None

    def _draw_paint(self) -> np.ndarray:
        """(width, height) in screen rows, what each square is: its cell's index, ``n`` for
        dead floor, ``n + 1`` for a wall (a cell wins over a wall); once per board."""
        board = self.board
        n, h = board.n, board.height
        paint = board.index_grid[:, ::-1].astype(np.int32, order="C")  # a new copy
        holes = np.flatnonzero(paint < 0)  # only the squares that are no cell are looked at
        x, row = np.unravel_index(holes, paint.shape)
        paint.ravel()[holes] = np.where(board.walls[x, h - 1 - row], n + 1, n)
        return paint

    def draw(self, surface: Any, camera: Camera, frame: Frame) -> None:
        pg = self.pg
        image = self._belief_image(camera, frame, beliefs_of(frame))
        if self._small is None or self._small.get_size() != image.shape[:2]:
            self._small = pg.Surface(image.shape[:2])
        small = self._small
        pg.surfarray.blit_array(small, image)
        if camera.scale < 1.0:  # already one pixel per pixel
            surface.blit(small, (0, 0))
        elif camera.whole:  # straight into the target: no new Surface, no blit
            pg.transform.scale(small, camera.board_size, surface)
        else:
            surface.fill(pal.BACKGROUND)
            c0, c1, r0, r1 = camera.visible()
            x, y = camera.px(c0, r0)
            x2, y2 = camera.px(c1, r1)
            surface.blit(pg.transform.scale(small, (max(1, x2 - x), max(1, y2 - y))), (x, y))

    def _belief_image(self, camera: Camera, frame: Frame, beliefs: np.ndarray) -> np.ndarray:
        """The board under the camera as a ``(columns, rows, 3)`` RGB image (walls, floor,
        beliefs): the visible cells, one pixel each; with fewer than one pixel a cell (a huge
        board seen whole) the cells under the view's pixels, one per pixel. Only those cells
        are coloured (per-pixel work, not per-cell: a million-cell board seen whole colours
        the view's pixels, a turn of play the visible cells). A pan or zoom between turns
        colours a margin of half a view around what it shows once, then only slices it."""
        key_of_beliefs = (frame.show_beliefs, self.style.belief_scale, *beliefs_key(frame, beliefs))
        paint = self._paint
        if camera.scale < 1.0:
            key = (key_of_beliefs, camera.offset, camera.scale, camera.board_size)
            if self._image_key != key:
                w, h = camera.board_size
                cols = np.minimum((camera.offset[0] + (np.arange(w) + 0.5) / camera.scale)
                                  .astype(int), self.board.width - 1)
                rows = np.minimum((camera.offset[1] + (np.arange(h) + 0.5) / camera.scale)
                                  .astype(int), self.board.height - 1)
                region = paint[cols][:, rows]  # whole columns first: two plain gathers
                self._image = self._colour(region, frame, beliefs, key_of_beliefs)
                self._image_key, self._held = key, None
            return cast(np.ndarray, self._image)  # made above, or kept from the last frame
        c0, c1, r0, r1 = camera.visible()
        held = self._held  # the beliefs and the cells (a0, a1, b0, b1) of self._image
        if held is None or held[0] != key_of_beliefs or not (
                held[1][0] <= c0 and c1 <= held[1][1] and held[1][2] <= r0 and r1 <= held[1][3]):
            bounds = (c0, c1, r0, r1)
            if held is not None and held[0] == key_of_beliefs:  # the camera moved between turns
                mc, mr = (c1 - c0) // 2, (r1 - r0) // 2
                bounds = (max(0, c0 - mc), min(self.board.width, c1 + mc),
                          max(0, r0 - mr), min(self.board.height, r1 + mr))
            a0, a1, b0, b1 = bounds
            self._image = self._colour(paint[a0:a1, b0:b1], frame, beliefs, key_of_beliefs)
            self._held, self._image_key = (key_of_beliefs, bounds), None
        # Both set: just made, or kept with the bounds that cover the view.
        a0, _, b0, _ = cast(tuple, self._held)[1]
        return cast(np.ndarray, self._image)[c0 - a0:c1 - a0, r0 - b0:r1 - b0]

    def _colour(self, region: np.ndarray, frame: Frame, beliefs: np.ndarray,
                key_of_beliefs: tuple) -> np.ndarray:
        """``region`` (squares of :meth:`_draw_paint`) as RGB: its cells' colours, then the
        dead floor and the wall, every square one lookup into that table."""
        n = self.board.n
        flat = region.ravel()
        is_cell = flat < n
        cells = flat[is_cell]
        colours = np.empty((cells.size + 2, 3), dtype=np.uint8)
        colours[cells.size] = pal.DEAD_FLOOR
        colours[cells.size + 1] = pal.WALL
        if frame.show_beliefs and beliefs.size:
            # Each ghost's peak over the whole board, kept while the beliefs are (panning).
            if self._peak_key != key_of_beliefs:
                self._peak, self._peak_key = beliefs.max(axis=1), key_of_beliefs
            # In blocks of cells: a million cells' float temporaries never exist at once.
            for a in range(0, cells.size, BLEND_BLOCK):
                b = min(cells.size, a + BLEND_BLOCK)
                colours[a:b] = pal.blend(beliefs[:, cells[a:b]], palette=self.style.palette,
                                         peak=self._peak, scale=self.style.belief_scale)
        else:
            colours[:cells.size] = pal.FLOOR
        slot = np.cumsum(is_cell, dtype=np.int32) - 1
        slot[~is_cell] = cells.size + flat[~is_cell] - n
        return np.take(colours, slot, axis=0).reshape(*region.shape, 3)

    def legend(self) -> tuple[LegendEntry, ...]:
        return (StrengthScale(self.style),)


#: The strength scale's labels at its two ends, by belief scale (the key L switches them).
SCALE_ENDS = {"linear": ("belief: 0", "peak (linear, L)"),
              "log": ("belief: 1/1,000", "peak (log, L)")}


class StrengthScale(LegendEntry):
    """The strength scale: p / (that ghost's peak) on the view's belief scale, in a neutral
    grey (every ghost's hue follows it). Its width is the widest scale's, so switching scales
    never reflows the legend."""

    def __init__(self, style: Style) -> None:
        super().__init__("", lambda target, box, line: None)
        self.style = style

    def _ends(self, scale: str | None = None) -> tuple[Any, Any]:
        lo, hi = SCALE_ENDS[scale or self.style.belief_scale]
        return (self.style.text(lo, pal.DIM_TEXT, small=True),
                self.style.text(hi, pal.DIM_TEXT, small=True))

    @staticmethod
    def bar_width(camera: Camera) -> int:
        return int(np.clip(camera.board_size[0] * 0.18, 40, 200))

    def width(self, style: Style, camera: Camera) -> int:
        widths = []
        for scale in SCALE_ENDS:
            lo, hi = self._ends(scale)
            if lo is None or hi is None:
                return 0
            widths.append(lo.get_width() + hi.get_width() + 12 + self.bar_width(camera))
        return max(widths)

    def draw(self, target: Any, x: int, y: int, style: Style, camera: Camera) -> None:
        pg, line = style.pg, style.line
        lo, hi = self._ends()
        bar_w = self.bar_width(camera)
        h = max(6, line - 10)
        scale = self.style.belief_scale
        ramp = pal.intensity((np.logspace(-pal.DECADES, 0, bar_w) if scale == "log"
                              else np.linspace(0, 1, bar_w))[None, :], scale)[0]
        grey = np.asarray(pal.FLOOR) * (1 - ramp[:, None]) + 235 * ramp[:, None]
        strip = np.clip(np.rint(grey), 0, 255).astype(np.uint8)
        bar = pg.surfarray.make_surface(np.repeat(strip[:, None, :], h, axis=1))
        entry = pg.Surface((lo.get_width() + hi.get_width() + bar_w + 12, line))
        entry.fill(pal.STATUS_BG)
        entry.blit(lo, (0, (line - lo.get_height()) // 2))
        entry.blit(bar, (lo.get_width() + 6, (line - h) // 2 - 1))
        entry.blit(hi, (lo.get_width() + bar_w + 12, (line - hi.get_height()) // 2))
        target.blit(entry, (x, y))


class WallLayer(Layer):
    """Wall rims and grid lines over a colour key, once per board and cell size."""

    depth = 10

    def __init__(self, board: Board, style: Style, num_ghosts: int) -> None:
        super().__init__(board, style, num_ghosts)
        self.surface: Any = None

    def fit(self, camera: Camera) -> None:
        self.surface = None
        if camera.whole and camera.scale >= DETAIL_CELL:
            self.surface = self.board.tables.get(("display", "walls", camera.cell),
                                                 lambda: self._draw_walls(camera))

    def _draw_walls(self, camera: Camera) -> Any:
        pg, board, c = self.pg, self.board, camera.cell
        layer = pg.Surface(camera.board_size)
        layer.fill(_COLORKEY)
        layer.set_colorkey(_COLORKEY)
        if c >= 10:  # grid lines only where they stay readable
            for i in range(board.n):
                pg.draw.rect(layer, pal.GRID, camera.cell_rect(i), 1)
        walls = board.walls
        h = board.height
        edge = max(1, c // 8)
        # A bright rim on the sides that face open floor: the maze reads as shapes.
        padded = np.pad(walls, 1, constant_values=True)
        open_side = {(0, 1): ~padded[1:-1, 2:], (0, -1): ~padded[1:-1, :-2],
                     (-1, 0): ~padded[:-2, 1:-1], (1, 0): ~padded[2:, 1:-1]}
        for x, y in np.argwhere(walls).tolist():
            row = h - 1 - y
            rect = pg.Rect(x * c, row * c, c, c)
            layer.fill(pal.WALL, rect)
            if open_side[(0, 1)][x, y]:
                layer.fill(pal.WALL_EDGE, pg.Rect(rect.x, rect.y, c, edge))
            if open_side[(0, -1)][x, y]:
                layer.fill(pal.WALL_EDGE, pg.Rect(rect.x, rect.bottom - edge, c, edge))
            if open_side[(-1, 0)][x, y]:
                layer.fill(pal.WALL_EDGE, pg.Rect(rect.x, rect.y, edge, c))
            if open_side[(1, 0)][x, y]:
                layer.fill(pal.WALL_EDGE, pg.Rect(rect.right - edge, rect.y, edge, c))
        return layer

    def draw(self, surface: Any, camera: Camera, frame: Frame) -> None:
        if self.surface is not None:
            surface.blit(self.surface, (0, 0))


class OutlineLayer(Layer):
    """The runner-up ghost's hue as an outline where it is strong too (see colours)."""

    depth = 20

    def draw(self, surface: Any, camera: Camera, frame: Frame) -> None:
        beliefs = beliefs_of(frame)
        if not (frame.show_beliefs and beliefs.shape[0] > 1 and camera.scale >= OUTLINE_CELL):
            return
        cells = camera.visible_cells()
        second = pal.second_ghost(beliefs[:, cells] if cells.size < self.board.n else beliefs)
        where = np.flatnonzero(second >= 0)[:MAX_OUTLINES]
        width = max(2, camera.cell // 7)
        rects = camera.cell_rects(cells[where]).tolist()
        for g, rect in zip(second[where].tolist(), rects):
            self.pg.draw.rect(surface, self.style.ghost_colour(g), rect, width)

    def legend(self) -> tuple[LegendEntry, ...]:
        return (LegendEntry("2nd ghost there too", self._icon),) if self.num_ghosts >= 2 else ()

    def _icon(self, target: Any, box: Any, line: int) -> None:
        target.fill(tuple(int(v * 0.6) for v in self.style.ghost_colour(0)), box)
        self.pg.draw.rect(target, self.style.ghost_colour(1), box, max(2, line // 8))
