"""The ASGI app of ``ghostbusters serve``: the page, its files and the ``/ws`` websocket.

- :func:`load_web` -- Starlette and uvicorn, or a one-line error naming the ``web`` extra.
- :class:`Settings` -- what the server plays (a view maker, the seed) and its bounds.
- :class:`Server` -- what one app holds: the settings, the sessions, the worker thread;
  :meth:`Server.renew` starts a new game in a session (a classroom's "next game").
- :func:`create_app` -- the Starlette app: ``/`` the page, ``/static/NAME`` its files (a fixed
  list, read from this package), ``/ws`` a session per connection (:func:`session_socket`),
  and ``extra_routes`` (a classroom's). ``observer`` and ``setup_for`` go to the
  :class:`~ghostbusters.web.session.SessionManager`.
- :func:`serve` -- run the app under uvicorn on ``host:port`` (port 0: a free one), printing
  the URL.

A connection: the page's first message is ``hello`` (a token resumes that session, a new one
is made otherwise, if there is room); then every message is checked
(:func:`~ghostbusters.web.protocol.parse`) and applied to the session's view, and the new state
and frame are sent back. A message that breaks the protocol, or more than ``rate`` a second
(after a burst), closes that connection with the reason and the server logs one line; the
session stays, for a reload. All view work runs on one worker thread (pygame is not
thread-safe) and PNG encoding on two more (zlib lets go of the GIL), so the event loop only
moves bytes and a bad or slow page holds up no other.
"""

from __future__ import annotations

import asyncio
import logging
import socket
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import asynccontextmanager
from dataclasses import dataclass
from functools import partial
from importlib import resources
from pathlib import Path
from typing import Any

from ghostbusters.display.png import encode_rgb
from ghostbusters.errors import GhostbustersError
from ghostbusters.files import read_capped
from ghostbusters.web import protocol
from ghostbusters.web.protocol import ProtocolError
from ghostbusters.web.session import GameSetup, Session, SessionManager, SessionsFullError, ViewMaker

log = logging.getLogger("ghostbusters.web")

#: The page's files (nothing else is served): name -> media type.
STATIC = {"index.html": "text/html; charset=utf-8", "app.js": "text/javascript; charset=utf-8",
          "app.css": "text/css; charset=utf-8"}
#: The page may load only its own files and talk only to its own server.
HEADERS = {"Content-Security-Policy": "default-src 'self'; img-src 'self' blob: data:; "
                                      "connect-src 'self'; frame-ancestors 'none'",
           "X-Content-Type-Options": "nosniff", "Cache-Control": "no-cache",
           "Referrer-Policy": "no-referrer"}
#: The largest websocket frame uvicorn reads at all (the protocol's limit is far lower).
TRANSPORT_MAX = 64 * 1024
#: Threads that encode frames as PNG (zlib runs without the GIL).
ENCODERS = 2
#: How often a view with a clock is ticked at most (frames a second).
MAX_TICK_RATE = 30.0
#: Seconds a stopping server waits for its open tabs before closing them.
SHUTDOWN_GRACE = 3.0


def load_web() -> tuple[Any, Any]:
    """``(starlette, uvicorn)``; a one-line error naming the extra if either is missing."""
    try:
        import starlette
        import uvicorn
    except ImportError as exc:
        raise GhostbustersError(f"`ghostbusters serve` needs the web extra ({exc.name} is "
                                "missing): pip install 'ghostbusters[web]'") from None
    return starlette, uvicorn


@dataclass
class Settings:
    """What ``ghostbusters serve`` plays and its bounds.

    ``make_view(setup, screen)`` builds a session's view; ``seed`` is every new session's
    (unless ``setup_for`` says otherwise); at most ``max_sessions`` at once, each ended after
    ``idle_timeout`` seconds without a message; a page's message at most ``max_message``
    bytes, at most ``rate`` a second after a burst of ``burst``.
    """

    make_view: ViewMaker
    seed: int = 0
    max_sessions: int = 64
    idle_timeout: float = 900.0
    max_message: int = protocol.DEFAULT_MAX_MESSAGE
    rate: float = 60.0
    burst: int = 120
    title: str = "ghostbusters"


class Flood:
    """A token bucket: ``rate`` messages a second, ``burst`` at once."""

    def __init__(self, rate: float, burst: int, clock: Callable[[], float]) -> None:
        self.rate, self.burst, self.clock = rate, float(burst), clock
        self.tokens, self.at = float(burst), clock()

    def take(self) -> bool:
        now = self.clock()
        self.tokens = min(self.burst, self.tokens + (now - self.at) * self.rate)
        self.at = now
        if self.tokens < 1.0:
            return False
        self.tokens -= 1.0
        return True


