"""The camera: which part of a board a view shows, and where each cell lands in pixels.

- :class:`Camera` -- pixels per cell (``scale``; below 1 on a huge board seen whole), the cell
  column/row at the view's top left (``offset``), the view's pixel size (``board_size``, at
  most ``viewport``) and whether it shows the whole board (``whole``); :meth:`Camera.pan`,
  :meth:`Camera.zoom_by`, :meth:`Camera.centre_on`, :meth:`Camera.zoom_level`; cell <-> pixel
  (:meth:`~Camera.cell_rect`, :meth:`~Camera.centre`, :meth:`~Camera.cell_at`,
  :meth:`~Camera.piece_rect`) and the visible window
  (:meth:`~Camera.visible`, :meth:`~Camera.visible_cells`).
- :func:`default_cell_size`, :func:`fit_scale` -- the cell size that fits panes on a screen.

Screen coordinates: cell ``(x, y)`` is drawn at column ``x``, row ``height - 1 - y`` (``y = 0``
at the bottom, as in the map text), shifted by the camera.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ghostbusters.board import Board
from ghostbusters.display.pygame_import import load_pygame

#: Cell sizes (pixels) outside this range are clamped; a large board may go below ``MIN_CELL``
#: to fit (down to ``MIN_SCALE``) but then draws no pieces' detail.
MIN_CELL, MAX_CELL = 4, 96
MIN_SCALE = 0.05
#: Pieces (Pacman, ghosts) are drawn at least this many pixels wide.
MIN_PIECE = 14
#: The largest view a camera opens (pixels), unless ``viewport`` says.
DEFAULT_VIEWPORT = (1280, 760)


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


class Camera:
    """A view of ``board`` at ``cell`` pixels a cell, at most ``viewport`` pixels (``None``:
    always the whole board)."""

    def __init__(self, board: Board, cell: float, viewport: tuple[int, int] | None = None) -> None:
        self.pg = load_pygame()
        self.board = board
        self.viewport = viewport
        # Screen column/row of every cell.
        self.col = board.xy[:, 0]
        self.row = (board.height - 1 - board.xy[:, 1]).astype(np.int32)
        self.offset = (0.0, 0.0)  # the cell column/row at the view's top left
        self.set_scale(cell)

    def set_scale(self, cell: float) -> None:
        """Pixels per cell, and the view size that follows (the offset is kept)."""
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

    def pan(self, dx: float, dy: float) -> None:
        """Move by ``dx``, ``dy`` pixels (clamped to the board)."""
        self.offset = (self.offset[0] + dx / self.scale, self.offset[1] + dy / self.scale)
        self.clamp()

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
        self.set_scale(max(self.scale * factor, least))
        self.viewport = viewport
        self.offset = (cx - ax / self.scale, cy - ay / self.scale)
        self.clamp()

    def centre_on(self, i: int) -> None:
        """Move the view so that cell ``i`` is in its middle (clamped to the board)."""
        w, h = self.board_size
        self.offset = (self.col[i] + 0.5 - w / self.scale / 2, self.row[i] + 0.5 - h / self.scale / 2)
        self.clamp()

    def zoom_level(self) -> tuple[float, float]:
        """How far in the view is: its scale over the scale at which the whole board fills it,
        and the fraction of the board's squares it shows."""
        w, h = self.board_size
        fill = min(w / self.board.width, h / self.board.height)
        shown = (min(self.board.width, w / self.scale) * min(self.board.height, h / self.scale)
                 / (self.board.width * self.board.height))
        return self.scale / fill, shown

    def clamp(self) -> None:
        w, h = self.board_size
        mx = max(0.0, self.board.width - w / self.scale)
        my = max(0.0, self.board.height - h / self.scale)
        self.offset = (float(np.clip(self.offset[0], 0, mx)), float(np.clip(self.offset[1], 0, my)))

    # -- cell <-> pixel ---------------------------------------------------------------------

    def px(self, col: float, row: float) -> tuple[int, int]:
        """The pixel of screen column/row ``col``, ``row`` (fractions inside a cell)."""
        return (int(round((col - self.offset[0]) * self.scale)),
                int(round((row - self.offset[1]) * self.scale)))

    def cell_rect(self, i: int, origin: tuple[int, int] = (0, 0)) -> Any:
        """The pygame ``Rect`` of cell ``i``."""
        x, y = self.px(self.col[i], self.row[i])
        x2, y2 = self.px(self.col[i] + 1, self.row[i] + 1)
        return self.pg.Rect(origin[0] + x, origin[1] + y, max(1, x2 - x), max(1, y2 - y))

    def cell_rects(self, cells: np.ndarray) -> np.ndarray:
        """(k, 4) ``x, y, w, h`` of many cells at once (what :meth:`cell_rect` gives one)."""
        cells = np.asarray(cells, dtype=np.int64)
        x = np.rint((self.col[cells] - self.offset[0]) * self.scale).astype(np.int64)
        y = np.rint((self.row[cells] - self.offset[1]) * self.scale).astype(np.int64)
        x2 = np.rint((self.col[cells] + 1 - self.offset[0]) * self.scale).astype(np.int64)
        y2 = np.rint((self.row[cells] + 1 - self.offset[1]) * self.scale).astype(np.int64)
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
        x, y = self.px(self.col[i] + 0.5, self.row[i] + 0.5)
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

    # -- the visible window -----------------------------------------------------------------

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

    def visible_mask(self) -> np.ndarray | None:
        """(n,) True on the cells under the camera; ``None`` when the board is seen whole."""
        if self.whole:
            return None
        mask = np.zeros(self.board.n, dtype=bool)
        mask[self.visible_cells()] = True
        return mask
