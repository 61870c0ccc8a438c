"""Marks over the cells: particles, paths, probe readings, percentages, most likely cells.

- :class:`ParticleLayer` -- :class:`~ghostbusters.display.frame.Particles` as dots: one dot
  per cell that holds any, its area following the share of that ghost's particles there;
  ghost ``g``'s dots sit at their own spot in the cell.
- :class:`PathLayer` -- :class:`~ghostbusters.display.frame.Paths` as lines in the ghosts' hues.
- :class:`ProbeLayer` -- :class:`~ghostbusters.display.frame.Probes`: a coloured frame per
  cell; its
  legend says what each reading colour means (:func:`reading_bands`).
- :class:`AxesLayer` -- :class:`~ghostbusters.display.frame.Axes`: the board's ``x`` along the
  bottom edge and ``y`` up the left edge, the coordinates ``--probe x,y`` and the advisor use.
- :class:`PercentLayer` -- :class:`~ghostbusters.display.frame.Percentages`: each visible cell's
  total belief in percent (on cells of 16 pixels or more).
- :class:`MarkerLayer` -- :class:`~ghostbusters.display.frame.MostLikely`: each ghost's number
  in a black disc on its most likely cell.
- :class:`ZoomLayer` -- on a board seen in part (the camera of a huge board), how far in the
  view is and how much of the board it shows (``zoom 4x · 6% of the board``), in the board's
  top right corner; nothing on a board seen whole.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ghostbusters.display import colours as pal
from ghostbusters.display.camera import Camera
from ghostbusters.display.frame import Axes, Frame, MostLikely, Particles, Paths, Percentages, Probes
from ghostbusters.display.layers.base import Layer, LegendEntry
from ghostbusters.display.layers.beliefs import beliefs_key, beliefs_of
from ghostbusters.display.layers.pieces import draw_marker, marker_label
from ghostbusters.models.sensors import Colour

#: Where ghost ``g``'s particle dot sits in a cell (fractions of the cell), ``g`` modulo 5.
SPOTS = ((0.3, 0.3), (0.7, 0.7), (0.7, 0.3), (0.3, 0.7), (0.5, 0.5))


class ParticleLayer(Layer):
    depth = 30

    def draw(self, surface: Any, camera: Camera, frame: Frame) -> None:
        particles = frame.overlay(Particles)
        if particles is None:
            return
        pg, n = self.pg, self.board.n
        visible = camera.visible_mask()
        biggest = max(1.5, camera.scale * 0.22)
        for g, cells in enumerate(particles.cells):
            cells = np.asarray(cells).ravel()
            cells = cells[(cells >= 0) & (cells < n)]
            if not cells.size:
                continue
            counts = np.bincount(cells, minlength=n)
            held = np.flatnonzero(counts if visible is None else counts * visible)
            radius = np.maximum(1.0, biggest * np.sqrt(counts[held] / counts.max()))
            sx, sy = SPOTS[g % len(SPOTS)]
            colour = self.style.ghost_colour(g)
            for cell, rad in zip(held.tolist(), radius.tolist()):
                x, y = camera.px(camera.col[cell] + sx, camera.row[cell] + sy)
                r = int(round(rad))
                # A dark rim: a dot stays visible on a cell of its own ghost's hue.
                pg.draw.circle(surface, (0, 0, 0), (x, y), r + 1)
                pg.draw.circle(surface, colour, (x, y), r)

    def legend(self) -> tuple[LegendEntry, ...]:
        return (LegendEntry("particles (Shift+D)", self._icon),)

    def _icon(self, target: Any, box: Any, line: int) -> None:
        first = self.style.ghost_colour(0)
        for dx, dy, r in ((0.3, 0.35, 0.16), (0.7, 0.6, 0.1), (0.4, 0.75, 0.07)):
            self.pg.draw.circle(target, first, (int(box.x + dx * box.w), int(box.y + dy * box.h)),
                                max(1, int(r * box.w)))


class PathLayer(Layer):
    depth = 40

    def draw(self, surface: Any, camera: Camera, frame: Frame) -> None:
        paths = frame.overlay(Paths)
        if paths is None or not paths.paths:
            return
        pg = self.pg
        width = max(2, camera.cell // 7)
        for g, path in enumerate(paths.paths):
            pts = [camera.centre(int(i)) for i in path if int(i) >= 0]
            if not pts:
                continue
            colour = self.style.ghost_colour(g)
            if len(pts) > 1:
                pg.draw.lines(surface, colour, False, pts, width)
            pg.draw.circle(surface, colour, pts[-1], width + 2)

    def legend(self) -> tuple[LegendEntry, ...]:
        return (LegendEntry("Viterbi path (V)", self._icon),)

    def _icon(self, target: Any, box: Any, line: int) -> None:
        self.pg.draw.line(target, self.style.ghost_colour(0), (box.x, box.bottom - 3),
                          (box.right, box.y + 3), max(2, line // 8))


def reading_bands() -> list[tuple[str, str]]:
    """The colour sensor's readings and the noisy distances each stands for, as the legend
    writes them: ``("red", "0-1")``, ..., ``("green", "6+")`` (from the sensor's bands)."""
    edges = (0, *Colour.BANDS)
    labels = Colour.labels or ()
    return [(label, f"{lo}\u2013{edges[k + 1] - 1}" if k + 1 < len(edges) else f"{lo}+")
            for k, (label, lo) in enumerate(zip(labels, edges))]


class ProbeLayer(Layer):
    """Bust mode's probe readings: each probed cell framed in its reading's colour (a frame
    an eighth of the cell thick, dark lines either side so it shows on a cell of any hue; the
    cell's percentage stays readable inside)."""

    depth = 50

    def draw(self, surface: Any, camera: Camera, frame: Frame) -> None:
        probes = frame.overlay(Probes)
        if probes is None:
            return
        pg, c = self.pg, camera.cell
        thick = max(3, c // 8)
        for cell, colour in probes.marks.items():
            r = camera.cell_rect(cell)
            pg.draw.rect(surface, (0, 0, 0), r, thick + 2)
            pg.draw.rect(surface, colour, r.inflate(-2, -2), thick)

    def legend(self) -> tuple[LegendEntry, ...]:
        """One entry per reading colour: the noisy distances it means; then the advisor's."""
        entries = [LegendEntry(f"{label} {band}", self._dot(pal.READING_COLOURS[label]))
                   for label, band in reading_bands() if label in pal.READING_COLOURS]
        return (*entries, LegendEntry("advice (A)", self._dot(pal.ADVICE)))

    def _dot(self, colour: pal.Colour) -> Any:
        def icon(target: Any, box: Any, line: int) -> None:  # the frame, as on the board
            self.pg.draw.rect(target, (0, 0, 0), box, max(3, box.w // 4) + 2)
            self.pg.draw.rect(target, colour, box.inflate(-2, -2), max(3, box.w // 4))
        return icon


class PercentLayer(Layer):
    depth = 60

    def draw(self, surface: Any, camera: Camera, frame: Frame) -> None:
        if frame.overlay(Percentages) is None:
            return
        beliefs = beliefs_of(frame)
        if self.style.small is None or not beliefs.size or camera.scale < 16:
            return
        total = np.minimum(beliefs.sum(axis=0), 1.0) * 100
        for i in camera.visible_cells().tolist():
            p = total[i]
            s = "0" if p == 0 else ("<1" if p < 1 else f"{p:.0f}")
            colour = pal.TEXT if p >= 1 else pal.DIM_TEXT
            label = self.style.text(s, colour, small=True)
            surface.blit(label, label.get_rect(center=camera.centre(i)))

    def legend(self) -> tuple[LegendEntry, ...]:
        return (LegendEntry("belief %", self._icon),)

    def _icon(self, target: Any, box: Any, line: int) -> None:
        target.fill(tuple(int(v * 0.6) for v in self.style.ghost_colour(0)), box)
        label = self.style.text("%", pal.TEXT, small=True)
        if label is not None:
            target.blit(label, label.get_rect(center=box.center))


class MarkerLayer(Layer):
    """Each living ghost's number on its most likely cell; the cells are found once per turn's
    beliefs (on by default, it is drawn every frame: a million-cell board is not searched 60
    times a second)."""

    depth = 100

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self._key: tuple | None = None
        self._cells: list[tuple[int, int]] = []

    def most_likely(self, frame: Frame) -> list[tuple[int, int]]:
        """(ghost, its most likely cell) for every ghost with any belief."""
        beliefs = beliefs_of(frame)
        key = beliefs_key(frame, beliefs)
        if key != self._key:
            alive = np.flatnonzero(beliefs.sum(axis=1) > 0)
            self._cells = [(g, int(np.argmax(beliefs[g]))) for g in alive.tolist()]
            self._key = key
        return self._cells

    def draw(self, surface: Any, camera: Camera, frame: Frame) -> None:
        if frame.overlay(MostLikely) is None:
            return
        for g, cell in self.most_likely(frame):
            label = marker_label(self.style, g)
            radius = max(4, camera.cell // 3, (label.get_height() // 2 + 1) if label else 0)
            draw_marker(self.style, surface, g, camera.centre(cell), radius)

    def legend(self) -> tuple[LegendEntry, ...]:
        return (LegendEntry("most likely cell (N)", self._icon),)

    def _icon(self, target: Any, box: Any, line: int) -> None:
        draw_marker(self.style, target, 0, box.center, box.w // 2)


def zoom_text(zoom: float, shown: float) -> str:
    """``zoom 4x · 6% of the board`` (the scale over the whole board's, the part shown)."""
    z = f"{zoom:.0f}" if zoom >= 10 else f"{zoom:.1f}".rstrip("0").rstrip(".")
    pct = shown * 100
    part = "<0.1%" if pct < 0.1 else f"{pct:.1f}%" if pct < 10 else f"{pct:.0f}%"
    return f"zoom {z}x \u00b7 {part} of the board"


class ZoomLayer(Layer):
    """The zoom indicator (see the module docstring); :attr:`rect` is where it was last drawn
    in the board area (``None``: not drawn)."""

    depth = 200

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.rect: Any = None

    def draw(self, surface: Any, camera: Camera, frame: Frame) -> None:
        self.rect = None
        if camera.whole or self.style.small is None:
            return
        label = self.style.text(zoom_text(*camera.zoom_level()), pal.TEXT, small=True)
        pad = 4
        box = self.pg.Rect(0, 0, label.get_width() + 2 * pad, label.get_height() + 2 * pad)
        box.topright = (camera.board_size[0] - pad, pad)
        surface.fill(pal.STATUS_BG, box)
        surface.blit(label, (box.x + pad, box.y + pad))
        self.rect = box


class AxesLayer(Layer):
    """:class:`~ghostbusters.display.frame.Axes`: column numbers in the bottom edge's squares
    and row numbers in the left edge's (the board's ``x, y``, ``y = 0`` at the bottom, the
    outer wall counted), on boards drawn whole at 16 pixels a cell or more."""

    depth = 65

    def draw(self, surface: Any, camera: Camera, frame: Frame) -> None:
        if frame.overlay(Axes) is None or self.style.small is None or camera.scale < 16 \
                or not camera.whole:
            return
        board = self.board
        for x in range(1, board.width - 1):
            self._label(surface, camera, str(x), x, board.height - 1)
        for y in range(1, board.height - 1):
            self._label(surface, camera, str(y), 0, board.height - 1 - y)

    def _label(self, surface: Any, camera: Camera, text: str, col: int, row: int) -> None:
        label = self.style.text(text, pal.TEXT, small=True)
        surface.blit(label, label.get_rect(center=camera.px(col + 0.5, row + 0.5)))

    def legend(self) -> tuple[LegendEntry, ...]:
        return ()
