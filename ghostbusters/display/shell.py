"""The pygame shell: the registered views and the one interactive loop that runs them.

- :data:`VIEWS`, :func:`register_view`, :func:`views` -- the views by name: ``play``,
  ``compare``, ``bust``, ``replay``, ``stationary``. Each is a
  :class:`~ghostbusters.display.window_base.BoardWindow` with its own key table (``KEYS``:
  dispatch and the H help come from it), drawing through the one frame renderer
  (:mod:`ghostbusters.display.render`), so what a window shows is what ``--record`` and
  ``snapshot`` write.
- :func:`key_table` -- a view's (keys, action) rows, as its help shows them.
- :func:`open_screen` -- the display window, or :class:`NoDisplayError` (one line, exit 2).
- :func:`run_loop` -- the interactive loop for any view: events, the clock, drawing, and the
  view's ``close()`` (records and animations are written) however the loop ends.
"""

from __future__ import annotations

import os
import sys
from typing import Any

from ghostbusters.display.board_view import load_pygame
from ghostbusters.errors import GhostbustersError

#: SDL drivers that draw nowhere a person can see.
HEADLESS_DRIVERS = frozenset({"dummy", "offscreen"})
FRAME_RATE = 60


class NoDisplayError(GhostbustersError):
    """No display to open a window on."""

    def __init__(self, reason: str, hint: str | None = None) -> None:
        self.reason = reason
        super().__init__(
            f"no display available ({reason}); " + (hint or (
                "use `ghostbusters run --text`, or "
                "`ghostbusters play --record DIR --agent greedy` to write PNG frames"))
        )


def open_screen(size: tuple[int, int], hint: str | None = None) -> Any:
    """A resizable window of ``size``; :class:`NoDisplayError` (with ``hint`` for what to do
    instead) if no display can be opened."""
    pg = load_pygame()
    if (sys.platform.startswith("linux") and "SDL_VIDEODRIVER" not in os.environ
            and not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY")):
        # Asking SDL here only adds its own complaints on stderr to the same answer.
        raise NoDisplayError("neither DISPLAY nor WAYLAND_DISPLAY is set", hint)
    try:
        pg.display.init()
        driver = pg.display.get_driver()
        if driver in HEADLESS_DRIVERS:
            pg.display.quit()
            raise NoDisplayError(f"SDL video driver is {driver!r}", hint)
        screen = pg.display.set_mode(size, pg.RESIZABLE)
    except pg.error as exc:
        pg.display.quit()
        raise NoDisplayError(str(exc).splitlines()[0] if str(exc) else "SDL could not open a window",
                             hint) from None
    pg.display.set_caption("ghostbusters")
    return screen


def run_loop(make_window: Any, size: tuple[int, int], hint: str | None = None) -> int:
    """Open a window of ``size``, build ``make_window(screen)`` and run it until the user quits.

    The window object needs ``process_events() -> bool``, ``tick(seconds)``, ``draw()``, a
    ``screen`` attribute and optionally ``close()`` (called however the loop ends).
    :class:`NoDisplayError` (with ``hint``) if there is no display.
    """
    pg = load_pygame()
    screen = open_screen(size, hint)
    window = None
    try:
        window = make_window(screen)
        clock = pg.time.Clock()
        while window.process_events():
            window.screen = pg.display.get_surface()
            window.tick(clock.get_time() / 1000.0)
            window.draw()
            pg.display.flip()
            clock.tick(FRAME_RATE)
    finally:
        if window is not None and hasattr(window, "close"):
            window.close()
        pg.display.quit()
    return 0


#: The registered views, by name (each view module registers its class on import).
VIEWS: dict[str, type] = {}
VIEW_MODULES = ("ghostbusters.display.window", "ghostbusters.display.bust",
                "ghostbusters.display.replay_view", "ghostbusters.display.stationary_view")


def register_view(cls: type) -> type:
    """A class decorator: ``cls`` is the view named ``cls.name``."""
    VIEWS[cls.name] = cls
    return cls


def views() -> dict[str, type]:
    """Every view, its module imported."""
    import importlib

    for name in VIEW_MODULES:
        importlib.import_module(name)
    return VIEWS


def key_table(view: str) -> list[tuple[str, str]]:
    """The (keys, what they do) rows of the view named ``view``."""
    return [(k.label, k.action) for k in views()[view].KEYS if k.label]
