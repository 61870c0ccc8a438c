"""The pygame board renderer: one frame (board, Pacman, beliefs, readings, status) on a Surface.

- :func:`load_pygame` -- pygame, imported on first use, with a clear error if it is missing
  (the rest of the package imports without it).
- :class:`Frame` -- everything one frame shows. Beliefs are any ``(G, n)`` array (filtered,
  smoothed, a replay's), and ``paths`` overlays one cell path per ghost (a Viterbi path).
- :class:`BoardView` -- draws frames of one board at one cell size. The walls are drawn once
  per board and size (kept in ``board.tables``); the belief layer is a ``width x height``
  numpy image built with ``pygame.surfarray`` and scaled up, so a frame costs about the same on
  any map.
- :func:`render_frame` -- a frame on a new off-screen Surface (snapshots, recordings, tests).

Screen coordinates: cell ``(x, y)`` is drawn at column ``x``, row ``height - 1 - y`` (``y = 0``
at the bottom, as in the map text).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ghostbusters.board import Board
from ghostbusters.display import colours as pal
from ghostbusters.errors import GhostbustersError
from ghostbusters.models.sensors import Sensor

#: Cell sizes (pixels) outside this range are clamped.
MIN_CELL, MAX_CELL = 4, 96
_COLORKEY = (255, 0, 255)


def load_pygame() -> Any:
    """The ``pygame`` module; ``GhostbustersError`` naming the package if it is missing."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError:
        raise GhostbustersError(
            "the pygame display needs the pygame package: pip install pygame "
            "(or use `ghostbusters run --text`)"
        ) from None
    return pygame


