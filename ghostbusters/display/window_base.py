"""What the pygame windows (play, replay, stationary, bust) share.

- :class:`BoardWindow` -- the base class: pygame events to ``key``/``resize``, the keys every
  window has (Q/Esc quit, H help), +/- speed, cells refitted to a resized window, a clock
  that turns elapsed seconds into steps at ``fps``, and a text box over the board.
- :func:`save_png` -- a surface written as a PNG file through the project's one writer.
- :func:`fit_cell` -- the largest cell size at which panes side by side fit a window.
- :data:`MIN_FPS`, :data:`MAX_FPS` -- the range the speed keys keep ``fps`` in.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ghostbusters.board import Board
from ghostbusters.display import colours as pal
from ghostbusters.display.board_view import load_pygame
from ghostbusters.errors import GhostbustersError
from ghostbusters.files import write_bytes

MIN_FPS, MAX_FPS = 0.5, 240.0
SPEED_STEP = 1.5
QUIT_KEYS = ("q", "escape")
# Key names differ by keyboard and keypad; the typed character settles the rest.
FASTER_KEYS = ("=", "+", "[+]", "keypad +")
SLOWER_KEYS = ("-", "[-]", "keypad -")
#: The smallest cell a resize may shrink to.
MIN_CELL = 4


def save_png(pg: Any, surface: Any, path: Path, force: bool = False) -> None:
    """``surface`` as a PNG at ``path``: encoded in memory, then written whole or not at all by
    :func:`ghostbusters.files.write_bytes` (never over a file unless ``force``)."""
    buffer = io.BytesIO()
    try:
        pg.image.save(surface, buffer, "frame.png")
    except pg.error as exc:
        raise GhostbustersError(f"{path}: cannot encode the PNG: {exc}") from None
    write_bytes(path, buffer.getvalue(), force=force, make_parents=True)


def fit_cell(board: Board, width: int, height: int, status_height: int, panes: int = 1,
             gap: int = 0) -> int:
    """The cell size (at least :data:`MIN_CELL`) at which ``panes`` boards ``gap`` pixels apart,
    each over a status bar of ``status_height``, fit ``width`` x ``height``."""
    cell = min((width - (panes - 1) * gap) // (panes * board.width),
               (height - status_height) // board.height)
    return max(MIN_CELL, int(cell))


class BoardWindow:
    """The base of the pygame windows; a subclass keeps only its own state, keys and drawing.

    A subclass calls ``super().__init__()`` first, then sets ``cell``, ``view`` (its first
    :class:`~ghostbusters.display.board_view.BoardView`) and ``screen``, and defines
    ``_make_views(cell)`` (its views at a new cell size, for :meth:`resize`), ``on_key(name,
    char)`` (its own keys) and ``draw()``; ``tick`` is its own if anything moves by itself.
    """

    #: Panes side by side and the pixels between them (for :meth:`resize`).
    panes = 1
    pane_gap = 0

    def __init__(self) -> None:
        self.pg = load_pygame()
        self.help = False
        self.running = True
        self.fps = 0.0
        self._due = 0.0  # steps owed by the clock, in fractions of a step

    @property
    def size(self) -> tuple[int, int]:
        return self.view.size

    def _own_screen(self, screen: Any) -> Any:
        """``screen``, or a new off-screen Surface of the window's size."""
        return screen if screen is not None else self.pg.Surface(self.size)

    # -- input ------------------------------------------------------------------------------

    def handle(self, event: Any) -> None:
        """React to one pygame event."""
        pg = self.pg
        if event.type == pg.QUIT:
            self.running = False
        elif event.type == pg.VIDEORESIZE:
            self.resize(event.w, event.h)
        elif event.type == pg.KEYDOWN:
            self.key(pg.key.name(event.key), getattr(event, "unicode", ""))

    def process_events(self) -> bool:
        """Handle the queued events; False once the user has quit."""
        for event in self.pg.event.get():
            self.handle(event)
        return self.running

    def key(self, name: str, char: str = "") -> None:
        """A key press, by pygame key name (``"q"``, ``"right"``, ...) and the character typed."""
        if name in QUIT_KEYS:
            self.running = False
        elif name == "h":
            self.help = not self.help
        else:
            self.on_key(name, char)

    def on_key(self, name: str, char: str) -> None:
        """The window's own keys (all but quit and help)."""

    def _speed_key(self, name: str, char: str) -> bool:
        """+/- scale ``fps`` within :data:`MIN_FPS`..:data:`MAX_FPS`; True if it was one."""
        if name in FASTER_KEYS or char == "+":
            self.fps = min(MAX_FPS, self.fps * SPEED_STEP)
        elif name in SLOWER_KEYS or char == "-":
            self.fps = max(MIN_FPS, self.fps / SPEED_STEP)
        else:
            return False
        return True

    def resize(self, width: int, height: int) -> None:
        """Fit the cells to a window of ``width`` x ``height`` (the status bar keeps its lines)."""
        cell = fit_cell(self.view.board, width, height, self.view.status_height, self.panes,
                        self.pane_gap)
        if cell != self.cell:
            self.cell = cell
            self._make_views(cell)

    def _make_views(self, cell: int) -> None:
        raise NotImplementedError

    # -- time -------------------------------------------------------------------------------

    def tick(self, seconds: float) -> int:
        """Let ``seconds`` pass; returns the steps taken (none: nothing moves by itself)."""
        return 0

    def _run_clock(self, seconds: float, can_step: Callable[[], bool],
                   step: Callable[[], None]) -> int:
        """Owe ``seconds * fps`` more steps and take the whole ones while ``can_step()``."""
        self._due += seconds * self.fps
        steps = 0
        while self._due >= 1.0 and can_step():
            self._due -= 1.0
            step()
            steps += 1
        return steps

    # -- drawing ----------------------------------------------------------------------------

    def _box(self, lines: Sequence[tuple[str, pal.Colour]], border: pal.Colour | None = None,
             centred: bool = True) -> None:
        """Coloured text lines in a dark box over the middle of the board (no font: nothing)."""
        pg, font = self.pg, self.view.font
        if font is None:
            return
        surfs = [font.render(s, True, c) for s, c in lines]
        w = max(s.get_width() for s in surfs) + 32
        h = sum(s.get_height() + 4 for s in surfs) + 24
        box = pg.Surface((w, h), pg.SRCALPHA)
        box.fill((0, 0, 0, 215))
        if border is not None:
            pg.draw.rect(box, border, box.get_rect(), 2)
        y = 12
        for s in surfs:
            box.blit(s, ((w - s.get_width()) // 2 if centred else 16, y))
            y += s.get_height() + 4
        sw = self.screen.get_width()
        self.screen.blit(box, ((sw - w) // 2, max(0, (self.view.board_size[1] - h) // 2)))

    def _help_box(self, title: str, lines: Sequence[str], border: pal.Colour | None = pal.WALL_EDGE,
                  centred: bool = True) -> None:
        """The key help: ``title`` over dimmer ``lines``, in a :meth:`_box`."""
        self._box([(title, pal.TEXT)] + [(s, pal.DIM_TEXT) for s in lines], border, centred)

    def _save_frame(self, path: Path) -> None:
        """Draw the window and write it to ``path`` as a PNG (the record folder was checked
        for earlier files when it was chosen: a frame replaces only this run's own)."""
        self.draw()
        save_png(self.pg, self.screen, path, force=True)

    def draw(self) -> Any:
        raise NotImplementedError
