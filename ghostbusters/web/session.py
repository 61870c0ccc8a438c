"""A browser tab's game: the pygame view itself, off-screen, driven by a page's messages.

- :class:`GameSetup` -- what a new session plays: the seed, and options for the view maker
  (a classroom's choice of map, say; ``None``: the server's command line).
- :class:`Session` -- one tab's view (a :class:`~ghostbusters.display.window_base.BoardWindow`:
  play, compare, bust, replay, stationary) drawing on its own off-screen Surface. A page's
  key is posted to the view as the pygame ``KEYDOWN`` its window would get, a click as the
  mouse events, a resize as ``VIDEORESIZE``: the view's own ``handle`` dispatches them
  through its key table and click handler, so the page has the window's keys, help, speed,
  camera and live controls, and :meth:`Session.frame` is the frame its one renderer drew
  (PNG bytes: the canvas's pixels are the window's by construction; :meth:`Session.update`
  gives the pixels, for the app to encode). :meth:`Session.state`
  is the small JSON the page shows and an observer hears: turn, score, readings, the result.
- :class:`SessionManager` -- the sessions by token: at most ``max_sessions``, each ended after
  ``idle_timeout`` seconds without a message; an optional observer hears ``on_join(token,
  name)``, ``on_turn(token, state)`` and ``on_game_end(token, result)``.

Views are not thread-safe and pygame is not either: the app calls every method that touches
a view from one worker thread (:mod:`ghostbusters.web.app`), the manager's from the event loop.
"""

from __future__ import annotations

import hashlib
import logging
import secrets
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from ghostbusters.display.png import encode_rgb
from ghostbusters.display.pygame_import import load_pygame
from ghostbusters.display.render import surface_rgb
from ghostbusters.display.window_base import WHEEL_ZOOM, BoardWindow
from ghostbusters.errors import GhostbustersError

log = logging.getLogger("ghostbusters.web")


@dataclass(frozen=True)
class GameSetup:
    """What a new session plays: ``seed``, and ``options`` its view maker understands."""

    seed: int
    options: Any = None


#: Builds a session's view for a setup, drawing on ``screen`` (its size is set afterwards).
ViewMaker = Callable[[GameSetup, Any], BoardWindow]


class Observer(Protocol):
    """Hears every session (a classroom's live view); each method may be left out."""

    def on_join(self, token: str, name: str) -> None: ...

    def on_turn(self, token: str, state: dict[str, Any]) -> None: ...

    def on_game_end(self, token: str, result: dict[str, Any]) -> None: ...


class SessionsFullError(GhostbustersError):
    """No room for another session."""


def result_of(view: Any) -> dict[str, Any] | None:
    """How the view's game ended (``None``: it has not, or nothing ends there)."""
    match = getattr(view, "match", None)
    if match is not None:
        r = match.result
        if r is None:
            return None
        result = {"won": r.won, "score": r.score, "moves": r.moves, "captured": r.captured,
                  "ghosts": r.ghosts, "seed": r.seed}
    else:
        game = getattr(view, "game", None)
        if game is None or not game.over:
            return None
        result = {"won": bool(game.won), "score": int(game.score), "turns": int(game.turn),
                  "readings": int(game.readings_taken), "misses": int(game.wrong_busts),
                  "captured": int(game.busted.sum()), "ghosts": int(game.busted.size),
                  "seed": game.seed}
    result["text"] = view.final_score()
    return result


def seed_of(view: Any) -> int | None:
    game = getattr(view, "match", None) or getattr(view, "game", None)
    return getattr(game, "seed", None)


def beliefs_digest(frames: list[Any]) -> str:
    """SHA-256 of every pane's beliefs as float64 (what a test compares with the engine's)."""
    h = hashlib.sha256()
    for f in frames:
        h.update(np.ascontiguousarray(f.beliefs, dtype=np.float64).tobytes())
    return h.hexdigest()


def _reading(value: Any) -> Any:
    if value is None or isinstance(value, str):
        return value
    return int(value)