@dataclass
class Frame:
    """What one frame shows.

    Attributes
    ----------
    beliefs : (G, n) beliefs to colour the cells with (rows of zeros draw nothing).
    pacman : Pacman's cell, or ``None`` (bust mode has no Pacman).
    readings : the latest reading per ghost (``None`` = captured).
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


def default_cell_size(board: Board, panes: int = 1, zoom: float = 1.0,
                      max_size: tuple[int, int] = (1280, 760)) -> int:
    """A cell size that fits ``panes`` boards side by side in ``max_size``, times ``zoom``."""
    fit = min(max_size[0] / (panes * board.width), max_size[1] / board.height, 40)
    return int(np.clip(round(fit * zoom), MIN_CELL, MAX_CELL))


class BoardView:
    """Draws :class:`Frame` s of one board with square cells of ``cell`` pixels.

    Parameters
    ----------
    board : the board.
    cell : cell size in pixels.
    num_ghosts : ghosts in the status bar and legend.
    sensor : formats the readings (``None``: shown as numbers).
    """

    def __init__(self, board: Board, cell: int, num_ghosts: int,
                 sensor: Sensor | None = None) -> None:
        self.pg = load_pygame()
        self.board = board
        self.cell = int(np.clip(cell, MIN_CELL, MAX_CELL))
        self.num_ghosts = num_ghosts
        self.sensor = sensor
        self.board_size = (board.width * self.cell, board.height * self.cell)
        self.font = self._font(int(np.clip(self.cell * 0.7, 17, 22)))  # legible in compare panes
        self.small = self._font(int(np.clip(self.cell * 0.55, 14, 18)))
        self.line = (self.font.get_linesize() if self.font else 16) + 2
        self.status_height = 4 * self.line + 8
        self.size = (self.board_size[0], self.board_size[1] + self.status_height)
        self._texts: dict[tuple, Any] = {}
        # Screen column/row of every cell, and the belief image's base (floor and dead floor).
        self._col = board.xy[:, 0]
        self._row = board.height - 1 - board.xy[:, 1]
        base = np.empty((board.width, board.height, 3), dtype=np.uint8)
        base[:] = pal.DEAD_FLOOR
        base[self._col, self._row] = pal.FLOOR
        self._base = base
        self._image = base.copy()
        self._small_surface = self.pg.Surface((board.width, board.height))
        self._walls = self._wall_layer()

    # -- geometry ---------------------------------------------------------------------------

    def cell_rect(self, i: int, origin: tuple[int, int] = (0, 0)) -> Any:
        """The pygame ``Rect`` of cell ``i``."""
        c = self.cell
        return self.pg.Rect(origin[0] + int(self._col[i]) * c, origin[1] + int(self._row[i]) * c,
                            c, c)

    def centre(self, i: int, origin: tuple[int, int] = (0, 0)) -> tuple[int, int]:
        c = self.cell
        return (origin[0] + int(self._col[i]) * c + c // 2,
                origin[1] + int(self._row[i]) * c + c // 2)

    def cell_at(self, pos: tuple[int, int], origin: tuple[int, int] = (0, 0)) -> int:
        """The cell under pixel ``pos``, or -1 (a wall, off the board, the status bar)."""
        col = (pos[0] - origin[0]) // self.cell
        row = (pos[1] - origin[1]) // self.cell
        if not (0 <= col < self.board.width and 0 <= row < self.board.height):
            return -1
        return int(self.board.index_grid[col, self.board.height - 1 - row])

    # -- pre-rendered layers ----------------------------------------------------------------

    def _font(self, size: int) -> Any:
        pg = self.pg
        try:
            if not pg.font.get_init():
                pg.font.init()
            return pg.font.Font(None, size)
        except Exception:  # no font support: the frame is drawn without text
            return None

    def _wall_layer(self) -> Any:
        """Walls, grid lines and dead floor over a colour key, once per board and cell size."""
        return self.board.tables.get(("display", "walls", self.cell), self._draw_wall_layer)

    def _draw_wall_layer(self) -> Any:
        pg, board, c = self.pg, self.board, self.cell
        layer = pg.Surface(self.board_size)
        layer.fill(_COLORKEY)
        layer.set_colorkey(_COLORKEY)
        if c >= 10:  # grid lines only where they stay readable
            for i in range(board.n):
                r = self.cell_rect(i)
                pg.draw.rect(layer, pal.GRID, r, 1)
        walls = board.walls
        w, h = board.width, board.height
        edge = max(1, c // 8)
        for x, y in np.argwhere(walls).tolist():
            row = h - 1 - y
            rect = pg.Rect(x * c, row * c, c, c)
            layer.fill(pal.WALL, rect)

            def open_at(dx: int, dy: int, x: int = x, y: int = y) -> bool:
                nx, ny = x + dx, y + dy
                return 0 <= nx < w and 0 <= ny < h and not walls[nx, ny]

            # A bright rim on the sides that face open floor: the maze reads as shapes.
            if open_at(0, 1):
                layer.fill(pal.WALL_EDGE, pg.Rect(rect.x, rect.y, c, edge))
            if open_at(0, -1):
                layer.fill(pal.WALL_EDGE, pg.Rect(rect.x, rect.bottom - edge, c, edge))
            if open_at(-1, 0):
                layer.fill(pal.WALL_EDGE, pg.Rect(rect.x, rect.y, edge, c))
            if open_at(1, 0):
                layer.fill(pal.WALL_EDGE, pg.Rect(rect.right - edge, rect.y, edge, c))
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

    def draw(self, target: Any, frame: Frame, origin: tuple[int, int] = (0, 0)) -> None:
        """Draw ``frame`` onto ``target`` with the board's top-left corner at ``origin``."""
        pg = self.pg
        beliefs = np.asarray(frame.beliefs)
        image = self._image
        if frame.show_beliefs and beliefs.size:
            image[self._col, self._row] = pal.blend(beliefs)
        else:
            image[:] = self._base
        pg.surfarray.blit_array(self._small_surface, image)
        area = target.subsurface(pg.Rect(origin, self.board_size))
        pg.transform.scale(self._small_surface, self.board_size, area)
        area.blit(self._walls, (0, 0))
        if frame.paths:
            self._draw_paths(area, frame.paths)
        for cell, colour in frame.marks.items():
            r = self.cell_rect(cell)
            pg.draw.circle(area, colour, (r.x + self.cell // 4 + 1, r.y + self.cell // 4 + 1),
                           max(2, self.cell // 6))
        if frame.numbers == "all":
            self._draw_percentages(area, beliefs)
        if frame.ghosts is not None:
            for g, cell in enumerate(np.asarray(frame.ghosts).tolist()):
                if cell >= 0:
                    self._draw_ghost(area, int(cell), pal.ghost_colour(g))
        if frame.pacman is not None:
            self._draw_pacman(area, frame.pacman, frame.facing)
        if frame.numbers == "argmax":
            self._draw_argmax(area, beliefs)
        self._draw_status(target, frame, (origin[0], origin[1] + self.board_size[1]))

    def _draw_paths(self, area: Any, paths: Sequence[Sequence[int]]) -> None:
        pg = self.pg
        width = max(2, self.cell // 7)
        for g, path in enumerate(paths):
            pts = [self.centre(int(i)) for i in path if int(i) >= 0]
            if not pts:
                continue
            colour = pal.ghost_colour(g)
            if len(pts) > 1:
                pg.draw.lines(area, colour, False, pts, width)
            pg.draw.circle(area, colour, pts[-1], width + 2)

    def _draw_pacman(self, area: Any, cell: int, facing: int | None) -> None:
        pg = self.pg
        cx, cy = self.centre(cell)
        radius = max(2, int(self.cell * 0.42))
        # Screen angle of the mouth for Stop, North, South, East, West (y grows downwards).
        angle = {1: -90.0, 2: 90.0, 3: 0.0, 4: 180.0}.get(facing or 3, 0.0)
        mouth = 35.0
        steps = 24
        pts = [(cx, cy)]
        for k in range(steps + 1):
            a = math.radians(angle + mouth + (360 - 2 * mouth) * k / steps)
            pts.append((cx + radius * math.cos(a), cy + radius * math.sin(a)))
        pg.draw.polygon(area, pal.PACMAN, pts)
        pg.draw.polygon(area, (90, 70, 0), pts, 1)

    def _draw_ghost(self, area: Any, cell: int, colour: pal.Colour) -> None:
        pg = self.pg
        r = self.cell_rect(cell)
        pad = max(1, self.cell // 8)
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

    def _draw_argmax(self, area: Any, beliefs: np.ndarray) -> None:
        pg = self.pg
        for g in np.flatnonzero(beliefs.sum(axis=1) > 0).tolist():
            cell = int(np.argmax(beliefs[g]))
            label = self.text(str(g + 1), pal.ghost_colour(g), small=True)
            cx, cy = self.centre(cell)
            pg.draw.circle(area, (0, 0, 0), (cx, cy), max(4, self.cell // 3))
            if label is not None:
                area.blit(label, label.get_rect(center=(cx, cy)))

    def _draw_percentages(self, area: Any, beliefs: np.ndarray) -> None:
        if self.small is None or not beliefs.size:
            return
        total = np.minimum(beliefs.sum(axis=0), 1.0) * 100
        for i in range(self.board.n):
            p = total[i]
            s = "0" if p == 0 else ("<1" if p < 1 else f"{p:.0f}")
            colour = pal.TEXT if p >= 1 else pal.DIM_TEXT
            label = self.text(s, colour, small=True)
            area.blit(label, label.get_rect(center=self.centre(i)))

    def _draw_status(self, target: Any, frame: Frame, origin: tuple[int, int]) -> None:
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
        put(self.text(f"turn {frame.turn}    score {frame.score}", pal.DIM_TEXT), x0 + pad, y)
        y += line
        # The latest reading of each ghost, in its colour, behind its swatch (the legend).
        x = x0 + pad
        sw = max(8, line - 8)
        for g in range(self.num_ghosts):
            colour = pal.ghost_colour(g)
            reading = frame.readings[g] if g < len(frame.readings) else None
            text = self._format(reading) if g < len(frame.readings) else "-"
            target.fill(colour, pg.Rect(x, y + (line - sw) // 2 - 1, sw, sw))
            x = put(self.text(f" {g + 1}: {text}", colour if reading is not None else pal.DIM_TEXT),
                    x + sw, y) + 14
        y += line
        self._draw_scale(target, x0 + pad, y, width - 2 * pad)

    def _draw_scale(self, target: Any, x: int, y: int, width: int) -> None:
        """The legend of the colour scale (strength against p / peak, log scale), drawn once."""
        pg = self.pg
        if getattr(self, "_scale", None) is None or self._scale_width != width:
            lo = self.text(f"belief: 1/{10 ** int(pal.DECADES):,} of peak", pal.DIM_TEXT, small=True)
            hi = self.text("peak", pal.DIM_TEXT, small=True)
            bar_w = max(20, min(160, width - lo.get_width() - hi.get_width() - 16))
            h = max(6, self.line - 10)
            strip = pal.blend(np.logspace(-pal.DECADES, 0, bar_w)[None, :])  # ghost 1's hue
            bar = pg.surfarray.make_surface(np.repeat(strip[:, None, :], h, axis=1))
            scale = pg.Surface((lo.get_width() + hi.get_width() + bar_w + 12, self.line))
            scale.fill(pal.STATUS_BG)
            scale.blit(lo, (0, 0))
            scale.blit(bar, (lo.get_width() + 6, (self.line - h) // 2 - 1))
            scale.blit(hi, (lo.get_width() + bar_w + 12, 0))
            self._scale, self._scale_width = scale, width
        target.blit(self._scale, (x, y))

    def _format(self, reading: int | None) -> str:
        if self.sensor is not None:
            return self.sensor.format(reading)
        return "captured" if reading is None else str(reading)


def render_frame(board: Board, frame: Frame, cell: int, sensor: Sensor | None = None,
                 num_ghosts: int | None = None) -> Any:
    """``frame`` drawn on a new off-screen Surface (no display needed)."""
    g = num_ghosts if num_ghosts is not None else int(np.asarray(frame.beliefs).shape[0])
    view = BoardView(board, cell, g, sensor)
    surface = view.pg.Surface(view.size)
    surface.fill(pal.BACKGROUND)
    view.draw(surface, frame)
    return surface