def static_bytes(name: str) -> bytes:
    """One of the page's files, from this package (they are small: at most 1 MiB)."""
    return read_capped(Path(str(resources.files("ghostbusters.web"))) / "static" / name, 1 << 20,
                       "the page's file")


def _peer(websocket: Any) -> str:
    client = websocket.client
    return f"{client.host}:{client.port}" if client else "a client"


def _origin_ok(websocket: Any) -> bool:
    """A browser's connection comes from a page of this server (no other site's page may
    drive a session); a client that sends no Origin (not a browser) is let in."""
    origin = websocket.headers.get("origin")
    if origin is None:
        return True
    host = websocket.headers.get("host", "")
    return origin.split("://", 1)[-1] == host


class Server:
    """The state one app holds: the settings, the sessions and the worker thread."""

    def __init__(self, settings: Settings, observer: Any = None,
                 setup_for: Callable[[str, str], GameSetup] | None = None) -> None:
        self.settings = settings
        self.manager = SessionManager(settings.make_view, settings.seed, settings.max_sessions,
                                      settings.idle_timeout, observer, setup_for)
        self.worker: ThreadPoolExecutor | None = None
        self.encoder: ThreadPoolExecutor | None = None

    async def run(self, fn: Callable[..., Any], *args: Any) -> Any:
        """``fn(*args)`` on the worker thread (every call that touches a view or pygame)."""
        if self.worker is None:
            self.worker = ThreadPoolExecutor(1, thread_name_prefix="ghostbusters-view")
            await asyncio.get_running_loop().run_in_executor(self.worker, _start_pygame)
        return await asyncio.get_running_loop().run_in_executor(self.worker, fn, *args)

    async def renew(self, token: str, setup: GameSetup) -> bool:
        """Start a new game for ``setup`` in the session of ``token`` (a classroom's "next
        game"), and send its page the new state and frame; False if there is no such session."""
        session = self.manager.find(token)
        if session is None:
            return False
        work = partial(session.renew, setup, self.manager.make_view)
        conn = session.connection
        if conn is not None:
            await conn.push(work, session)
        else:
            self.manager.heard(session, (await self.run(work))[0])
        return True

    async def encode(self, rgb: Any) -> bytes:
        """``rgb`` as PNG bytes, on the encoder threads."""
        if self.encoder is None:
            self.encoder = ThreadPoolExecutor(ENCODERS, thread_name_prefix="ghostbusters-png")
        return await asyncio.get_running_loop().run_in_executor(self.encoder, encode_rgb, rgb)

    def close(self) -> None:
        for pool in (self.worker, self.encoder):
            if pool is not None:
                pool.shutdown(wait=False, cancel_futures=True)
        self.worker = self.encoder = None

    async def reap_forever(self) -> None:
        """End idle sessions, closing their pages' connections, every few seconds."""
        every = max(0.05, min(5.0, self.settings.idle_timeout / 4))
        while True:
            await asyncio.sleep(every)
            for session in self.manager.reap():
                await _end(session, "idle for too long")


def _start_pygame() -> None:
    """pygame's display module on the dummy driver (key names need it; nothing is shown)."""
    import os

    from ghostbusters.display.pygame_import import load_pygame

    os.environ["SDL_VIDEODRIVER"] = "dummy"  # a server draws off-screen only
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    pg = load_pygame()
    if not pg.display.get_init():
        pg.display.init()


async def _end(session: Session, why: str) -> None:
    """Tell the page of ``session`` it is over and close its connection."""
    conn, session.connection = session.connection, None
    if conn is not None:
        await conn.bye(why)


