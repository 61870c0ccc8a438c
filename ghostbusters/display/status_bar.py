"""A view's status bar, under its board: title and note, turn and score (and the live
settings), each ghost's reading behind its swatch, and the legend.

- :class:`StatusBar` -- ``fit(camera)`` flows the legend's entries (from the view's layers,
  :meth:`~ghostbusters.display.layers.base.Layer.legend`) into rows that fit the view and
  sets ``height``; ``draw(target, frame, origin)`` draws it. The legend's rows are drawn once
  per size (they never change).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from ghostbusters.display import colours as pal
from ghostbusters.display.camera import Camera
from ghostbusters.display.frame import Frame, Message
from ghostbusters.display.layers.base import LegendEntry
from ghostbusters.display.style import Style
from ghostbusters.models.sensors import Sensor

#: Pixels between legend entries in a row; between text items on a line; the bar's margin.
ENTRY_GAP, SAME_GAP, PAD = 16, 14, 6
#: A bar narrower than this keeps a fourth text line for what wraps (the title and the note
#: of a narrow view do not fit one line).
WRAP_WIDTH = 640
#: A text item: its width, how it is drawn at ``(target, x, y)``, and how it flows.
_Item = tuple[int, Callable[[Any, int, int], None], str]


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
        self.text_lines = 3
        self.boxes: list[Any] = []
        self.legend_rect: Any = None
        self._camera: Camera | None = None
        self._legend: Any = None

    def fit(self, camera: Camera) -> None:
        """Flow the legend into rows as wide as the view; the bar's height follows."""
        self._camera = camera
        self.width = camera.board_size[0]
        self.rows = self._layout(camera) if self.entries else []
        self.text_lines = 3 if self.width >= WRAP_WIDTH else 4
        self.height = (self.text_lines + len(self.rows)) * self.style.line + 8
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
        """Draw the bar at ``origin``; :attr:`boxes` are then the rects of its text items and
        :attr:`legend_rect` the legend's (what a layout test checks)."""
        pg, style = self.pg, self.style
        x0, y0 = origin
        width = self.width
        target.fill(pal.STATUS_BG, pg.Rect(x0, y0, width, self.height))
        self.boxes = []
        self.legend_rect = None
        if style.font is None:
            return
        self._flow(target, self._items(frame), x0, y0 + 4)
        if self.rows:
            legend = self._legend_surface()
            at = (x0, y0 + 4 + self.text_lines * style.line)
            target.blit(legend, at)
            self.legend_rect = pg.Rect(at, legend.get_size())

    def _items(self, frame: Frame) -> list[_Item]:
        """What the text lines show, in order, each (width, draw at x/y, how it flows)."""
        style, pg = self.style, self.pg
        line = style.line
        avail = self.width - 2 * PAD

        def text(s: str, colour: pal.Colour, how: str, small: bool = False, dy: int = 0) -> _Item:
            surf = style.text(s, colour, small)
            return (surf.get_width(), lambda t, x, y: t.blit(surf, (x, y + dy)), how)

        items = [text(frame.title, pal.TEXT, "line")]
        if frame.note:
            items.append(text(frame.note, pal.TEXT, "right"))
        message = frame.overlay(Message)
        if message is not None:
            items += [text(t, pal.DIM_TEXT, "line", small=True, dy=2) for t in message.lines[:2]]
            return items
        turn = f"turn {frame.turn}    score {frame.score}"
        whole = text(turn + (f"    {frame.status}" if frame.status else ""), pal.DIM_TEXT, "line")
        if whole[0] <= avail or not frame.status:
            items.append(whole)
        else:  # the live settings on a line of their own in a narrow view
            items += [text(turn, pal.DIM_TEXT, "line"), text(frame.status, pal.DIM_TEXT, "line")]
        # The latest reading of each ghost, in its colour, behind its swatch (the legend).
        caught = frame.caught(self.num_ghosts)
        sw = max(8, line - 8)
        for g in range(self.num_ghosts):
            colour = style.ghost_colour(g)
            reading = frame.readings[g] if g < len(frame.readings) else None
            if g < len(caught) and caught[g]:
                label = "caught"
            elif reading is None:
                label = "-"  # no reading yet (bust mode before its first probe)
            else:
                label = self.format(reading)
            surf = style.text(f" {g + 1}: {label}", colour if reading is not None else pal.DIM_TEXT)

            def reading_item(t: Any, x: int, y: int, surf: Any = surf, colour: pal.Colour = colour) -> None:
                t.fill(colour, pg.Rect(x, y + (line - sw) // 2 - 1, sw, sw))
                t.blit(surf, (x + sw, y))

            items.append((sw + surf.get_width(), reading_item, "line" if g == 0 else "same"))
        return items

    def _flow(self, target: Any, items: Sequence[_Item], x0: int, y0: int) -> None:
        """Place ``items`` on the bar's :attr:`text_lines` lines: ``line`` starts a new line,
        ``same`` follows on the line if it fits (else wraps), ``right`` ends the line at the
        right edge if it does not touch what is there (else takes the next line's right end).
        What does not fit the reserved lines is left out."""
        line, right_edge = self.style.line, x0 + self.width - PAD
        k, x = -1, right_edge  # no line yet
        for w, draw, how in items:
            if how == "line" or k < 0:
                k, x = k + 1, x0 + PAD
            elif how == "same":
                if x + SAME_GAP + w > right_edge:
                    k, x = k + 1, x0 + PAD
                else:
                    x += SAME_GAP
            elif right_edge - w < x + SAME_GAP:  # "right", colliding
                k, x = k + 1, x0 + PAD
            if k >= self.text_lines:
                return
            at = right_edge - w if how == "right" else x
            draw(target, at, y0 + k * line)
            self.boxes.append(self.pg.Rect(at, y0 + k * line, w, line))
            x = right_edge if how == "right" else at + w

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
