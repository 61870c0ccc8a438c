"""One board view: a camera, a stack of layers that draw themselves, and a status bar.

- :class:`BoardView` -- draws :class:`~ghostbusters.display.frame.Frame` s of one board at one
  cell size: the :class:`~ghostbusters.display.camera.Camera` says which cells a view no
  larger than ``viewport`` pixels shows (:meth:`BoardView.pan`, :meth:`BoardView.zoom_by`;
  only that part is computed and drawn), each layer of
  :data:`~ghostbusters.display.layers.STACK` draws its part
  (:mod:`ghostbusters.display.layers`), and the
  :class:`~ghostbusters.display.status_bar.StatusBar` the text and the legend, whose entries
  come from the layers named in ``legend``. Text scales with the cell size
  (:class:`~ghostbusters.display.style.Style`).
- :func:`render_frame` -- a frame on a new off-screen Surface, for old callers: it draws
  through the one renderer, :mod:`ghostbusters.display.render`.

Also importable from here, where they used to live: :class:`Frame`, :func:`load_pygame`,
:func:`default_cell_size`, :func:`fit_scale`, :func:`jail_squares` and the size constants.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ghostbusters.board import Board
from ghostbusters.display import colours as pal
from ghostbusters.display.camera import (
    DEFAULT_VIEWPORT,
    MAX_CELL,
    MIN_CELL,
    MIN_PIECE,
    MIN_SCALE,
    Camera,
    default_cell_size,
    fit_scale,
)
from ghostbusters.display.frame import Frame
from ghostbusters.display.layers import HUNT_LEGEND, STACK, Layer, WallLayer, jail_squares
from ghostbusters.display.layers.beliefs import BLEND_BLOCK, DETAIL_CELL, MAX_OUTLINES, OUTLINE_CELL
from ghostbusters.display.pygame_import import load_pygame
from ghostbusters.display.status_bar import StatusBar
from ghostbusters.display.style import Style
from ghostbusters.models.sensors import Sensor

__all__ = ["BLEND_BLOCK", "DEFAULT_VIEWPORT", "DETAIL_CELL", "MAX_CELL", "MAX_OUTLINES",
           "MIN_CELL", "MIN_PIECE", "MIN_SCALE", "OUTLINE_CELL", "BoardView", "Frame",
           "default_cell_size", "fit_scale", "jail_squares", "load_pygame", "render_frame"]


class BoardView:
    """Draws frames of one board with square cells of ``cell`` pixels.

    Parameters
    ----------
    board : the board.
    cell : pixels per cell (a float below :data:`MIN_CELL` for a huge board seen whole).
    num_ghosts : ghosts in the status bar and legend.
    sensor : formats the readings (``None``: shown as numbers).
    palette : the ghost hues (:data:`~ghostbusters.display.colours.PALETTES`).
    belief_scale : how beliefs become brightness (:data:`~ghostbusters.display.colours.SCALES`;
        :meth:`set_belief_scale` changes it).
    viewport : the largest board area in pixels; a board larger than that at ``cell`` is seen
        through the camera (``None``: always the whole board).
    legend : the layer classes whose entries the legend shows, in order (each view's
        ``LEGEND``; default a hunt's), or ``()`` for none. A class not in the stack joins it.
    """

    def __init__(self, board: Board, cell: float, num_ghosts: int,
                 sensor: Sensor | None = None, palette: str = "default",
                 viewport: tuple[int, int] | None = None,
                 legend: Sequence[type[Layer]] = HUNT_LEGEND,
                 belief_scale: str = pal.DEFAULT_SCALE) -> None:
        self.pg = load_pygame()
        self.board = board
        self.num_ghosts = num_ghosts
        self.palette = palette
        self.style = Style(palette, belief_scale)
        self.hues = self.style.hues
        kinds = sorted(dict.fromkeys((*STACK, *legend)), key=lambda cls: cls.depth)
        self.layers: list[Layer] = [cls(board, self.style, num_ghosts) for cls in kinds]
        by_kind = {type(layer): layer for layer in self.layers}
        entries = [e for cls in legend for e in by_kind[cls].legend()]
        self.status = StatusBar(self.style, num_ghosts, sensor, entries)
        self.camera = Camera(board, cell, viewport)
        self._fit()

    def _fit(self) -> None:
        """The fonts, layers and status bar that follow from the camera's cell size."""
        self.style.fit(self.camera)
        self.status.fit(self.camera)
        for layer in self.layers:
            layer.fit(self.camera)

    def set_belief_scale(self, scale: str) -> None:
        """Draw beliefs on ``scale`` from the next frame (the legend's scale follows)."""
        self.style.belief_scale = pal.scale_of(scale)
        self._fit()

    @property
    def belief_scale(self) -> str:
        return self.style.belief_scale

    # -- the camera -------------------------------------------------------------------------

    def pan(self, dx: float, dy: float) -> None:
        """Move the camera by ``dx``, ``dy`` pixels (clamped to the board)."""
        self.camera.pan(dx, dy)

    def zoom_by(self, factor: float, at: tuple[int, int] | None = None) -> None:
        """Scale the cells by ``factor`` keeping the cell under pixel ``at`` (default: the
        middle) where it is; the view keeps its pixel size."""
        self.camera.zoom_by(factor, at)
        self._fit()

    @property
    def scale(self) -> float:
        return self.camera.scale

    @property
    def cell(self) -> int:
        return self.camera.cell

    @property
    def offset(self) -> tuple[float, float]:
        return self.camera.offset

    @offset.setter
    def offset(self, value: tuple[float, float]) -> None:
        self.camera.offset = value

    @property
    def viewport(self) -> tuple[int, int] | None:
        return self.camera.viewport

    @property
    def board_size(self) -> tuple[int, int]:
        return self.camera.board_size

    @property
    def whole(self) -> bool:
        return self.camera.whole

    @property
    def size(self) -> tuple[int, int]:
        """The view's pixels: the board area over the status bar."""
        return (self.camera.board_size[0], self.camera.board_size[1] + self.status.height)

    def cell_rect(self, i: int, origin: tuple[int, int] = (0, 0)) -> Any:
        return self.camera.cell_rect(i, origin)

    def cell_rects(self, cells: np.ndarray) -> np.ndarray:
        return self.camera.cell_rects(cells)

    def piece_rect(self, i: int) -> Any:
        return self.camera.piece_rect(i)

    def centre(self, i: int, origin: tuple[int, int] = (0, 0)) -> tuple[int, int]:
        return self.camera.centre(i, origin)

    def cell_at(self, pos: tuple[int, int], origin: tuple[int, int] = (0, 0)) -> int:
        return self.camera.cell_at(pos, origin)

    def visible(self) -> tuple[int, int, int, int]:
        return self.camera.visible()

    def visible_cells(self) -> np.ndarray:
        return self.camera.visible_cells()

    # The camera's per-cell screen columns/rows and pixel map, under their old names.
    @property
    def _col(self) -> np.ndarray:
        return self.camera.col

    @property
    def _row(self) -> np.ndarray:
        return self.camera.row

    def _px(self, col: float, row: float) -> tuple[int, int]:
        return self.camera.px(col, row)

    # -- style and status -------------------------------------------------------------------

    def ghost_colour(self, g: int) -> pal.Colour:
        return self.style.ghost_colour(g)

    def text(self, s: str, colour: pal.Colour, small: bool = False) -> Any:
        return self.style.text(s, colour, small)

    @property
    def font(self) -> Any:
        return self.style.font

    @property
    def small(self) -> Any:
        return self.style.small

    @property
    def line(self) -> int:
        return self.style.line

    @property
    def _texts(self) -> dict[tuple, Any]:
        return self.style.texts

    @property
    def status_height(self) -> int:
        return self.status.height

    @property
    def sensor(self) -> Sensor | None:
        return self.status.sensor

    @sensor.setter
    def sensor(self, sensor: Sensor | None) -> None:
        self.status.sensor = sensor

    @property
    def _walls(self) -> Any:
        """The wall rims and grid lines over the beliefs (``None``: not at this size)."""
        walls = [layer for layer in self.layers if isinstance(layer, WallLayer)]
        return walls[0].surface if walls else None

    # -- drawing ----------------------------------------------------------------------------

    def draw(self, target: Any, frame: Frame, origin: tuple[int, int] = (0, 0)) -> None:
        """Draw ``frame`` onto ``target`` with the board's top-left corner at ``origin``."""
        area = target.subsurface(self.pg.Rect(origin, self.camera.board_size))
        for layer in self.layers:
            layer.draw(area, self.camera, frame)
        self.status.draw(target, frame, (origin[0], origin[1] + self.camera.board_size[1]))


def render_frame(board: Board, frame: Frame, cell: int, sensor: Sensor | None = None,
                 num_ghosts: int | None = None) -> Any:
    """``frame`` drawn on a new off-screen Surface (no display needed), by the one renderer."""
    from ghostbusters.display.render import FrameSpec, render_surface

    return render_surface(FrameSpec(board, frame, sensor=sensor, num_ghosts=num_ghosts, cell=cell))
