"""A view's status bar, under its board: title and note, turn and score (and the live
settings), each ghost's reading behind its swatch, and the legend.

- :class:`StatusBar` -- ``fit(camera)`` flows the legend's entries (from the view's layers,
  :meth:`~ghostbusters.display.layers.base.Layer.legend`) into rows that fit the view and
  sets ``height``; ``draw(target, frame, origin)`` draws it. The legend's rows are drawn once
  per size (they never change).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ghostbusters.display import colours as pal
from ghostbusters.display.camera import Camera
from ghostbusters.display.frame import Frame, Message
from ghostbusters.display.layers.base import LegendEntry
from ghostbusters.display.style import Style
from ghostbusters.models.sensors import Sensor

#: Pixels between legend entries in a row.
ENTRY_GAP = 16


class StatusBar:
    """The status bar of a view with ``num_ghosts`` ghosts whose readings ``sensor`` formats
    (``None``: numbers), explaining ``entries``."""

    def __init__(self, style: Style, num_ghosts: int, sensor: Sensor | None,
                 entries: Sequence[LegendEntry]) -> None:
        self.pg = style.pg
        self.style = style
        self.num_ghosts = num_ghosts
        self.sensor = sensor
        self.entries = tuple(entries)
        self.rows: list[list[tuple[LegendEntry, int]]] = []
        self.height = 0
        self.width = 0
        self._camera: Camera | None = None
        self._legend: Any = None

    def fit(self, camera: Camera) -> None:
        """Flow the legend into rows as wide as the view; the bar's height follows."""
        self._camera = camera
        self.width = camera.board_size[0]
        self.rows = self._layout(camera) if self.entries else []
        self.height = (3 + len(self.rows)) * self.style.line + 8
        self._legend = None

    def _layout(self, camera: Camera) -> list[list[tuple[LegendEntry, int]]]:
        width = self.width - 12
        rows: list[list[tuple[LegendEntry, int]]] = [[]]
        x = 0
        for entry in self.entries:
            w = entry.width(self.style, camera)
            if x + w > width and rows[-1]:
                rows.append([])
                x = 0
            rows[-1].append((entry, w))
            x += w + ENTRY_GAP
        return rows

    def format(self, reading: int | None) -> str:
        if self.sensor is not None:
            return self.sensor.format(reading)
        return "caught" if reading is None else str(reading)

    def draw(self, target: Any, frame: Frame, origin: tuple[int, int]) -> None:
        pg, style = self.pg, self.style
        x0, y0 = origin
        width = self.width
        target.fill(pal.STATUS_BG, pg.Rect(x0, y0, width, self.height))
        if style.font is None:
            return
        pad, line = 6, style.line
        y = y0 + 4

        def put(surf: Any, x: int, yy: int) -> int:
            target.blit(surf, (x, yy))
            return x + surf.get_width()

        put(style.text(frame.title, pal.TEXT), x0 + pad, y)
        if frame.note:
            note = style.text(frame.note, pal.TEXT)
            put(note, x0 + width - pad - note.get_width(), y)
        y += line
        message = frame.overlay(Message)
        if message is not None:
            for k, text in enumerate(message.lines[:2]):
                surf = style.text(text, pal.DIM_TEXT, small=True)
                if surf is not None:
                    target.blit(surf, (x0 + pad, y + k * line + 2))
            y += 2 * line
        else:
            y = self._turn_and_readings(target, frame, x0, y)
        if self.rows:
            target.blit(self._legend_surface(), (x0, y))

    def _turn_and_readings(self, target: Any, frame: Frame, x0: int, y: int) -> int:
        """The turn/score line and the readings line from ``y``; the ``y`` after them."""
        pg, style = self.pg, self.style
        pad, line = 6, style.line

        def put(surf: Any, x: int, yy: int) -> int:
            target.blit(surf, (x, yy))
            return x + surf.get_width()

        turn = f"turn {frame.turn}    score {frame.score}"
        put(style.text(turn + (f"    {frame.status}" if frame.status else ""), pal.DIM_TEXT),
            x0 + pad, y)
        y += line
        # The latest reading of each ghost, in its colour, behind its swatch (the legend).
        caught = frame.caught(self.num_ghosts)
        x = x0 + pad
        sw = max(8, line - 8)
        for g in range(self.num_ghosts):
            colour = style.ghost_colour(g)
            reading = frame.readings[g] if g < len(frame.readings) else None
            if g < len(caught) and caught[g]:
                text = "caught"
            elif reading is None:
                text = "-"  # no reading yet (bust mode before its first probe)
            else:
                text = self.format(reading)
            target.fill(colour, pg.Rect(x, y + (line - sw) // 2 - 1, sw, sw))
            x = put(style.text(f" {g + 1}: {text}", colour if reading is not None else pal.DIM_TEXT),
                    x + sw, y) + 14
        return y + line

    def _legend_surface(self) -> Any:
        if self._legend is None:
            assert self._camera is not None  # fit() comes first
            line = self.style.line
            surface = self.pg.Surface((self.width, line * len(self.rows)))
            surface.fill(pal.STATUS_BG)
            for k, row in enumerate(self.rows):
                x = 6
                for entry, w in row:
                    entry.draw(surface, x, k * line, self.style, self._camera)
                    x += w + ENTRY_GAP
            self._legend = surface
        return self._legend
