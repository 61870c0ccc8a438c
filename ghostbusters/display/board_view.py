"""The pygame board renderer: one frame (board, Pacman, beliefs, readings, status) on a Surface.

- :func:`load_pygame` -- pygame, imported on first use, with a clear error if it is missing
  (the rest of the package imports without it).
- :class:`Frame` -- everything one frame shows. Beliefs are any ``(G, n)`` array (filtered,
  smoothed, a replay's), ``paths`` overlays one cell path per ghost (a Viterbi path),
  ``particles`` one cell array per ghost (drawn as dots).
- :class:`BoardView` -- draws frames of one board at one cell size, through a camera: a view
  no larger than ``viewport`` pixels shows the part of a large board under the camera
  (:meth:`BoardView.pan`, :meth:`BoardView.zoom_by`), and only that part is computed and drawn.
  The belief layer is a numpy image of the visible cells (walls, floor, jail and beliefs),
  one pixel a cell, or on a board seen at under a pixel a cell the cells under the view's
  pixels: only those cells are coloured (a lookup into their colours, the dead floor's and
  the wall's), put on a Surface with ``pygame.surfarray`` and scaled up; on boards drawn
  whole at 6+ pixels a cell a wall layer with bright rims and grid lines (kept in
  ``board.tables``) goes on top.
- Overlapping ghosts: a cell is drawn in its strongest ghost's hue; a runner-up ghost strong
  there too gets an outline of its hue (:func:`~ghostbusters.display.colours.second_ghost`).
- The CS188 jail (open squares no ghost can reach): captured ghosts are drawn there, ghost ``g``
  in the ``g``-th square; on a map without one, in the status bar.
- The status bar: title and note, turn and score (and the live settings), each ghost's reading
  behind its swatch, and the legend -- the strength scale and what the icons and markers mean.
  Text scales with the cell size (``--zoom``, the window size).
- :func:`render_frame` -- a frame on a new off-screen Surface (kept for old callers; the frame
  renderer of every view is :mod:`ghostbusters.display.render`).

Screen coordinates: cell ``(x, y)`` is drawn at column ``x``, row ``height - 1 - y`` (``y = 0``
at the bottom, as in the map text), shifted by the camera.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from ghostbusters.board import Board
from ghostbusters.display import colours as pal
from ghostbusters.errors import GhostbustersError
from ghostbusters.models.sensors import Sensor

#: Cell sizes (pixels) outside this range are clamped; a large board may go below ``MIN_CELL``
#: to fit (down to ``MIN_SCALE``) but then draws no pieces' detail.
MIN_CELL, MAX_CELL = 4, 96
MIN_SCALE = 0.05
#: Boards drawn whole at this many pixels a cell or more get wall rims and grid lines.
DETAIL_CELL = 6
#: Cells coloured per block (bounds the colouring's temporary memory on huge boards).
BLEND_BLOCK = 1 << 16
#: Pieces (Pacman, ghosts) are drawn at least this many pixels wide.
MIN_PIECE = 14
#: Outlines of a second ghost are drawn on cells of this many pixels or more, at most
#: ``MAX_OUTLINES`` of them (they mark where two beliefs meet, a few cells in play).
OUTLINE_CELL, MAX_OUTLINES = 8, 600
#: The largest view a camera opens (pixels), unless ``viewport`` says.
DEFAULT_VIEWPORT = (1280, 760)
_COLORKEY = (255, 0, 255)


def load_pygame() -> Any:
    """The ``pygame`` module; ``GhostbustersError`` naming the package if it is missing."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    if "pygame" in sys.modules:
        return sys.modules["pygame"]
    # pygame.pkgdata imports setuptools' pkg_resources when it can: 0.1-0.2 s of every
    # window's start, and a DeprecationWarning. Without it pkgdata reads the same files from
    # pygame's folder, so it is hidden while pygame loads (and only then).
    hidden = "pkg_resources" not in sys.modules
    if hidden:
        sys.modules["pkg_resources"] = None  # type: ignore[assignment]
    try:
        import pygame
    except ImportError:
        raise GhostbustersError(
            "the pygame display needs the pygame package: pip install pygame "
            "(or use `ghostbusters run --text`)"
        ) from None
    finally:
        if hidden and sys.modules.get("pkg_resources", 0) is None:
            del sys.modules["pkg_resources"]
    return pygame


