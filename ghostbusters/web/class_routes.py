"""A classroom on the server: the instructor's routes, the join code's gate, "next game".

- :func:`class_routes` -- the routes a classroom adds to the app
  (:func:`~ghostbusters.web.app.create_app`'s ``extra_routes``): ``/class/instructor`` the
  instructor's page and ``/class/static/NAME`` its files (from this package only),
  ``/class/state`` the live view as JSON and ``/class/next`` (POST) the next game. Both of
  the last two want the instructor's token in the ``X-Class-Token`` header (the page keeps
  it in its URL's fragment, which no request carries), else 403.
- :class:`JoinGate` -- wraps the app: a websocket (``/ws``) must carry the class's join code
  (``/ws?join=CODE``, as the student URL's page passes it on), else it is refused (HTTP 403)
  and the server logs one line; nothing else changes.
- :func:`restart_sessions` -- every session starts the class's current game
  (:meth:`~ghostbusters.web.app.Server.renew`: the new frame pushed to its page).

A request's body is at most :data:`MAX_BODY` bytes of JSON ``{"setup": {...}, "seed": N|null}``;
anything else is a 400 with one line, and the setup's values are checked by
:meth:`~ghostbusters.web.classroom.Classroom.next_game` against the server's own choices.
"""

from __future__ import annotations

import json
import logging
from typing import Any
from urllib.parse import parse_qs

from ghostbusters.errors import GhostbustersError
from ghostbusters.web.app import HEADERS, static_bytes
from ghostbusters.web.classroom import SETUP_KEYS, Classroom

log = logging.getLogger("ghostbusters.web")

#: The instructor page's files: name -> media type.
STATIC = {"instructor.html": "text/html; charset=utf-8",
          "instructor.js": "text/javascript; charset=utf-8",
          "instructor.css": "text/css; charset=utf-8"}
MAX_BODY = 4096
TOKEN_HEADER = "x-class-token"


class JoinGate:
    """The ASGI app ``app``, its websockets open only to the join code (see the module docstring)."""

    def __init__(self, app: Any, room: Classroom) -> None:
        self.app, self.room = app, room
        self.state = app.state  # tests and callers reach the server as on the app itself

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] == "websocket":  # /ws, and any websocket route added later
            query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
            if not self.room.admits((query.get("join") or [""])[0]):
                client = scope.get("client") or ("a client", "")
                log.warning("refused %s:%s: no or a wrong join code", *client[:2])
                await receive()  # the websocket.connect event
                await send({"type": "websocket.close", "code": 1008, "reason": "wrong join code"})
                return
        await self.app(scope, receive, send)


async def restart_sessions(server: Any) -> int:
    """Every session plays the class's current game now, through the server's own
    :meth:`~ghostbusters.web.app.Server.renew` (the new frame pushed to its page); how many."""
    manager = server.manager
    count = 0
    for token, session in list(manager.sessions.items()):
        setup = manager.setup_for(token, session.name)  # on the event loop, as a join's
        try:
            count += bool(await server.renew(token, setup))
        except Exception as exc:  # noqa: BLE001 - that page has gone; the others go on
            log.warning("class: a tab missed the next game: %s", type(exc).__name__)
    return count


def _choice(body: bytes) -> tuple[dict[str, str], int | None]:
    """``/class/next``'s body checked: the setup's names and the seed (``None``: drawn)."""
    if len(body) > MAX_BODY:
        raise GhostbustersError(f"next game: a request over {MAX_BODY} bytes")
    try:
        data = json.loads(body or b"{}")
    except (ValueError, RecursionError):
        raise GhostbustersError("next game: the request is not JSON") from None
    if not isinstance(data, dict) or set(data) - {"setup", "seed"}:
        raise GhostbustersError("next game: the request is {\"setup\": {...}, \"seed\": N or null}")
    setup, seed = data.get("setup") or {}, data.get("seed")
    if not isinstance(setup, dict) or not all(k in SETUP_KEYS and isinstance(v, str) and len(v) <= 200
                                              for k, v in setup.items()):
        raise GhostbustersError(f"next game: setup takes names for {', '.join(SETUP_KEYS)}")
    if seed is not None and (type(seed) is not int or not 0 <= seed < 2**63):
        raise GhostbustersError("next game: a seed is a whole number >= 0")
    return setup, seed


def class_routes(room: Classroom) -> list[Any]:
    """The classroom's routes (see the module docstring)."""
    from starlette.requests import Request
    from starlette.responses import JSONResponse, Response
    from starlette.routing import Route

    def refused(request: Request) -> Response | None:
        if room.is_instructor(request.headers.get(TOKEN_HEADER)):
            return None
        return JSONResponse({"error": "not the instructor's token"}, status_code=403,
                            headers=HEADERS)

    async def page(request: Request) -> Response:
        return Response(static_bytes("instructor.html"), media_type=STATIC["instructor.html"],
                        headers=HEADERS)

    async def static(request: Request) -> Response:
        name = request.path_params["name"]
        if name not in STATIC:
            return Response("not found", status_code=404, media_type="text/plain")
        return Response(static_bytes(name), media_type=STATIC[name], headers=HEADERS)

    async def state(request: Request) -> Response:
        no = refused(request)
        if no is not None:
            return no
        return JSONResponse(room.live(), headers=HEADERS)

    async def next_game(request: Request) -> Response:
        no = refused(request)
        if no is not None:
            return no
        body = b""
        async for chunk in request.stream():
            body += chunk
            if len(body) > MAX_BODY:
                break
        try:
            game = room.next_game(*_choice(body))
        except GhostbustersError as exc:
            return JSONResponse({"error": str(exc)}, status_code=400, headers=HEADERS)
        restarted = await restart_sessions(request.app.state.server)
        log.info("class %s: game %d (seed %d) started for %d tab(s)", room.name, game.number,
                 game.seed, restarted)
        return JSONResponse({"game": game.number, "seed": game.seed, "restarted": restarted},
                            headers=HEADERS)

    return [Route("/class/instructor", page), Route("/class/static/{name}", static),
            Route("/class/state", state), Route("/class/next", next_game, methods=["POST"])]
