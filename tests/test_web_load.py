"""A classroom under load, small enough for CI: 50 websocket clients at once against a real
server process, with a client sending garbage, one flooding and one leaving mid-move. Nothing
is lost (every move answered, every finished game stored) and the misbehaving clients affect
no other session. No timing is asserted here; the 200-client figures are in docs/classroom.md
(``GB_LOAD_CLIENTS=200 python tests/class_load.py``)."""

from __future__ import annotations

import asyncio
import os
import signal

import pytest

pytest.importorskip("starlette", reason="the web extra (starlette) is not installed")
pytest.importorskip("websockets", reason="the websockets client is not installed")

from class_load import crowd, play, proc_stats, start_class  # noqa: E402

CLIENTS = int(os.environ.get("GB_LOAD_CLIENTS_CI", "50"))
MOVES = 3  # the server's --max-moves: each client plays its game to the end


def test_many_clients_lose_nothing_and_bad_ones_touch_no_other(tmp_path):
    server = start_class("load", tmp_path, "--max-sessions", str(CLIENTS + 10), max_moves=MOVES,
                         seed=3)
    try:
        seen = asyncio.run(crowd(server.ws_url, CLIENTS, MOVES))
        players = seen["players"]
        # every key press answered by a state, every game played to its end
        assert [p.answered for p in players] == [p.sent for p in players]
        assert all(p.over for p in players) and all(p.result["moves"] == MOVES for p in players)
        # one seeded game for the whole class: the same game for every student who made the
        # same moves (the moves depend on the client's number mod 4 only)
        by_moves: dict[int, set] = {}
        for i, p in enumerate(players):
            by_moves.setdefault(i % 4, set()).add((p.result["score"], p.result["captured"]))
        assert all(len(v) == 1 for v in by_moves.values()), by_moves
        garbage_reason, flood_reason, _ = seen["bad"]
        assert garbage_reason == "a message that is not JSON"
        # closed for flooding (or, on a loaded machine, for not answering the server's
        # pings while it flooded), or served at the pace of the others: whichever, it held up
        # no one (asserted above) and it was not left hanging
        assert flood_reason.startswith("too many messages") or \
            flood_reason in ("all answered", "keepalive ping timeout"), flood_reason
        # every finished game stored, none of the others
        status, live = server.get("/class/state")
        assert status == 200
        assert sorted(r["student"] for r in live["results"]) == [p.name for p in players]
        names = {s["name"]: s for s in live["students"]}
        assert {"garbage", "flood", "dropper"} <= set(names)
        assert all(names[n]["finished"] == 0 for n in ("garbage", "flood", "dropper"))
        # the server is alive and well after all that: a new student plays to the end
        late = asyncio.run(play(server.ws_url, "late", MOVES))
        assert late.over and late.answered == late.sent
        assert server.proc.poll() is None and proc_stats(server.proc.pid)["cpu_s"] > 0
    finally:
        server.kill(signal.SIGTERM)