@dataclass
class Frame:
    """What one frame shows.

    Attributes
    ----------
    beliefs : (G, n) beliefs to colour the cells with (rows of zeros draw nothing).
    pacman : Pacman's cell, or ``None`` (bust mode has no Pacman).
    readings : the latest reading per ghost (``None``: none, or captured).
    turn, score : shown in the status bar.
    title : the pane's name (the inference module).
    note : extra status text at the right of the title (e.g. the TV distance).
    ghosts : true ghost cells to draw (``-1`` = captured), or ``None`` to hide them.
    paths : optional overlay, one sequence of cells per ghost (e.g. a Viterbi path).
    facing : Pacman's last move (the way his mouth points).
    numbers : ``"off"``, ``"argmax"`` (each ghost's number on its most likely cell) or
        ``"all"`` (every cell's total belief in percent, as bust mode shows).
    show_beliefs : colour the cells by belief.
    marks : cell -> colour of a small dot (bust mode's probe readings).
    captured : which ghosts are caught (drawn in the jail); ``None``: the ghosts whose
        reading is ``None`` (the hunt's rule; bust mode says it explicitly).
    particles : one array of cells per ghost (a particle filter's particles), drawn as dots.
    status : extra text on the turn line (the live settings).
    """

    beliefs: np.ndarray
    pacman: int | None = None
    readings: Sequence[int | None] = ()
    turn: int = 0
    score: int = 0
    title: str = ""
    note: str = ""
    ghosts: np.ndarray | None = None
    paths: Sequence[Sequence[int]] | None = None
    facing: int | None = None
    numbers: str = "off"
    show_beliefs: bool = True
    marks: dict[int, pal.Colour] = field(default_factory=dict)
    captured: Sequence[bool] | None = None
    particles: Sequence[np.ndarray] | None = None
    status: str = ""

    def caught(self, num_ghosts: int) -> list[bool]:
        if self.captured is not None:
            return [bool(c) for c in self.captured][:num_ghosts]
        return [g < len(self.readings) and self.readings[g] is None for g in range(num_ghosts)]


def default_cell_size(board: Board, panes: int = 1, zoom: float = 1.0,
                      max_size: tuple[int, int] = DEFAULT_VIEWPORT) -> int:
    """A cell size that fits ``panes`` boards side by side in ``max_size``, times ``zoom``
    (at least :data:`MIN_CELL`: a larger board is shown through the camera)."""
    fit = min(max_size[0] / (panes * board.width), max_size[1] / board.height, 40)
    return int(np.clip(round(fit * zoom), MIN_CELL, MAX_CELL))


def fit_scale(board: Board, panes: int = 1, zoom: float = 1.0,
              max_size: tuple[int, int] = DEFAULT_VIEWPORT) -> float:
    """Pixels per cell at which the whole board fits ``max_size`` (below 1 on a huge board),
    times ``zoom``, within :data:`MIN_SCALE`..:data:`MAX_CELL`."""
    fit = min(max_size[0] / (panes * board.width), max_size[1] / board.height, 40)
    if fit >= MIN_CELL:
        return float(default_cell_size(board, panes, zoom, max_size))
    return float(np.clip(fit * zoom, MIN_SCALE, MAX_CELL))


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


#: What each legend entry says.
LEGEND_LABELS = {
    "pacman": "Pacman", "ghost": "true ghost (G)", "marker": "most likely cell (N)",
    "outline": "2nd ghost there too", "dots": "particles (Shift+D)", "jail": "caught",
    "probe": "reading at a probe", "percent": "belief %", "path": "Viterbi path (V)",
}
#: The legend entries of each view (the strength scale always comes first).
LEGENDS: dict[str, tuple[str, ...]] = {
    "hunt": ("pacman", "ghost", "marker", "outline", "dots", "jail"),
    "bust": ("percent", "probe", "outline", "ghost", "jail"),
    "replay": ("pacman", "ghost", "marker", "outline", "path", "jail"),
    "stationary": ("marker",),
}


