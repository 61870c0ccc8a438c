"""How a view writes and colours: the ghosts' hues and the fonts, sized by the camera.

- :class:`Style` -- ``ghost_colour(g)`` from the palette
  (:data:`~ghostbusters.display.colours.PALETTES`), the ``belief_scale``
  (:data:`~ghostbusters.display.colours.SCALES`), ``font``/``small`` and the ``line``
  height, which follow the cell size (``--zoom``, the window size) and never go below legible
  in compare panes, and :meth:`Style.text`: rendered text, kept, so a status bar re-renders
  only what changed. Every layer and the status bar of a view share one.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ghostbusters.display import colours as pal
from ghostbusters.display.camera import MIN_CELL, Camera
from ghostbusters.display.pygame_import import load_pygame


class Style:
    """The hues of ``palette``, beliefs on ``belief_scale``, and fonts sized by :meth:`fit`
    (call it when the camera scales)."""

    def __init__(self, palette: str = "default", belief_scale: str = pal.DEFAULT_SCALE) -> None:
        self.pg = load_pygame()
        self.palette = palette
        self.hues = pal.hues_of(palette)
        self.belief_scale = pal.scale_of(belief_scale)
        self.texts: dict[tuple, Any] = {}
        self.font: Any = None
        self.small: Any = None
        self.line = 18

    def ghost_colour(self, g: int) -> pal.Colour:
        return self.hues[g % len(self.hues)]

    def fit(self, camera: Camera) -> None:
        """Fonts that follow the cells; on a huge board (seen in part, or under a pixel a
        cell) sized by the view instead."""
        size = int(np.clip(camera.scale * 0.62, 17, 46))
        if not camera.whole or camera.scale < MIN_CELL:
            size = int(np.clip(camera.board_size[0] / 45, 17, 30))
        self.font = self._font(size)
        self.small = self._font(max(14, int(size * 0.8)))
        self.line = (self.font.get_linesize() if self.font else 16) + 2

    def _font(self, size: int) -> Any:
        pg = self.pg
        try:
            if not pg.font.get_init():
                pg.font.init()
            return pg.font.Font(None, size)
        except Exception:  # no font support: the frame is drawn without text
            return None

    def text(self, s: str, colour: pal.Colour, small: bool = False) -> Any:
        """A rendered text surface, kept (``None`` without font support)."""
        font = self.small if small else self.font
        if font is None:
            return None
        key = (s, colour, small)
        surf = self.texts.get(key)
        if surf is None:
            if len(self.texts) > 2048:
                self.texts.clear()
            surf = font.render(s, True, colour)
            self.texts[key] = surf
        return surf