class Session:
    """One tab's view and what it last sent (see the module docstring)."""

    def __init__(self, token: str, name: str, setup: GameSetup, make_view: ViewMaker,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.pg = load_pygame()
        self.token = token
        self.name = name
        self.clock = clock
        self.last_seen = clock()
        self.connection: Any = None  # the page's connection, while one is open
        self.ended = ""  # why the session is over (the player quit), once it is
        self._last_key: tuple[Any, ...] | None = None
        self._reported_end: dict[str, Any] | None = None
        self._build(setup, make_view)

    def _build(self, setup: GameSetup, make_view: ViewMaker) -> None:
        self.setup = setup
        self.view: Any = make_view(setup, self.pg.Surface((1, 1)))
        self.view.offscreen = False  # drawn as in a window: its hint, its camera
        self.view.screen = self.pg.Surface(self.view.size)
        self._last_frame: np.ndarray | None = None

    def renew(self, setup: GameSetup, make_view: ViewMaker) -> tuple[dict[str, Any], np.ndarray]:
        """A new game for this tab (a classroom's "next game"): the view built again for
        ``setup``; the state and the frame to send."""
        self._build(setup, make_view)
        return self.resend()

    @property
    def moves_by_itself(self) -> bool:
        """True if the view has a clock (an agent, a replay's play): the app ticks it."""
        return type(self.view).tick is not BoardWindow.tick

    def touch(self) -> None:
        self.last_seen = self.clock()

    # -- input (the worker thread) ----------------------------------------------------------

    def apply(self, message: dict[str, Any]) -> None:
        """Post a checked page message (:mod:`~ghostbusters.web.protocol`) to the view."""
        pg, view, kind = self.pg, self.view, message["kind"]
        if kind == "key":
            try:
                code = pg.key.key_code(message["name"])
            except ValueError:  # a key pygame has no name for: its character, if typed
                if not message["char"]:
                    return
                code = pg.K_UNKNOWN
            view.handle(pg.event.Event(pg.KEYDOWN, key=code, unicode=message["char"],
                                       mod=pg.KMOD_SHIFT if message["shift"] else 0))
        elif kind == "mouse":
            pos, button = (message["x"], message["y"]), message["button"]
            if message["action"] == "down":
                view.handle(pg.event.Event(pg.MOUSEBUTTONDOWN, pos=pos, button=button))
            elif message["action"] == "move":
                buttons = tuple(int(button == b) for b in (1, 2, 3))
                view.handle(pg.event.Event(pg.MOUSEMOTION, pos=pos, buttons=buttons))
            else:
                if message["shift"] and button == 1 and not getattr(view, "_dragged", True):
                    self._arm()
                view.handle(pg.event.Event(pg.MOUSEBUTTONUP, pos=pos, button=button))
        elif kind == "wheel":
            if message["dy"]:
                view.touched = True
                view.zoom(WHEEL_ZOOM ** message["dy"], (message["x"], message["y"]))
        elif kind == "resize":
            w, h = message["w"], message["h"]
            view.handle(pg.event.Event(pg.VIDEORESIZE, w=w, h=h, size=(w, h)))
            view.screen = pg.Surface((w, h))
        if not view.running:
            self.ended = "quit"

    def _arm(self) -> None:
        """A shift-click: the view's key that arms a bust first (bust mode's B), if it has one."""
        for key in self.view.KEYS:
            if key.method == "arm" and key.names and not getattr(self.view, "armed", False):
                self.view.key(key.names[0])
                return

    def step(self, messages: list[dict[str, Any]]) -> tuple[dict[str, Any], np.ndarray | None]:
        """Apply ``messages`` in order; then :meth:`update`."""
        for message in messages:
            self.apply(message)
            if self.ended:
                break
        return self.update()

    def tick_update(self, seconds: float) -> tuple[dict[str, Any], np.ndarray | None] | None:
        """Let ``seconds`` pass on the view's clock; :meth:`update` if it moved, else ``None``."""
        return self.update() if self.view.tick(seconds) else None

    # -- output (the worker thread) ---------------------------------------------------------

    def state(self) -> dict[str, Any]:
        """The page's JSON state now (see :mod:`~ghostbusters.web.protocol`)."""
        view = self.view
        frames = view.shown_frames()
        first = frames[0]
        result = result_of(view)
        return {"kind": "state", "view": view.name, "seed": seed_of(view),
                "turn": int(first.turn) if first.turn is not None else None,
                "score": int(first.score) if first.score is not None else None,
                "readings": [_reading(r) for r in first.readings],
                "over": result is not None, "result": result,
                "beliefs": beliefs_digest(frames), "help": bool(view.help),
                "size": list(view.screen.get_size()), "ended": self.ended}

    def frame(self) -> bytes:
        """The view drawn now, as PNG bytes."""
        return encode_rgb(self.pixels())

    def pixels(self) -> np.ndarray:
        """The view drawn now, as an ``(H, W, 3)`` array (what :meth:`frame` encodes)."""
        return surface_rgb(self.view.draw())

    def update(self) -> tuple[dict[str, Any], np.ndarray | None]:
        """The state, and the frame's pixels if they differ from the last ones made (else
        ``None``); the app encodes them as PNG off the view's thread (zlib lets go of the GIL)."""
        state = self.state()
        rgb = self.pixels()
        if self._last_frame is not None and np.array_equal(rgb, self._last_frame):
            return state, None
        self._last_frame = rgb
        return state, rgb

    def resend(self) -> tuple[dict[str, Any], np.ndarray]:
        """The state and the frame's pixels, for a page that (re)connects."""
        state, _ = self.update()
        assert self._last_frame is not None  # update() made one
        return state, self._last_frame

    def key_table(self) -> list[dict[str, Any]]:
        """The view's key table for the page's buttons: each row's label, what it does, the
        pygame key names and typed characters it answers to, the view's method it calls."""
        return [{"label": k.label, "action": k.action, "names": list(k.names),
                 "chars": list(k.chars), "method": k.method} for k in self.view.KEYS]

    # -- the observer (the event loop) ------------------------------------------------------

    def news(self, state: dict[str, Any]) -> tuple[bool, dict[str, Any] | None]:
        """Whether ``state`` is a new turn for the observer, and the result of a game that
        ended since the last call (once per game)."""
        key = (state["seed"], state["turn"], state["score"])
        turn = key != self._last_key
        self._last_key = key
        result = state["result"]
        if result is None:
            self._reported_end = None
            return turn, None
        if self._reported_end == result:
            return turn, None
        self._reported_end = result
        return turn, result


class SessionManager:
    """The sessions by token (see the module docstring).

    ``setup_for(token, name)`` gives a new session's :class:`GameSetup` (default: ``seed``
    with no options); ``observer`` hears joins, turns and game ends.
    """

    def __init__(self, make_view: ViewMaker, seed: int = 0, max_sessions: int = 64,
                 idle_timeout: float = 900.0, observer: Any = None,
                 setup_for: Callable[[str, str], GameSetup] | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.make_view = make_view
        self.seed = seed
        self.max_sessions = max_sessions
        self.idle_timeout = idle_timeout
        self.observer = observer
        self.setup_for = setup_for or (lambda token, name: GameSetup(self.seed))
        self.clock = clock
        self.sessions: dict[str, Session] = {}
        self.pending = 0  # tokens reserved whose sessions are being built

    def __len__(self) -> int:
        return len(self.sessions)

    def find(self, token: str | None) -> Session | None:
        """The live session of ``token``, if any."""
        return self.sessions.get(token) if token else None

    def new_token(self) -> str:
        return secrets.token_urlsafe(18)

    def reserve(self) -> str:
        """A token for a new session; :class:`SessionsFullError` if there is no room (the caller
        ends the idle sessions first, with their pages: :meth:`reap`)."""
        if len(self.sessions) + self.pending >= self.max_sessions:
            raise SessionsFullError(f"the server is full ({self.max_sessions} sessions); try later")
        self.pending += 1
        return self.new_token()

    def release(self) -> None:
        """A reserved token's session was added, or will never be."""
        self.pending = max(0, self.pending - 1)

    def create(self, token: str, name: str, setup: GameSetup) -> Session:
        """A new session for ``token`` playing ``setup`` (from :attr:`setup_for`, called on
        the event loop); call this on the worker thread: it builds a view."""
        return Session(token, name, setup, self.make_view, self.clock)

    def add(self, session: Session) -> None:
        """Keep ``session`` and tell the observer (the event loop)."""
        self.sessions[session.token] = session
        self._call("on_join", session.token, session.name)

    def drop(self, token: str) -> Session | None:
        """Forget ``token``'s session (the player quit, or it was idle) and tell the observer."""
        session = self.sessions.pop(token, None)
        if session is not None:
            self._call("on_leave", token)
        return session

    def idle(self) -> list[Session]:
        """The sessions with no message for ``idle_timeout`` seconds."""
        now = self.clock()
        return [s for s in self.sessions.values() if now - s.last_seen > self.idle_timeout]

    def reap(self) -> list[Session]:
        """End the idle sessions; the ones ended (their connections are the caller's to close)."""
        gone = self.idle()
        for s in gone:
            self.drop(s.token)
        return gone

    def heard(self, session: Session, state: dict[str, Any]) -> None:
        """Tell the observer what ``state`` says that is new (the event loop)."""
        if self.observer is None:
            return
        turn, result = session.news(state)
        if turn:
            self._call("on_turn", session.token, state)
        if result is not None:
            self._call("on_game_end", session.token, result)

    def _call(self, hook: str, *args: Any) -> None:
        """The observer's ``hook``; a failure there is logged in one line, the game goes on."""
        method = getattr(self.observer, hook, None)
        if method is None:
            return
        try:
            method(*args)
        except Exception as exc:  # noqa: BLE001 - an observer's bug must not end a game
            log.warning("the observer's %s failed: %s: %s", hook, type(exc).__name__,
                        str(exc).splitlines()[0] if str(exc) else "")
