"""The one frame renderer: board frames as numpy RGB images, with no window needed.

Every view (play, compare, bust, replay, stationary), every ``--record`` and ``snapshot``, and
an environment's ``rgb_array`` draw through this module.

API
---
- :class:`FrameSpec` -- what to draw: the ``board``, one :class:`~ghostbusters.display.frame.Frame`
  per pane (``frames``; a single Frame is one pane), and how: ``sensor`` (formats readings;
  ``None`` shows numbers), ``num_ghosts`` (default: the beliefs' rows), ``cell`` (pixels per
  cell; ``None`` fits the board to about 1280 x 760 times ``zoom``), ``palette``
  (:data:`~ghostbusters.display.colours.PALETTES`: ``"default"``, the colour-blind-safe
  Okabe-Ito hues, or ``"bright"``), ``belief_scale``
  (:data:`~ghostbusters.display.colours.SCALES`: ``"linear"``, the default, or ``"log"``).
- :func:`render_frame` ``(spec) -> np.ndarray`` of shape ``(H, W, 3)``, dtype ``uint8``. It
  needs pygame but no display: it draws on an off-screen Surface (set
  ``SDL_VIDEODRIVER=dummy`` where there is no display at all). Renderers are kept for the
  last few board/size/palette combinations, so calling it every step of an environment costs
  a frame's drawing only.
- :class:`Renderer` -- the same, held by a window: ``draw(target, frames)`` onto a pygame
  Surface (the window's), ``render(frames)`` to an array; ``views`` are its
  :class:`~ghostbusters.display.board_view.BoardView` s, ``size`` the whole image.
- :func:`render_surface` ``(spec)`` -- the same drawing on a new pygame Surface (what a caller
  that blits or saves a Surface takes).
- :func:`surface_rgb` -- a pygame Surface as an ``(H, W, 3)`` uint8 array (what ``--record``
  keeps of a window's screen, overlays included).

Example (a gym ``render()``)::

    spec = FrameSpec(board, Frame(beliefs=b, pacman=p, readings=r, turn=t, score=s))
    rgb = render_frame(spec)            # (H, W, 3) uint8
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ghostbusters.board import Board
from ghostbusters.display import colours as pal
from ghostbusters.display.board_view import BoardView
from ghostbusters.display.camera import default_cell_size
from ghostbusters.display.frame import Frame
from ghostbusters.display.pygame_import import load_pygame
from ghostbusters.models.sensors import Sensor

#: Pixels between panes side by side.
PANE_GAP = 8
_KEPT = 4


@dataclass
class FrameSpec:
    """What :func:`render_frame` draws (see the module docstring)."""

    board: Board
    frames: Frame | Sequence[Frame]
    sensor: Sensor | None = None
    num_ghosts: int | None = None
    cell: int | None = None
    zoom: float = 1.0
    palette: str = "default"
    belief_scale: str = pal.DEFAULT_SCALE

    @property
    def pane_frames(self) -> list[Frame]:
        return [self.frames] if isinstance(self.frames, Frame) else list(self.frames)


class Renderer:
    """``panes`` views of one board side by side, :data:`PANE_GAP` apart."""

    def __init__(self, board: Board, cell: float, num_ghosts: int, sensor: Sensor | None = None,
                 panes: int = 1, palette: str = "default", **view_options: Any) -> None:
        self.pg = load_pygame()
        self.board = board
        self.views = [BoardView(board, cell, num_ghosts, sensor, palette=palette, **view_options)
                      for _ in range(panes)]
        w, h = self.views[0].size
        self.size = (panes * w + (panes - 1) * PANE_GAP, h)
        #: Where the panes' top left lands on the last target (a window larger than the panes
        #: has them centred in it).
        self.shift = (0, 0)
        self._surface: Any = None

    @property
    def cell(self) -> int:
        return self.views[0].cell

    def origins(self) -> list[tuple[int, int]]:
        """Each pane's top left on the target (as last drawn)."""
        w = self.views[0].size[0]
        sx, sy = self.shift
        return [(sx + k * (w + PANE_GAP), sy) for k in range(len(self.views))]

    def draw(self, target: Any, frames: Sequence[Frame]) -> None:
        """Fill ``target`` and draw one frame per pane, centred in it (panes that do not fit
        are left out)."""
        target.fill(pal.BACKGROUND)
        tw, th = target.get_size()
        self.shift = (max(0, (tw - self.size[0]) // 2), max(0, (th - self.size[1]) // 2))
        for view, frame, (x, y) in zip(self.views, frames, self.origins()):
            if x + view.size[0] <= tw and y + view.size[1] <= th:
                view.draw(target, frame, (x, y))

    def render(self, frames: Sequence[Frame]) -> np.ndarray:
        return surface_rgb(self.surface(frames))

    def surface(self, frames: Sequence[Frame]) -> Any:
        """``frames`` drawn on the renderer's own off-screen Surface (redrawn by the next call)."""
        if self._surface is None:
            self._surface = self.pg.Surface(self.size)
        self.draw(self._surface, frames)
        return self._surface


def surface_rgb(surface: Any) -> np.ndarray:
    """``surface`` as a new ``(H, W, 3)`` uint8 array."""
    pg = load_pygame()
    # The surface's own row-major RGB bytes: one copy, no transposition of a (W, H) array.
    w, h = surface.get_size()
    return np.frombuffer(bytearray(pg.image.tobytes(surface, "RGB")), dtype=np.uint8).reshape(h, w, 3)


_renderers: OrderedDict[tuple, Renderer] = OrderedDict()


def renderer_for(spec: FrameSpec) -> Renderer:
    """A kept :class:`Renderer` for ``spec``'s board, panes, size, ghosts, sensor, palette and
    belief scale."""
    frames = spec.pane_frames
    g = spec.num_ghosts if spec.num_ghosts is not None else \
        int(np.asarray(frames[0].beliefs).shape[0])
    cell = spec.cell if spec.cell is not None else \
        default_cell_size(spec.board, len(frames), spec.zoom)
    sensor_key = spec.sensor.spec() if spec.sensor is not None else None
    key = (id(spec.board), len(frames), cell, g, sensor_key, spec.palette, spec.belief_scale)
    r = _renderers.get(key)
    if r is None or r.board is not spec.board:
        r = Renderer(spec.board, cell, g, spec.sensor, len(frames), spec.palette,
                     belief_scale=spec.belief_scale)
        _renderers[key] = r
        while len(_renderers) > _KEPT:
            _renderers.popitem(last=False)
    _renderers.move_to_end(key)
    return r


def render_frame(spec: FrameSpec) -> np.ndarray:
    """The frame(s) of ``spec`` as an ``(H, W, 3)`` uint8 RGB image (no window needed)."""
    return renderer_for(spec).render(spec.pane_frames)


def render_surface(spec: FrameSpec) -> Any:
    """The frame(s) of ``spec`` on a new pygame Surface (no window needed)."""
    return renderer_for(spec).surface(spec.pane_frames).copy()