class BoardView:
    """Draws :class:`Frame` s of one board with square cells of ``cell`` pixels.

    Parameters
    ----------
    board : the board.
    cell : pixels per cell (a float below :data:`MIN_CELL` for a huge board seen whole).
    num_ghosts : ghosts in the status bar and legend.
    sensor : formats the readings (``None``: shown as numbers).
    palette : the ghost hues (:data:`~ghostbusters.display.colours.PALETTES`).
    viewport : the largest board area in pixels; a board larger than that at ``cell`` is seen
        through the camera (``None``: always the whole board).
    legend : the legend's entries (:data:`LEGENDS` names a set per view: ``"hunt"``,
        ``"bust"``, ``"replay"``, ``"stationary"``), or ``()`` for none.
    """

    def __init__(self, board: Board, cell: float, num_ghosts: int,
                 sensor: Sensor | None = None, palette: str = "default",
                 viewport: tuple[int, int] | None = None,
                 legend: str | Sequence[str] = "hunt") -> None:
        self.pg = load_pygame()
        self.board = board
        self.num_ghosts = num_ghosts
        self.sensor = sensor
        self.palette = palette
        self.hues = pal.hues_of(palette)
        entries = LEGENDS[legend] if isinstance(legend, str) else legend
        # Only what this board can show: no runner-up with one ghost, no jail without one.
        self.legend = tuple(e for e in entries if not (e == "outline" and num_ghosts < 2)
                            and not (e == "jail" and not len(jail_squares(board))))
        self.viewport = viewport
        # Screen column/row of every cell, and what each square of the board is.
        self._col = board.xy[:, 0]
        self._row = (board.height - 1 - board.xy[:, 1]).astype(np.int32)
        self._paint = board.tables.get(("display", "paint"), self._draw_paint)
        self._image: np.ndarray | None = None
        self._image_key: tuple | None = None
        self._held: tuple | None = None
        self._peak: np.ndarray | None = None
        self._peak_key: tuple | None = None
        self._small: Any = None
        self._texts: dict[tuple, Any] = {}
        self._jail = jail_squares(board)
        self.offset = (0.0, 0.0)  # the camera: the cell column/row at the area's top left
        self._set_scale(cell)

    # -- geometry ---------------------------------------------------------------------------

    def _set_scale(self, cell: float) -> None:
        """Pixels per cell; the sizes, fonts and status bar that follow from it."""
        board = self.board
        self.scale = float(np.clip(cell, MIN_SCALE, MAX_CELL))
        if self.scale >= MIN_CELL:
            self.scale = float(int(self.scale))
        self.cell = max(1, int(self.scale))
        whole = (int(math.ceil(board.width * self.scale)), int(math.ceil(board.height * self.scale)))
        if self.viewport is not None:
            self.board_size = (min(whole[0], self.viewport[0]), min(whole[1], self.viewport[1]))
        else:
            self.board_size = whole
        self.whole = self.board_size == whole
        # Text follows the cells (zoom, window size), never below legible in compare panes.
        size = int(np.clip(self.scale * 0.62, 17, 46))
        if not self.whole or self.scale < MIN_CELL:  # huge boards: size text by the view
            size = int(np.clip(self.board_size[0] / 45, 17, 30))
        self.font = self._font(size)
        self.small = self._font(max(14, int(size * 0.8)))
        self.line = (self.font.get_linesize() if self.font else 16) + 2
        self._legend_rows = self._legend_layout() if self.legend else []
        self.status_height = (3 + len(self._legend_rows)) * self.line + 8
        self.size = (self.board_size[0], self.board_size[1] + self.status_height)
        self._walls = self._wall_layer() if self.whole and self.scale >= DETAIL_CELL else None
        self._scale_bar = None
        self._legend: Any = None

    def pan(self, dx: float, dy: float) -> None:
        """Move the camera by ``dx``, ``dy`` pixels (clamped to the board)."""
        self.offset = (self.offset[0] + dx / self.scale, self.offset[1] + dy / self.scale)
        self._clamp()

    def zoom_by(self, factor: float, at: tuple[int, int] | None = None) -> None:
        """Scale the cells by ``factor`` keeping the cell under pixel ``at`` (default: the
        middle) where it is; the view keeps its pixel size."""
        w, h = self.board_size
        ax, ay = at if at is not None else (w / 2, h / 2)
        cx, cy = self.offset[0] + ax / self.scale, self.offset[1] + ay / self.scale
        size, viewport = self.board_size, self.viewport
        self.viewport = size  # keep the window's view size
        # Never out beyond the whole board filling the view.
        least = min(size[0] / self.board.width, size[1] / self.board.height)
        self._set_scale(max(self.scale * factor, least))
        self.viewport = viewport
        self.offset = (cx - ax / self.scale, cy - ay / self.scale)
        self._clamp()

    def _clamp(self) -> None:
        w, h = self.board_size
        mx = max(0.0, self.board.width - w / self.scale)
        my = max(0.0, self.board.height - h / self.scale)
        self.offset = (float(np.clip(self.offset[0], 0, mx)), float(np.clip(self.offset[1], 0, my)))

    def _px(self, col: float, row: float) -> tuple[int, int]:
        return (int(round((col - self.offset[0]) * self.scale)),
                int(round((row - self.offset[1]) * self.scale)))

    def cell_rect(self, i: int, origin: tuple[int, int] = (0, 0)) -> Any:
        """The pygame ``Rect`` of cell ``i``."""
        x, y = self._px(self._col[i], self._row[i])
        x2, y2 = self._px(self._col[i] + 1, self._row[i] + 1)
        return self.pg.Rect(origin[0] + x, origin[1] + y, max(1, x2 - x), max(1, y2 - y))

    def cell_rects(self, cells: np.ndarray) -> np.ndarray:
        """(k, 4) ``x, y, w, h`` of many cells at once (what :meth:`cell_rect` gives one)."""
        cells = np.asarray(cells, dtype=np.int64)
        x = np.rint((self._col[cells] - self.offset[0]) * self.scale).astype(np.int64)
        y = np.rint((self._row[cells] - self.offset[1]) * self.scale).astype(np.int64)
        x2 = np.rint((self._col[cells] + 1 - self.offset[0]) * self.scale).astype(np.int64)
        y2 = np.rint((self._row[cells] + 1 - self.offset[1]) * self.scale).astype(np.int64)
        return np.stack([x, y, np.maximum(1, x2 - x), np.maximum(1, y2 - y)], axis=1)

    def piece_rect(self, i: int) -> Any:
        """Where a piece (a ghost) on cell ``i`` is drawn: the cell, or on a huge board's tiny
        cells a square of :data:`MIN_PIECE` pixels around it, so it can be found."""
        r = self.cell_rect(i)
        if r.width >= MIN_PIECE:
            return r
        piece = self.pg.Rect(0, 0, MIN_PIECE, MIN_PIECE).move(r.centerx - MIN_PIECE // 2,
                                                                r.centery - MIN_PIECE // 2)
        view = self.pg.Rect((0, 0), self.board_size)
        # Whole, even on a corner cell; but a cell the camera does not show keeps its piece
        # out of view too (clamped, it would be drawn at the edge as if it were there).
        return piece.clamp(view) if view.colliderect(r) else piece

    def centre(self, i: int, origin: tuple[int, int] = (0, 0)) -> tuple[int, int]:
        x, y = self._px(self._col[i] + 0.5, self._row[i] + 0.5)
        return (origin[0] + x, origin[1] + y)

    def cell_at(self, pos: tuple[int, int], origin: tuple[int, int] = (0, 0)) -> int:
        """The cell under pixel ``pos``, or -1 (a wall, off the board, the status bar)."""
        px, py = pos[0] - origin[0], pos[1] - origin[1]
        if not (0 <= px < self.board_size[0] and 0 <= py < self.board_size[1]):
            return -1
        col = int(math.floor(px / self.scale + self.offset[0]))
        row = int(math.floor(py / self.scale + self.offset[1]))
        if not (0 <= col < self.board.width and 0 <= row < self.board.height):
            return -1
        return int(self.board.index_grid[col, self.board.height - 1 - row])

    def visible(self) -> tuple[int, int, int, int]:
        """The columns ``c0..c1`` and rows ``r0..r1`` (half-open) under the camera."""
        w, h = self.board_size
        c0, r0 = int(math.floor(self.offset[0])), int(math.floor(self.offset[1]))
        c1 = min(self.board.width, int(math.ceil(self.offset[0] + w / self.scale)))
        r1 = min(self.board.height, int(math.ceil(self.offset[1] + h / self.scale)))
        return c0, c1, r0, r1

    def visible_cells(self) -> np.ndarray:
        """The cell indices under the camera (all of them when the board is seen whole)."""
        if self.whole:
            return np.arange(self.board.n)
        c0, c1, r0, r1 = self.visible()
        grid = self.board.index_grid[c0:c1, self.board.height - r1: self.board.height - r0]
        return grid[grid >= 0]

    def ghost_colour(self, g: int) -> pal.Colour:
        return self.hues[g % len(self.hues)]

    # -- pre-rendered layers ----------------------------------------------------------------

    def _font(self, size: int) -> Any:
        pg = self.pg
        try:
            if not pg.font.get_init():
                pg.font.init()
            return pg.font.Font(None, size)
        except Exception:  # no font support: the frame is drawn without text
            return None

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

    def _wall_layer(self) -> Any:
        """Wall rims and grid lines over a colour key, once per board and cell size."""
        return self.board.tables.get(("display", "walls", self.cell), self._draw_wall_layer)

    def _draw_wall_layer(self) -> Any:
        pg, board, c = self.pg, self.board, self.cell
        layer = pg.Surface(self.board_size)
        layer.fill(_COLORKEY)
        layer.set_colorkey(_COLORKEY)
        if c >= 10:  # grid lines only where they stay readable
            for i in range(board.n):
                pg.draw.rect(layer, pal.GRID, self.cell_rect(i), 1)
        walls = board.walls
        w, h = board.width, board.height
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
        del w
        return layer

    def text(self, s: str, colour: pal.Colour, small: bool = False) -> Any:
        """A rendered text surface, kept: a status bar re-renders only what changed."""
        font = self.small if small else self.font
        if font is None:
            return None
        key = (s, colour, small)
        surf = self._texts.get(key)
        if surf is None:
            if len(self._texts) > 2048:
                self._texts.clear()
            surf = font.render(s, True, colour)
            self._texts[key] = surf
        return surf

    # -- drawing ----------------------------------------------------------------------------

    def _belief_image(self, frame: Frame, beliefs: np.ndarray) -> np.ndarray:
        """The board under the camera as a ``(columns, rows, 3)`` RGB image (walls, floor,
        beliefs): the visible cells, one pixel each; with fewer than one pixel a cell (a huge
        board seen whole) the cells under the view's pixels, one per pixel. Only those cells
        are coloured (per-pixel work, not per-cell: a million-cell board seen whole colours
        the view's pixels, a turn of play the visible cells). A pan or zoom between turns
        colours a margin of half a view around what it shows once, then only slices it."""
        n = self.board.n
        beliefs_key = (frame.show_beliefs, frame.turn, id(frame.beliefs), beliefs.shape,
                       float(beliefs[:, :: max(1, n // 97)].sum()) if beliefs.size else 0.0)
        paint = self._paint
        if self.scale < 1.0:
            key = (beliefs_key, self.offset, self.scale, self.board_size)
            if self._image_key != key:
                w, h = self.board_size
                cols = np.minimum((self.offset[0] + (np.arange(w) + 0.5) / self.scale)
                                  .astype(int), self.board.width - 1)
                rows = np.minimum((self.offset[1] + (np.arange(h) + 0.5) / self.scale)
                                  .astype(int), self.board.height - 1)
                region = paint[cols][:, rows]  # whole columns first: two plain gathers
                self._image = self._colour(region, frame, beliefs, beliefs_key)
                self._image_key, self._held = key, None
            return cast(np.ndarray, self._image)  # made above, or kept from the last frame
        c0, c1, r0, r1 = self.visible()
        held = self._held  # the beliefs and the cells (a0, a1, b0, b1) of self._image
        if held is None or held[0] != beliefs_key or not (
                held[1][0] <= c0 and c1 <= held[1][1] and held[1][2] <= r0 and r1 <= held[1][3]):
            bounds = (c0, c1, r0, r1)
            if held is not None and held[0] == beliefs_key:  # the camera moved between turns
                mc, mr = (c1 - c0) // 2, (r1 - r0) // 2
                bounds = (max(0, c0 - mc), min(self.board.width, c1 + mc),
                          max(0, r0 - mr), min(self.board.height, r1 + mr))
            a0, a1, b0, b1 = bounds
            self._image = self._colour(paint[a0:a1, b0:b1], frame, beliefs, beliefs_key)
            self._held, self._image_key = (beliefs_key, bounds), None
        # Both set: just made, or kept with the bounds that cover the view.
        a0, _, b0, _ = cast(tuple, self._held)[1]
        return cast(np.ndarray, self._image)[c0 - a0:c1 - a0, r0 - b0:r1 - b0]

    def _colour(self, region: np.ndarray, frame: Frame, beliefs: np.ndarray,
                beliefs_key: tuple) -> np.ndarray:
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
            if self._peak_key != beliefs_key:
                self._peak, self._peak_key = beliefs.max(axis=1), beliefs_key
            # In blocks of cells: a million cells' float temporaries never exist at once.
            for a in range(0, cells.size, BLEND_BLOCK):
                b = min(cells.size, a + BLEND_BLOCK)
                colours[a:b] = pal.blend(beliefs[:, cells[a:b]], palette=self.palette,
                                         peak=self._peak)
        else:
            colours[:cells.size] = pal.FLOOR
        slot = np.cumsum(is_cell, dtype=np.int32) - 1
        slot[~is_cell] = cells.size + flat[~is_cell] - n
        return np.take(colours, slot, axis=0).reshape(*region.shape, 3)

    def draw(self, target: Any, frame: Frame, origin: tuple[int, int] = (0, 0)) -> None:
        """Draw ``frame`` onto ``target`` with the board's top-left corner at ``origin``."""
        pg = self.pg
        beliefs = np.asarray(frame.beliefs, dtype=np.float64)
        area = target.subsurface(pg.Rect(origin, self.board_size))
        image = self._belief_image(frame, beliefs)
        if self._small is None or self._small.get_size() != image.shape[:2]:
            self._small = pg.Surface(image.shape[:2])
        small = self._small
        pg.surfarray.blit_array(small, image)
        if self.scale < 1.0:  # already one pixel per pixel
            area.blit(small, (0, 0))
        elif self.whole:  # straight into the target: no new Surface, no blit
            pg.transform.scale(small, self.board_size, area)
        else:
            area.fill(pal.BACKGROUND)
            c0, c1, r0, r1 = self.visible()
            x, y = self._px(c0, r0)
            x2, y2 = self._px(c1, r1)
            area.blit(pg.transform.scale(small, (max(1, x2 - x), max(1, y2 - y))), (x, y))
        if self._walls is not None:
            area.blit(self._walls, (0, 0))
        if frame.show_beliefs and beliefs.shape[0] > 1 and self.scale >= OUTLINE_CELL:
            self._draw_outlines(area, beliefs)
        if frame.particles is not None:
            self._draw_particles(area, frame.particles)
        if frame.paths:
            self._draw_paths(area, frame.paths)
        for cell, colour in frame.marks.items():
            r = self.cell_rect(cell)
            pg.draw.circle(area, colour, (r.x + self.cell // 4 + 1, r.y + self.cell // 4 + 1),
                           max(2, self.cell // 6))
        if frame.numbers == "all":
            self._draw_percentages(area, beliefs)
        caught = frame.caught(self.num_ghosts)
        self._draw_jail(area, caught)
        if frame.ghosts is not None:
            for g, cell in enumerate(np.asarray(frame.ghosts).tolist()):
                if cell >= 0:
                    self._draw_ghost(area, self.piece_rect(int(cell)), self.ghost_colour(g))
        if frame.pacman is not None:
            self._draw_pacman(area, frame.pacman, frame.facing,
                              at=self.piece_rect(frame.pacman).center)
        if frame.numbers == "argmax":
            self._draw_argmax(area, beliefs)
        self._draw_status(target, frame, (origin[0], origin[1] + self.board_size[1]), caught)

    def _draw_outlines(self, area: Any, beliefs: np.ndarray) -> None:
        """The runner-up ghost's hue as an outline where it is strong too (see colours)."""
        cells = self.visible_cells()
        second = pal.second_ghost(beliefs[:, cells] if cells.size < self.board.n else beliefs)
        where = np.flatnonzero(second >= 0)[:MAX_OUTLINES]
        width = max(2, self.cell // 7)
        rects = self.cell_rects(cells[where]).tolist()
        for g, rect in zip(second[where].tolist(), rects):
            self.pg.draw.rect(area, self.ghost_colour(g), rect, width)

    def _draw_particles(self, area: Any, particles: Sequence[np.ndarray]) -> None:
        """Particles as dots: one dot per cell that holds any, its area following the share of
        that ghost's particles there; ghost ``g``'s dots sit at their own spot in the cell."""
        pg, n = self.pg, self.board.n
        spots = ((0.3, 0.3), (0.7, 0.7), (0.7, 0.3), (0.3, 0.7), (0.5, 0.5))
        visible = None if self.whole else np.zeros(n, dtype=bool)
        if visible is not None:
            visible[self.visible_cells()] = True
        biggest = max(1.5, self.scale * 0.22)
        for g, cells in enumerate(particles):
            cells = np.asarray(cells).ravel()
            cells = cells[(cells >= 0) & (cells < n)]
            if not cells.size:
                continue
            counts = np.bincount(cells, minlength=n)
            held = np.flatnonzero(counts if visible is None else counts * visible)
            radius = np.maximum(1.0, biggest * np.sqrt(counts[held] / counts.max()))
            sx, sy = spots[g % len(spots)]
            colour = self.ghost_colour(g)
            for cell, rad in zip(held.tolist(), radius.tolist()):
                x, y = self._px(self._col[cell] + sx, self._row[cell] + sy)
                r = int(round(rad))
                # A dark rim: a dot stays visible on a cell of its own ghost's hue.
                pg.draw.circle(area, (0, 0, 0), (x, y), r + 1)
                pg.draw.circle(area, colour, (x, y), r)

    def _draw_jail(self, area: Any, caught: Sequence[bool]) -> None:
        """Captured ghosts in the jail squares (ghost ``g`` in square ``g``)."""
        jail = self._jail
        if not len(jail) or not any(caught):
            return
        for g, is_caught in enumerate(caught):
            if not is_caught:
                continue
            x, y = jail[min(g, len(jail) - 1)].tolist()
            px, py = self._px(x, self.board.height - 1 - y)
            c = self.cell
            self._draw_ghost(area, self.pg.Rect(px, py, c, c), self.ghost_colour(g))

    def _draw_paths(self, area: Any, paths: Sequence[Sequence[int]]) -> None:
        pg = self.pg
        width = max(2, self.cell // 7)
        for g, path in enumerate(paths):
            pts = [self.centre(int(i)) for i in path if int(i) >= 0]
            if not pts:
                continue
            colour = self.ghost_colour(g)
            if len(pts) > 1:
                pg.draw.lines(area, colour, False, pts, width)
            pg.draw.circle(area, colour, pts[-1], width + 2)

    def _draw_pacman(self, area: Any, cell: int, facing: int | None,
                     at: tuple[int, int] | None = None, size: float | None = None) -> None:
        pg = self.pg
        cx, cy = at if at is not None else self.centre(cell)
        radius = max(2, int((size or max(self.scale, MIN_PIECE)) * 0.42))
        # Screen angle of the mouth for Stop, North, South, East, West (y grows downwards).
        angle = {1: -90.0, 2: 90.0, 3: 0.0, 4: 180.0}.get(facing or 3, 0.0)
        mouth = 35.0
        steps = 24
        pts: list[tuple[float, float]] = [(cx, cy)]
        for k in range(steps + 1):
            a = math.radians(angle + mouth + (360 - 2 * mouth) * k / steps)
            pts.append((cx + radius * math.cos(a), cy + radius * math.sin(a)))
        pg.draw.polygon(area, pal.PACMAN, pts)
        pg.draw.polygon(area, (90, 70, 0), pts, 1)

    def _draw_ghost(self, area: Any, r: Any, colour: pal.Colour) -> None:
        """A ghost icon filling the rect ``r`` (a cell, a jail square, a legend swatch)."""
        pg = self.pg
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
        pg.draw.polygon(area, colour, pts)
        pg.draw.polygon(area, (0, 0, 0), pts, 1)
        eye = max(1, int(rad * 0.28))
        for ex in (cx - rad * 0.38, cx + rad * 0.38):
            pg.draw.circle(area, (255, 255, 255), (int(ex), int(head)), eye)
            pg.draw.circle(area, (20, 20, 60), (int(ex), int(head)), max(1, eye // 2))

    def _draw_marker(self, area: Any, g: int, centre: tuple[int, int],
                     radius: int | None = None) -> None:
        """Ghost ``g``'s number in a black disc: its most likely cell."""
        label = self.text(str(g + 1), self.ghost_colour(g), small=True)
        if radius is None:
            radius = max(4, self.cell // 3, (label.get_height() // 2 + 1) if label else 0)
        self.pg.draw.circle(area, (0, 0, 0), centre, radius)
        if label is not None:
            area.blit(label, label.get_rect(center=centre))

    def _draw_argmax(self, area: Any, beliefs: np.ndarray) -> None:
        for g in np.flatnonzero(beliefs.sum(axis=1) > 0).tolist():
            self._draw_marker(area, g, self.centre(int(np.argmax(beliefs[g]))))

    def _draw_percentages(self, area: Any, beliefs: np.ndarray) -> None:
        if self.small is None or not beliefs.size or self.scale < 16:
            return
        total = np.minimum(beliefs.sum(axis=0), 1.0) * 100
        for i in self.visible_cells().tolist():
            p = total[i]
            s = "0" if p == 0 else ("<1" if p < 1 else f"{p:.0f}")
            colour = pal.TEXT if p >= 1 else pal.DIM_TEXT
            label = self.text(s, colour, small=True)
            area.blit(label, label.get_rect(center=self.centre(i)))

    # -- the status bar and the legend ------------------------------------------------------

    def _legend_layout(self) -> list[list[tuple[str, str, int]]]:
        """The legend's items (kind, label, width) flowed into rows that fit the view."""
        width = self.board_size[0] - 12
        rows: list[list[tuple[str, str, int]]] = [[("scale", "", self._scale_width())]]
        x = rows[0][0][2] + 16
        for kind in self.legend:
            label = LEGEND_LABELS[kind]
            text = self.text(label, pal.DIM_TEXT, small=True)
            w = self.line + 4 + (text.get_width() if text is not None else 0)
            if x + w > width and rows[-1]:
                rows.append([])
                x = 0
            rows[-1].append((kind, label, w))
            x += w + 16
        return rows

    def _scale_width(self) -> int:
        lo = self.text("strength: 1/1,000", pal.DIM_TEXT, small=True)
        hi = self.text("peak", pal.DIM_TEXT, small=True)
        if lo is None or hi is None:
            return 0
        return lo.get_width() + hi.get_width() + 12 + self._bar_width()

    def _bar_width(self) -> int:
        return int(np.clip(self.board_size[0] * 0.18, 40, 200))

    def _draw_status(self, target: Any, frame: Frame, origin: tuple[int, int],
                     caught: Sequence[bool]) -> None:
        pg = self.pg
        x0, y0 = origin
        width = self.board_size[0]
        target.fill(pal.STATUS_BG, pg.Rect(x0, y0, width, self.status_height))
        if self.font is None:
            return
        pad, line = 6, self.line
        y = y0 + 4

        def put(surf: Any, x: int, yy: int) -> int:
            target.blit(surf, (x, yy))
            return x + surf.get_width()

        put(self.text(frame.title, pal.TEXT), x0 + pad, y)
        if frame.note:
            note = self.text(frame.note, pal.TEXT)
            put(note, x0 + width - pad - note.get_width(), y)
        y += line
        turn = f"turn {frame.turn}    score {frame.score}"
        put(self.text(turn + (f"    {frame.status}" if frame.status else ""), pal.DIM_TEXT),
            x0 + pad, y)
        y += line
        # The latest reading of each ghost, in its colour, behind its swatch (the legend).
        x = x0 + pad
        sw = max(8, line - 8)
        for g in range(self.num_ghosts):
            colour = self.ghost_colour(g)
            reading = frame.readings[g] if g < len(frame.readings) else None
            if g < len(caught) and caught[g]:
                text = "caught"
            elif reading is None:
                text = "-"  # no reading yet (bust mode before its first probe)
            else:
                text = self._format(reading)
            target.fill(colour, pg.Rect(x, y + (line - sw) // 2 - 1, sw, sw))
            x = put(self.text(f" {g + 1}: {text}", colour if reading is not None else pal.DIM_TEXT),
                    x + sw, y) + 14
        y += line
        if self._legend_rows:
            target.blit(self._legend_surface(), (x0, y))

    def _legend_surface(self) -> Any:
        """The legend's rows, drawn once per size (they never change)."""
        if self._legend is None:
            pg, line = self.pg, self.line
            surface = pg.Surface((self.board_size[0], line * len(self._legend_rows)))
            surface.fill(pal.STATUS_BG)
            for k, row in enumerate(self._legend_rows):
                x = 6
                for kind, label, w in row:
                    self._legend_item(surface, kind, label, x, k * line)
                    x += w + 16
            self._legend = surface
        return self._legend

    def _legend_item(self, target: Any, kind: str, label: str, x: int, y: int) -> None:
        """One legend entry: its icon in a line-high square, then its label."""
        pg, line = self.pg, self.line
        if kind == "scale":
            self._draw_scale(target, x, y)
            return
        box = pg.Rect(x, y, line - 2, line - 2)
        centre = box.center
        first = self.ghost_colour(0)
        if kind == "pacman":
            self._draw_pacman(target, 0, 3, at=centre, size=line * 0.9)
        elif kind == "ghost":
            self._draw_ghost(target, box, first)
        elif kind == "marker":
            self._draw_marker(target, 0, centre, radius=box.w // 2)
        elif kind == "outline":
            target.fill(tuple(int(v * 0.6) for v in first), box)
            pg.draw.rect(target, self.ghost_colour(1), box, max(2, line // 8))
        elif kind == "dots":
            for dx, dy, r in ((0.3, 0.35, 0.16), (0.7, 0.6, 0.1), (0.4, 0.75, 0.07)):
                pg.draw.circle(target, first, (int(box.x + dx * box.w), int(box.y + dy * box.h)),
                               max(1, int(r * box.w)))
        elif kind == "probe":
            for k, colour in enumerate(pal.READING_COLOURS.values()):
                pg.draw.circle(target, colour, (box.x + 3 + k * (box.w - 6) // 3, centre[1]),
                               max(2, box.w // 7))
        elif kind == "percent":
            target.fill(tuple(int(v * 0.6) for v in first), box)
            label_pc = self.text("%", pal.TEXT, small=True)
            if label_pc is not None:
                target.blit(label_pc, label_pc.get_rect(center=centre))
        elif kind == "path":
            pg.draw.line(target, first, (box.x, box.bottom - 3), (box.right, box.y + 3),
                         max(2, line // 8))
        elif kind == "jail":
            target.fill(pal.DEAD_FLOOR, box)
            pg.draw.rect(target, pal.WALL_EDGE, box, 1)
            self._draw_ghost(target, box.inflate(-2, -2), first)
        text = self.text(label, pal.DIM_TEXT, small=True)
        if text is not None:
            target.blit(text, (x + line + 4, y + (line - text.get_height()) // 2))

    def _draw_scale(self, target: Any, x: int, y: int) -> None:
        """The strength scale: p / (that ghost's peak) on a log scale, in a neutral grey
        (every ghost's hue follows it), drawn once per size."""
        pg = self.pg
        if self._scale_bar is None:
            lo = self.text("strength: 1/1,000", pal.DIM_TEXT, small=True)
            hi = self.text("peak", pal.DIM_TEXT, small=True)
            bar_w = self._bar_width()
            h = max(6, self.line - 10)
            ramp = pal.intensity(np.logspace(-pal.DECADES, 0, bar_w)[None, :])[0]
            grey = np.asarray(pal.FLOOR) * (1 - ramp[:, None]) + 235 * ramp[:, None]
            strip = np.clip(np.rint(grey), 0, 255).astype(np.uint8)
            bar = pg.surfarray.make_surface(np.repeat(strip[:, None, :], h, axis=1))
            scale = pg.Surface((lo.get_width() + hi.get_width() + bar_w + 12, self.line))
            scale.fill(pal.STATUS_BG)
            scale.blit(lo, (0, (self.line - lo.get_height()) // 2))
            scale.blit(bar, (lo.get_width() + 6, (self.line - h) // 2 - 1))
            scale.blit(hi, (lo.get_width() + bar_w + 12, (self.line - hi.get_height()) // 2))
            self._scale_bar = scale
        target.blit(self._scale_bar, (x, y))

    def _format(self, reading: int | None) -> str:
        if self.sensor is not None:
            return self.sensor.format(reading)
        return "caught" if reading is None else str(reading)


def render_frame(board: Board, frame: Frame, cell: int, sensor: Sensor | None = None,
                 num_ghosts: int | None = None) -> Any:
    """``frame`` drawn on a new off-screen Surface (no display needed)."""
    g = num_ghosts if num_ghosts is not None else int(np.asarray(frame.beliefs).shape[0])
    view = BoardView(board, cell, g, sensor)
    surface = view.pg.Surface(view.size)
    surface.fill(pal.BACKGROUND)
    view.draw(surface, frame)
    return surface
