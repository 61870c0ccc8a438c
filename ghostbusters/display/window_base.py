"""The pygame shell: what every view (play, compare, bust, replay, stationary) shares.

- :class:`Key` -- one row of a view's key table: the keys, how the help writes them, what
  they do, and the method they call. A view's ``KEYS`` is its whole keyboard: presses are
  dispatched from it and the help overlay (H) is generated from it, in aligned columns.
- :class:`BoardWindow` -- the base class: pygame events to ``key``/``resize``/clicks, the keys
  every view has (L the belief scale, H help, Q/Esc quit), +/- speed, cells refitted to a resized window, a
  camera on large boards (Shift+arrows or a mouse drag pan, the wheel zooms, C centres on
  Pacman and M on the strongest belief: :data:`CAMERA_KEYS`), a clock that
  turns elapsed seconds into steps at ``fps``, a text box over the board, and ``--record``
  (:meth:`BoardWindow.capture` keeps the drawn screen as a frame of a
  :class:`~ghostbusters.display.export.Recording`).
- :func:`fit_cell` -- the largest cell size at which panes side by side fit a window.
- :data:`MIN_FPS`, :data:`MAX_FPS` -- the range the speed keys keep ``fps`` in.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ghostbusters.board import Board
from ghostbusters.display import colours as pal
from ghostbusters.display.board_view import BoardView
from ghostbusters.display.camera import DEFAULT_VIEWPORT
from ghostbusters.display.export import Recording
from ghostbusters.display.layers import ZoomLayer
from ghostbusters.display.pygame_import import load_pygame
from ghostbusters.display.render import surface_rgb
from ghostbusters.errors import GhostbustersError

MIN_FPS, MAX_FPS = 0.5, 240.0
SPEED_STEP = 1.5
# Key names differ by keyboard and keypad; the typed character settles the rest.
FASTER_KEYS = ("=", "+", "[+]", "keypad +")
SLOWER_KEYS = ("-", "[-]", "keypad -")
#: The smallest cell a resize may shrink to.
MIN_CELL = 4
#: Pixels a Shift+arrow press pans the camera; the zoom factor of one wheel notch.
PAN_STEP, WHEEL_ZOOM = 80, 1.25


@dataclass(frozen=True)
class Key:
    """One row of a key table: pygame key ``names`` (and typed ``chars``) call ``method``."""

    names: tuple[str, ...]
    label: str
    action: str
    method: str
    chars: tuple[str, ...] = ()


#: The keys every view has, after its own.
COMMON_KEYS: tuple[Key, ...] = (
    Key(("l",), "L", "belief scale: linear (brightness = probability) / log", "toggle_scale"),
    Key(("h",), "H", "this help", "toggle_help"),
    Key(("q", "escape"), "Q / Esc", "quit", "quit"),
)
SPEED_KEYS: tuple[Key, ...] = (
    Key(FASTER_KEYS, "+ / -", "speed up / slow down", "speed", ("+",)),
    Key(SLOWER_KEYS, "", "", "speed", ("-",)),
)
CAMERA_HELP = ("Shift+arrows, drag", "pan (large boards)"), ("wheel", "zoom in / out")
#: The camera's keys in every view (after the view's own, which win): shown in the help, with
#: :data:`CAMERA_HELP`, on a board larger than its view.
CAMERA_KEYS: tuple[Key, ...] = (
    Key(("c",), "C", "centre on Pacman", "centre_on_pacman"),
    Key(("m",), "M", "centre on the strongest belief", "centre_on_belief"),
)


def fit_cell(board: Board, width: int, height: int, status_height: int, panes: int = 1,
             gap: int = 0) -> int:
    """The cell size (at least :data:`MIN_CELL`) at which ``panes`` boards ``gap`` pixels apart,
    each over a status bar of ``status_height``, fit ``width`` x ``height``."""
    cell = min((width - (panes - 1) * gap) // (panes * board.width),
               (height - status_height) // board.height)
    return max(MIN_CELL, int(cell))


class BoardWindow:
    """The base of the pygame windows; a subclass keeps only its own state, keys and drawing.

    A subclass calls ``super().__init__(screen)`` first (``None``: drawn off-screen, for a
    snapshot or a recording: the whole board however large, no window to fit), then sets
    ``cell``, ``view`` (its first :class:`~ghostbusters.display.board_view.BoardView`) and
    ``screen``, and defines
    ``KEYS`` (its key table, :data:`COMMON_KEYS` last), ``_make_views(cell)`` (its views at a
    new cell size, for :meth:`resize`) and ``draw()``; ``tick`` is its own if anything moves
    by itself. ``name`` is the view's name in the registry (:data:`~ghostbusters.display.shell.VIEWS`).
    """

    name = ""
    KEYS: tuple[Key, ...] = COMMON_KEYS
    #: What the status bar says in a window until the first key press or click.
    HINT = "H: help"
    #: How beliefs become brightness (:data:`~ghostbusters.display.colours.SCALES`); a subclass
    #: passes it to its views (``belief_scale=``) and key L switches it.
    belief_scale = pal.DEFAULT_SCALE
    #: Set by the subclass (see above); ``cell`` is pixels per cell (below 1 on a huge board).
    cell: float
    view: BoardView
    screen: Any

    #: Panes side by side and the pixels between them (for :meth:`resize`).
    panes = 1
    pane_gap = 0

    def __init__(self, screen: Any = None) -> None:
        self.pg = load_pygame()
        self.offscreen = screen is None
        self.help = False
        self.running = True
        self.fps = 0.0
        self._due = 0.0  # steps owed by the clock, in fractions of a step
        self.recording: Recording | None = None
        self.window_size: tuple[int, int] | None = None  # once the window has been resized
        self.help_rect: Any = None  # where the help box was last drawn
        self.touched = False  # a key pressed or a click made: the hint has done its job
        self._drag: tuple[int, int] | None = None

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
            self.touched = True
            shift = bool(getattr(event, "mod", 0) & pg.KMOD_SHIFT)
            name = pg.key.name(event.key)
            if shift and name in ("left", "right", "up", "down"):
                self.pan_key(name)
            else:
                self.key(name, getattr(event, "unicode", ""))
        elif event.type == pg.MOUSEWHEEL:
            self.zoom(WHEEL_ZOOM ** event.y, pg.mouse.get_pos())
        elif event.type == pg.MOUSEBUTTONDOWN and event.button in (1, 2, 3):
            self._drag = event.pos
            self._dragged = False
        elif event.type == pg.MOUSEMOTION and self._drag is not None and any(event.buttons):
            dx, dy = event.pos[0] - self._drag[0], event.pos[1] - self._drag[1]
            if abs(dx) + abs(dy) >= 3:
                self.pan(-dx, -dy)
                self._drag = event.pos
                self._dragged = True
        elif event.type == pg.MOUSEBUTTONUP and self._drag is not None:
            if not self._dragged and event.button == 1:
                self.touched = True
                self.click_at(event.pos)
            self._drag = None

    def process_events(self) -> bool:
        """Handle the queued events; False once the user has quit."""
        for event in self.pg.event.get():
            self.handle(event)
        return self.running

    def key(self, name: str, char: str = "") -> None:
        """A key press, by pygame key name (``"q"``, ``"right"``, ...) and the character typed,
        dispatched through the view's key table: the typed character first (Shift+D is
        ``"D"``, Shift+[ is ``"{"``), then the key's name; then :data:`CAMERA_KEYS`."""
        for binding in self.KEYS:
            if char and char in binding.chars:
                getattr(self, binding.method)(name, char)
                return
        for binding in (*self.KEYS, *CAMERA_KEYS):
            if name in binding.names:
                getattr(self, binding.method)(name, char)
                return

    def help_rows(self) -> list[tuple[str, str]]:
        """The help overlay's (keys, what they do) rows, from :attr:`KEYS`."""
        rows = [(k.label, k.action) for k in self.KEYS if k.label]
        if self.panning:
            mine = {name for k in self.KEYS for name in k.names}
            rows[-2:-2] = [*CAMERA_HELP, *((k.label, k.action) for k in CAMERA_KEYS
                                           if not mine & set(k.names))]
        return rows

    def toggle_help(self, name: str = "", char: str = "") -> None:
        self.help = not self.help

    def toggle_scale(self, name: str = "", char: str = "") -> None:
        """The next belief scale (linear, log) in every pane."""
        self.belief_scale = pal.SCALES[(pal.SCALES.index(self.belief_scale) + 1) % len(pal.SCALES)]
        for view in self.all_views():
            view.set_belief_scale(self.belief_scale)

    def quit(self, name: str = "", char: str = "") -> None:
        self.running = False

    def speed(self, name: str, char: str) -> None:
        """+/- scale ``fps`` within :data:`MIN_FPS`..:data:`MAX_FPS`."""
        if name in FASTER_KEYS or char == "+":
            self.fps = min(MAX_FPS, self.fps * SPEED_STEP)
        else:
            self.fps = max(MIN_FPS, self.fps / SPEED_STEP)

    # -- the camera (large boards) ----------------------------------------------------------

    def all_views(self) -> list[Any]:
        return list(getattr(self, "views", None) or [self.view])

    @property
    def panning(self) -> bool:
        """True when the board is larger than the view (the camera moves)."""
        return not self.view.whole

    def pan_key(self, name: str) -> None:
        dx, dy = {"left": (-PAN_STEP, 0), "right": (PAN_STEP, 0), "up": (0, -PAN_STEP),
                  "down": (0, PAN_STEP)}[name]
        self.pan(dx, dy)

    def pan(self, dx: float, dy: float) -> None:
        """Move every pane's camera by ``dx``, ``dy`` pixels."""
        for view in self.all_views():
            view.pan(dx, dy)

    def shown_frames(self) -> list[Any]:
        """The frames the view shows now (its ``frames()``, or its one ``frame()``)."""
        frames, frame = getattr(self, "frames", None), getattr(self, "frame", None)
        return list(frames()) if frames is not None else [frame()] if frame is not None else []

    def centre_on(self, cell: int | None) -> None:
        """Every pane's camera centred on ``cell`` (on a board seen whole: nothing moves)."""
        if cell is None or cell < 0 or not self.panning:
            return
        for view in self.all_views():
            view.camera.centre_on(int(cell))

    def centre_on_pacman(self, name: str = "", char: str = "") -> None:
        frames = self.shown_frames() if self.panning else []
        self.centre_on(frames[0].pacman if frames else None)

    def centre_on_belief(self, name: str = "", char: str = "") -> None:
        """Centre on the cell of the largest belief of any ghost (the first pane's)."""
        frames = self.shown_frames() if self.panning else []
        beliefs = np.asarray(frames[0].beliefs) if frames else np.zeros((0, 0))
        if beliefs.size and beliefs.max() > 0:
            self.centre_on(int(np.argmax(beliefs.max(axis=0))))

    def zoom(self, factor: float, at: tuple[int, int] | None = None) -> None:
        """Zoom every pane's camera by ``factor`` about pixel ``at`` (only on large boards:
        a small board refits to the window instead)."""
        w = self.view.size[0] + self.pane_gap
        sx, sy = self._shift()
        local = ((at[0] - sx) % w, at[1] - sy) if at is not None else None
        for view in self.all_views():
            view.zoom_by(factor, local)
        self.cell = self.view.cell

    def _shift(self) -> tuple[int, int]:
        """Where the panes' top left is in the window (they are centred in a larger one)."""
        renderer = getattr(self, "renderer", None)
        return renderer.shift if renderer is not None else (0, 0)

    def click_at(self, pos: tuple[int, int]) -> None:
        """A left click that was not a drag (bust mode probes with it)."""

    def resize(self, width: int, height: int) -> None:
        """Fit the cells to a window of ``width`` x ``height``: the largest cells at which the
        whole board and its status bar fit (whose text and legend follow the cell size), or on
        a board too large for the default window even at :data:`MIN_CELL`, the fitted view of
        its camera."""
        self.window_size = (width, height)
        cell = fit_cell(self.view.board, width, height, self.view.status_height, self.panes,
                        self.pane_gap)
        while True:
            self.cell = cell
            self._make_views(cell)
            fits = self.view.whole and self.size[0] <= width and self.size[1] <= height
            if fits or cell <= MIN_CELL:
                break
            cell -= 1
        board = self.view.board
        huge = (board.width * MIN_CELL * self.panes > DEFAULT_VIEWPORT[0]
                or board.height * MIN_CELL > DEFAULT_VIEWPORT[1])
        if not fits and huge:  # a small board keeps MIN_CELL (and the camera) in a tiny window
            # The status bar's height follows the new cells' fonts: fit again until it fits
            # (a taller bar would push the view out of the window, which then draws no pane).
            for _ in range(4):
                w, h = self.pane_viewport(self.panes) or DEFAULT_VIEWPORT
                self.cell = min(w / board.width, h / board.height)
                self._make_views(self.cell)
                if self.size[1] <= height:
                    break

    def pane_viewport(self, panes: int = 1) -> tuple[int, int] | None:
        """The largest board area of one pane: the window's (less the status bar) once it has
        been resized, else :data:`~ghostbusters.display.board_view.DEFAULT_VIEWPORT` shared;
        off-screen, none (a snapshot shows the whole board at any zoom)."""
        if self.offscreen and self.window_size is None:
            return None
        if self.window_size is None:
            w, h = DEFAULT_VIEWPORT
            return (max(200, w // panes), h)
        w, h = self.window_size
        status = self.view.status_height if getattr(self, "view", None) is not None else 120
        return (max(40, (w - (panes - 1) * self.pane_gap) // panes), max(40, h - status))

    def _make_views(self, cell: float) -> None:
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

    def capture(self, turn: int, name: str | None = None) -> None:
        """With ``--record``: draw the screen and keep it as the frame of ``turn``."""
        if self.recording is not None and self.recording.wants(turn):
            try:
                self.recording.add(turn, surface_rgb(self.draw()), name)
            except GhostbustersError:  # the encoder failed: it cleaned up, nothing to write
                self.recording = None
                raise

    def finish_recording(self) -> str | None:
        """Write the recording (once); what was written, for the user, or ``None``."""
        rec, self.recording = self.recording, None
        if rec is None:
            return None
        rec.close()  # a recording that kept no frame is refused there: nothing written
        return rec.describe()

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
        sw, sh = self.screen.get_size()
        y = self._shift()[1] + (self.view.board_size[1] - h) // 2
        self.screen.blit(box, (max(0, (sw - w) // 2), max(0, min(y, sh - h))))

    def hint(self) -> str:
        """:attr:`HINT` in a window nobody has touched yet (never off-screen: a snapshot or a
        recording shows the game only)."""
        return "" if self.offscreen or self.touched else self.HINT

    def help_lines(self) -> list[str]:
        """Lines the help shows under its title, before the keys (a view's goal, say)."""
        return []

    def help_layout(self, title: str) -> list[tuple[Any, tuple[int, int]]]:
        """The help overlay's text surfaces and their positions inside the box: the title and
        :meth:`help_lines`, then per row its keys at the left margin and what they do in a
        second column, all at one x past the widest keys (proportional text lines up only if
        placed, not padded). What they do wraps to the screen's width; the smaller font is
        used if the normal one makes the box wider or taller than the screen."""
        rows = self.help_rows()
        screen = getattr(self, "screen", None)
        width, height = screen.get_size() if screen is not None else (1 << 30, 1 << 30)
        gap, pad = 24, 16
        for font in (self.view.font, self.view.small):
            step = font.get_linesize() + 4
            keys = [font.render(k, True, pal.TEXT) for k, _ in rows]
            key_w = max(s.get_width() for s in keys)
            room = width - 2 * pad - 16 - key_w - gap
            acts = [[font.render(t, True, pal.DIM_TEXT) for t in _wrap(font, a, room)]
                    for _, a in rows]
            intro = [font.render(t, True, pal.DIM_TEXT)
                     for para in self.help_lines() for t in _wrap(font, para, width - 2 * pad - 16)]
            lines = 1 + len(intro) + sum(len(a) for a in acts)
            widest = max(s.get_width() for a in acts for s in a)
            fits = 2 * pad + 16 + key_w + gap + widest <= width and 2 * pad + 16 + step * lines <= height
            if fits:
                break
        placed = [(font.render(title, True, pal.TEXT), (pad, pad))]
        y = pad + step
        for surf in intro:
            placed.append((surf, (pad, y)))
            y += step
        for ks, act in zip(keys, acts):
            placed.append((ks, (pad, y)))
            for surf in act:
                placed.append((surf, (pad + key_w + gap, y)))
                y += step
        return placed

    def _help_box(self, title: str, border: pal.Colour | None = pal.WALL_EDGE) -> None:
        """The key help (:meth:`help_layout`) in a dark box over the board, inside the window."""
        pg = self.pg
        if self.view.font is None:
            return
        placed = self.help_layout(title)
        w = max(x + s.get_width() for s, (x, _) in placed) + 16
        h = max(y + s.get_height() for s, (_, y) in placed) + 16
        box = pg.Surface((w, h), pg.SRCALPHA)
        box.fill((0, 0, 0, 225))
        if border is not None:
            pg.draw.rect(box, border, box.get_rect(), 2)
        for surf, at in placed:
            box.blit(surf, at)
        sw, sh = self.screen.get_size()
        sy = self._shift()[1]
        board_h = self.view.board_size[1]
        y = sy + (board_h - h) // 2  # over the board, else as high as keeps it in the window
        y = max(0, min(y, sh - h))
        self.screen.blit(box, (max(0, (sw - w) // 2), y))
        self.help_rect = pg.Rect(max(0, (sw - w) // 2), y, w, h)

    def layout_boxes(self) -> dict[str, list[Any]]:
        """The rects of what the last :meth:`draw` put on the screen: each pane's ``board``,
        its status bar's text items (``status``) and ``legend``, the ``help`` box if shown, and
        the ``zoom`` indicator over a board seen in part."""
        pg = self.pg
        boxes: dict[str, list[Any]] = {"board": [], "status": [], "legend": [], "help": [],
                                       "zoom": []}
        renderer = getattr(self, "renderer", None)
        origins = renderer.origins() if renderer is not None else [(0, 0)]
        for view, origin in zip(self.all_views(), origins):
            boxes["board"].append(pg.Rect(origin, view.board_size))
            for layer in view.layers:
                if isinstance(layer, ZoomLayer) and layer.rect is not None:
                    boxes["zoom"].append(layer.rect.move(origin))
            boxes["status"] += list(view.status.boxes)
            if view.status.legend_rect is not None:
                boxes["legend"].append(view.status.legend_rect)
        if self.help and getattr(self, "help_rect", None) is not None:
            boxes["help"].append(self.help_rect)
        return boxes

    def draw(self) -> Any:
        raise NotImplementedError


def _wrap(font: Any, text: str, width: int) -> list[str]:
    """``text`` in lines no wider than ``width`` pixels in ``font`` (a word wider stays whole)."""
    lines: list[str] = []
    for word in text.split(" "):
        if lines and font.size(lines[-1] + " " + word)[0] <= width:
            lines[-1] += " " + word
        else:
            lines.append(word)
    return lines or [""]