class Connection:
    """One page's websocket (see the module docstring)."""

    def __init__(self, server: Server, websocket: Any) -> None:
        self.server = server
        self.ws = websocket
        self.peer = _peer(websocket)
        self.closed = False
        self.lock = asyncio.Lock()  # a frame's state and its PNG go out together
        loop = asyncio.get_running_loop()
        self.flood = Flood(server.settings.rate, server.settings.burst, loop.time)

    async def push(self, work: Callable[[], tuple[dict[str, Any], Any] | None],
                   session: Session) -> dict[str, Any] | None:
        """Run ``work`` (a ``session``'s step, giving its state and new frame's pixels, or
        ``None``: nothing to send) on the view's thread, tell the observer (before the page:
        a classroom has stored a finished game before its student sees the end, and hears
        it even if the page has gone), encode the frame as PNG on another thread (zlib lets
        go of the GIL: the two cores share the work) and send both; one at a time, so the
        page gets states and frames in the order they were made. The state, if any."""
        async with self.lock:
            made = await self.server.run(work)
            if made is None:
                return None
            state, rgb = made
            self.server.manager.heard(session, state)
            if self.closed:
                return None
            png = None if rgb is None else await self.server.encode(rgb)
            # Says whether a frame follows (else the page's canvas shows this state already).
            await self.ws.send_text(protocol.dumps({**state, "frame": png is not None}))
            if png is not None:
                await self.ws.send_bytes(png)
            return state

    async def close(self, code: int, reason: str) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            await self.ws.close(code=code, reason=reason[:120])
        except Exception:  # noqa: BLE001 - the page may be gone already
            pass

    async def bye(self, why: str) -> None:
        try:
            async with self.lock:
                if not self.closed:
                    await self.ws.send_text(protocol.dumps({"kind": "bye", "reason": why}))
        except Exception:  # noqa: BLE001 - gone already
            pass
        await self.close(protocol.NORMAL, why)

    async def receive(self) -> dict[str, Any] | None:
        """The next checked message; ``None`` when the page has gone."""
        message = await self.ws.receive()
        if message["type"] == "websocket.disconnect":
            return None
        if not self.flood.take():
            raise ProtocolError(f"too many messages (over {self.server.settings.rate:g} a second)")
        raw = message.get("text")
        if raw is None:
            raw = message.get("bytes")
        return protocol.parse(raw, self.server.settings.max_message)


async def session_socket(websocket: Any) -> None:
    """The ``/ws`` endpoint: one page's session (see the module docstring)."""
    server: Server = websocket.app.state.server
    if not _origin_ok(websocket):
        log.warning("refused %s: a page of another site (Origin %s)", _peer(websocket),
                    websocket.headers.get("origin", "")[:80])
        await websocket.close(code=protocol.POLICY, reason="cross-origin")
        return
    await websocket.accept()
    conn = Connection(server, websocket)
    session: Session | None = None
    ticker: asyncio.Task[None] | None = None
    try:
        hello = await conn.receive()
        if hello is None:
            return
        if hello["kind"] != "hello":
            raise ProtocolError("the first message must be hello")
        session = await _join(server, conn, hello)
        if session is None:
            return
        if session.moves_by_itself:
            ticker = asyncio.create_task(_tick(conn, session))
        # Messages are read (and counted against the rate) as they arrive and applied in
        # batches: a burst of presses costs one frame, and a flood is seen when it comes.
        inbox: asyncio.Queue[Any] = asyncio.Queue()
        reader = asyncio.create_task(_read(conn, inbox))
        try:
            while True:
                batch = [await inbox.get()]
                while not inbox.empty() and batch[-1] is not None:
                    batch.append(inbox.get_nowait())
                if isinstance(batch[-1], BaseException):
                    raise batch[-1]
                messages = [m for m in batch if m is not None]
                if messages:
                    session.touch()
                    await conn.push(partial(session.step, messages), session)
                if batch[-1] is None or conn.closed:
                    break
                if session.ended:
                    server.manager.drop(session.token)
                    await _end(session, "you quit (Q); reload the page for a new game")
                    break
        finally:
            reader.cancel()
    except ProtocolError as exc:
        log.warning("closed %s: %s", conn.peer, exc)
        await conn.close(exc.code, str(exc))
    except Exception as exc:  # noqa: BLE001 - the page went away mid-send, or a view failed
        if not _gone(exc):
            log.warning("closed %s: %s: %s", conn.peer, type(exc).__name__,
                        str(exc).splitlines()[0] if str(exc) else "")
            await conn.close(1011, "server error")
    finally:
        if ticker is not None:
            ticker.cancel()
        if session is not None and session.connection is conn:
            session.connection = None
        conn.closed = True


def _gone(exc: BaseException) -> bool:
    """The page closed the connection (not worth a line in the log)."""
    from starlette.websockets import WebSocketDisconnect

    return isinstance(exc, (WebSocketDisconnect, ConnectionError)) or \
        type(exc).__name__ in ("ClientDisconnected", "ConnectionClosed", "ConnectionClosedOK",
                               "ConnectionClosedError")


async def _join(server: Server, conn: Connection, hello: dict[str, Any]) -> Session | None:
    """The session ``hello`` resumes, or a new one; ``None`` (the page told why) if full."""
    manager = server.manager
    session = manager.find(hello["token"])
    if session is None:
        for idle in manager.reap():  # room for the newcomer; their pages are told and closed
            await _end(idle, "idle for too long")
        try:
            token = manager.reserve()
        except SessionsFullError as exc:
            log.warning("refused %s: %s", conn.peer, exc)
            await conn.bye(str(exc))
            return None
        try:
            name = hello["name"].strip()
            session = await server.run(manager.create, token, name, manager.setup_for(token, name))
        finally:
            manager.release()
        manager.add(session)
        resumed = False
    else:
        resumed = True
        if session.connection is not None:  # the same tab reloaded, or a copy of it
            await _end(session, "this game was opened in another tab")
    session.connection = conn
    session.touch()
    await conn.ws.send_text(protocol.dumps({
        "kind": "welcome", "token": session.token, "resumed": resumed, "view": session.view.name,
        "name": session.name, "keys": session.key_table()}))
    await conn.push(session.resend, session)
    return session


