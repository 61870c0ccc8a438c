"""The pygame shell: the registered views and the one interactive loop that runs them.

- :data:`VIEWS`, :func:`register_view`, :func:`views` -- the views' registry entries:
  ``play``, ``compare``, ``bust``, ``replay``, ``stationary`` (and plug-ins); ``ghostbusters
  play`` and ``snapshot`` dispatch through each entry's ``launch`` and ``snapshot``, and
  build their parsers from each entry's ``arguments``. Each is a
  :class:`~ghostbusters.display.window_base.BoardWindow` with its own key table (``KEYS``:
  dispatch and the H help come from it), drawing through the one frame renderer
  (:mod:`ghostbusters.display.render`), so what a window shows is what ``--record`` and
  ``snapshot`` write.
- :func:`key_table` -- a view's (keys, action) rows, as its help shows them.
- :func:`open_screen` -- the display window, or :class:`NoDisplayError` (one line, exit 2).
- :func:`run_loop` -- the interactive loop for any view: events, the clock, drawing, and the
  view's ``close()`` (records and animations are written) however the loop ends, after the
  window has gone (Q closes it at once, whatever is left to write).
"""

from __future__ import annotations

import os
import sys
from typing import Any

from ghostbusters.errors import GhostbustersError
from ghostbusters.registry import Registry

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
    from ghostbusters.display.pygame_import import load_pygame  # the CLI reads VIEWS without it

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
    ``screen`` attribute and optionally ``close()`` (called however the loop ends, once the
    window is closed: nothing is drawn after the key that quits).
    :class:`NoDisplayError` (with ``hint``) if there is no display.
    """
    from ghostbusters.display.pygame_import import load_pygame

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
        pg.display.quit()  # the window first: what close() writes takes no visible time
        if window is not None and hasattr(window, "close"):
            window.close()
    return 0


#: The views by name (entry-point group ``ghostbusters.views``): each entry's target is its
#: window class, ``launch`` what ``ghostbusters play`` runs with the parsed arguments,
#: ``snapshot`` what ``ghostbusters snapshot`` runs and ``arguments`` the options the view
#: adds to both commands' parsers (command-line code, named lazily).
VIEWS = Registry("view", "ghostbusters.views")
for _name, _target, _help, _snapshot in (
    ("play", "ghostbusters.display.window:PlayWindow",
     "a hunt at the keys or under an agent, one pane", True),
    ("compare", "ghostbusters.display.window:CompareWindow",
     "one pane per inference module on the same game (--compare)", False),
    ("bust", "ghostbusters.display.bust:BustWindow",
     "the lecture's click-to-sense HMM (--mode bust)", True),
    ("replay", "ghostbusters.display.replay_view:ReplayWindow",
     "step through a game record: filtered, smoothed, Viterbi (--replay)", True),
    ("stationary", "ghostbusters.display.stationary_view:StationaryWindow",
     "a ghost model's stationary distribution on a map (--stationary)", True),
):
    _launcher = "play" if _name == "compare" else _name
    VIEWS.register(_name, _target, help=_help,
                   launch=f"ghostbusters.commands.play:launch_{_launcher}",
                   snapshot=f"ghostbusters.commands.play:snapshot_{_name}" if _snapshot else None,
                   arguments=f"ghostbusters.commands.play:arguments_{_name}")


def register_view(cls: Any = None, **capabilities: Any) -> Any:
    """A class decorator: ``cls`` is the view named ``cls.name`` (``launch=`` and ``snapshot=``
    as in :class:`~ghostbusters.registry.Entry`); ``@register_view`` or
    ``@register_view(launch=...)``."""
    return VIEWS.add(cls, **capabilities)


def views() -> dict[str, Any]:
    """Every registered view's class, by name (their modules imported)."""
    return {entry.name: VIEWS.get(entry.name) for entry in VIEWS.entries()}


def key_table(view: str) -> list[tuple[str, str]]:
    """The (keys, what they do) rows of the view named ``view``."""
    return [(k.label, k.action) for k in views()[view].KEYS if k.label]