async def _read(conn: Connection, inbox: asyncio.Queue[Any]) -> None:
    """Put the page's checked messages in ``inbox``; then ``None`` (the page went away) or
    the :class:`ProtocolError` that ends the connection."""
    try:
        while True:
            message = await conn.receive()
            if message is not None and message["kind"] == "hello":
                raise ProtocolError("hello twice")
            inbox.put_nowait(message)
            if message is None:
                return
    except ProtocolError as exc:
        inbox.put_nowait(exc)
    except Exception:  # noqa: BLE001 - the page went away
        inbox.put_nowait(None)


async def _tick(conn: Connection, session: Session) -> None:
    """Run the view's clock (an agent's turns, a replay's play) while the page is connected."""
    loop = asyncio.get_running_loop()
    at = loop.time()
    while not conn.closed:
        fps = max(1.0, min(MAX_TICK_RATE, float(getattr(session.view, "fps", 1.0) or 1.0)))
        await asyncio.sleep(1.0 / fps)
        now = loop.time()
        await conn.push(partial(session.tick_update, now - at), session)
        at = now


def create_app(settings: Settings, extra_routes: Sequence[Any] = (), observer: Any = None,
               setup_for: Callable[[str, str], GameSetup] | None = None) -> Any:
    """The Starlette app (see the module docstring); ``app.state.server`` is its
    :class:`Server` (``.manager``: the sessions)."""
    load_web()
    from starlette.applications import Starlette
    from starlette.requests import Request
    from starlette.responses import Response
    from starlette.routing import Route, WebSocketRoute

    server = Server(settings, observer, setup_for)
    files = {name: static_bytes(name) for name in STATIC}  # read once, served from memory

    async def page(request: Request) -> Response:
        return Response(files["index.html"], media_type=STATIC["index.html"], headers=HEADERS)

    async def static(request: Request) -> Response:
        name = request.path_params["name"]
        if name not in STATIC or name == "index.html":
            return Response("not found", status_code=404, media_type="text/plain")
        return Response(files[name], media_type=STATIC[name], headers=HEADERS)

    @asynccontextmanager
    async def lifespan(app: Any) -> Any:
        reaper = asyncio.create_task(server.reap_forever())
        try:
            yield
        finally:
            reaper.cancel()
            server.close()

    async def no_icon(request: Request) -> Response:
        return Response(status_code=204)

    routes = [Route("/", page), Route("/static/{name}", static), Route("/favicon.ico", no_icon),
              WebSocketRoute("/ws", session_socket), *extra_routes]
    app = Starlette(routes=routes, lifespan=lifespan)
    app.state.server = server
    return app


def bind(host: str, port: int) -> socket.socket:
    """A listening socket on ``host:port`` (0: a free port); one-line error if taken."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise GhostbustersError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None
    sock.listen(128)
    sock.set_inheritable(True)
    return sock


def url_of(sock: socket.socket, host: str) -> str:
    port = sock.getsockname()[1]
    shown = "127.0.0.1" if host in ("0.0.0.0", "") else f"[{host}]" if ":" in host else host
    return f"http://{shown}:{port}/"


def serve(app: Any, host: str = "127.0.0.1", port: int = 0, announce: Callable[[str], None] | None = None,
          sock: socket.socket | None = None) -> int:
    """Serve ``app`` until interrupted; ``announce(url)`` once listening (default: print it)."""
    _, uvicorn = load_web()
    sock = sock or bind(host, port)
    url = url_of(sock, host)
    (announce or (lambda u: print(f"serving on {u}  (Ctrl+C stops)", flush=True)))(url)
    # A stop (Ctrl+C, SIGTERM) waits at most SHUTDOWN_GRACE for open tabs' work: a class's
    # finished games are stored as they end, so nothing finished is lost.
    config = uvicorn.Config(app, log_level="warning", ws_max_size=TRANSPORT_MAX,
                            ws_ping_interval=20.0, ws_ping_timeout=20.0, lifespan="on",
                            access_log=False, timeout_graceful_shutdown=SHUTDOWN_GRACE)
    uvicorn.Server(config).run(sockets=[sock])
    return 0


def log_to_stderr() -> None:
    """The server's one-line log messages on stderr."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("ghostbusters serve: %(message)s"))
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    log.propagate = False
