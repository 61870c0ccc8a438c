"""``ghostbusters serve``'s protocol: every page message checked against its schema, and a bad
one (garbage, oversize, a flood, an unknown kind) closes that connection only, with its reason
and one line in the server's log (ghostbusters/web/protocol.py, web/app.py)."""

from __future__ import annotations

import json
import logging
import time
import warnings

import pytest

pytest.importorskip("starlette", reason="the web extra (starlette) is not installed")
pytest.importorskip("httpx", reason="Starlette's test client needs httpx")

with warnings.catch_warnings():  # Starlette's note that a later client is coming
    warnings.simplefilter("ignore")
    from starlette.testclient import TestClient  # noqa: E402
from starlette.websockets import WebSocketDisconnect  # noqa: E402
from web_engine import MOVE_NAMES, greedy_game  # noqa: E402

from ghostbusters.cli import build_parser  # noqa: E402
from ghostbusters.commands.serve import build_app, settings_from  # noqa: E402
from ghostbusters.web import protocol  # noqa: E402
from ghostbusters.web.app import create_app  # noqa: E402
from ghostbusters.web.protocol import POLICY, TOO_BIG, ProtocolError, parse  # noqa: E402
from ghostbusters.web.session import GameSetup  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

HELLO = {"kind": "hello", "token": None, "name": "ann"}
RIGHT = {"kind": "key", "name": "right", "char": "", "shift": False}


def args_for(*argv: str):
    return build_parser().parse_args(["serve", *argv])


# -- the schema ---------------------------------------------------------------------------------

@pytest.mark.parametrize("raw, reason", [
    ("garbage", "not JSON"),
    ("[1, 2]", "not a JSON object"),
    ('{"kind": "launch", "path": "/etc/passwd"}', "unknown kind of message: 'launch'"),
    ('{"name": "up"}', "unknown kind"),
    ('{"kind": "key", "name": "up", "char": "", "shift": false, "spec": "x:y"}',
     "key: an unknown field 'spec'"),
    ('{"kind": "key", "name": "up", "char": ""}', "key: the field 'shift' is missing"),
    ('{"kind": "key", "name": "up", "char": "", "shift": 1}', "key.shift: not a bool"),
    ('{"kind": "mouse", "action": "up", "x": true, "y": 0, "button": 1, "shift": false}',
     "mouse.x: not a int"),
    ('{"kind": "mouse", "action": "up", "x": 1.5, "y": 0, "button": 1, "shift": false}',
     "mouse.x: not a int"),
    ('{"kind": "mouse", "action": "up", "x": 0, "y": 0, "button": 9, "shift": false}',
     "mouse.button: value outside 1..3"),
    ('{"kind": "mouse", "action": "drop", "x": 0, "y": 0, "button": 1, "shift": false}',
     "mouse.action: not one of down, move, up"),
    ('{"kind": "key", "name": "", "char": "", "shift": false}', "key.name: length outside 1..16"),
    ('{"kind": "key", "name": "up", "char": "ab", "shift": false}', "key.char: length outside 0..1"),
    ('{"kind": "key", "name": "u\\u0000", "char": "", "shift": false}', "unprintable"),
    ('{"kind": "wheel", "x": 0, "y": 0, "dy": NaN}', "not JSON"),
    ('{"kind": "resize", "w": 10, "h": 400}', "resize.w: value outside 100..16384"),
    ('{"kind": "hello", "token": 5, "name": ""}', "hello.token: not a str"),
])
def test_a_bad_message_is_refused_with_its_reason(raw, reason):
    with pytest.raises(ProtocolError, match=reason.replace("(", r"\(").replace(".", r"\.")) as err:
        parse(raw)
    assert err.value.code == POLICY


def test_the_size_and_the_kind_of_frame_are_bounded():
    with pytest.raises(ProtocolError, match="over 1024 bytes") as err:
        parse(json.dumps({**HELLO, "name": "x" * 2000}))
    assert err.value.code == TOO_BIG
    with pytest.raises(ProtocolError, match="over 64 bytes"):  # bytes, not characters
        parse('{"kind":"hello","token":null,"name":"' + "\u00e9" * 20 + '"}', max_bytes=64)
    with pytest.raises(ProtocolError, match="binary messages are not accepted"):
        parse(b"\x89PNG")


def test_good_messages_come_back_as_dicts():
    assert parse(json.dumps(HELLO)) == HELLO
    assert parse(json.dumps(RIGHT)) == RIGHT
    mouse = {"kind": "mouse", "action": "down", "x": 3, "y": 4, "button": 1, "shift": True}
    assert parse(json.dumps(mouse)) == mouse
    assert protocol.dumps({"a": [1, None]}) == '{"a":[1,null]}'


# -- connections --------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def app():
    return build_app(args_for("--seed", "3"))


def join(ws, token=None, name="ann"):
    ws.send_text(json.dumps({**HELLO, "token": token, "name": name}))
    welcome = json.loads(ws.receive_text())
    assert welcome["kind"] == "welcome"
    state = json.loads(ws.receive_text())
    assert state["kind"] == "state" and state["frame"] is True
    assert ws.receive_bytes().startswith(b"\x89PNG")
    return welcome, state


def press(ws, message=RIGHT):
    ws.send_text(json.dumps(message))
    state = json.loads(ws.receive_text())
    if state["frame"]:
        ws.receive_bytes()
    return state


def close_of(ws):
    while True:
        message = ws.receive()
        if message["type"] == "websocket.close":
            return message["code"], message.get("reason", "")


@pytest.mark.parametrize("bad, code, reason", [
    ("garbage", POLICY, "a message that is not JSON"),
    ('{"kind": "open", "file": "/etc/passwd"}', POLICY, "an unknown kind of message: 'open'"),
    (json.dumps({**RIGHT, "name": "x" * 3000}), TOO_BIG, "a message over 1024 bytes"),
    (json.dumps(HELLO), POLICY, "hello twice"),
])
def test_a_bad_message_closes_that_connection_only(app, caplog, bad, code, reason):
    caplog.set_level(logging.WARNING, "ghostbusters.web")
    with TestClient(app) as client:
        with client.websocket_connect("/ws") as good, client.websocket_connect("/ws") as bad_ws:
            join(good, name="good")
            join(bad_ws, name="bad")
            assert press(good)["turn"] == 1
            bad_ws.send_text(bad)
            assert close_of(bad_ws) == (code, reason)
            after = press(good, {**RIGHT, "name": "left"})  # the other page plays on
            assert after["turn"] == 2 and after["kind"] == "state"
    lines = [r.getMessage() for r in caplog.records if r.name == "ghostbusters.web"]
    assert lines == [f"closed testclient:50000: {reason}"]


def test_binary_and_a_first_message_that_is_not_hello_are_refused(app):
    with TestClient(app) as client:
        with client.websocket_connect("/ws") as ws:
            ws.send_bytes(b"\x00\x01")
            assert close_of(ws) == (POLICY, "binary messages are not accepted")
        with client.websocket_connect("/ws") as ws:
            ws.send_text(json.dumps(RIGHT))
            assert close_of(ws) == (POLICY, "the first message must be hello")


def test_a_flood_closes_the_flooding_connection_only():
    settings = settings_from(args_for("--seed", "3"))
    settings.rate, settings.burst = 20.0, 10
    app = create_app(settings)
    with TestClient(app) as client:
        with client.websocket_connect("/ws") as good, client.websocket_connect("/ws") as flood:
            join(good)
            join(flood)
            for _ in range(60):  # far more than 10 at once and 20 a second
                flood.send_text(json.dumps({**RIGHT, "name": "space"}))
            assert close_of(flood) == (POLICY, "too many messages (over 20 a second)")
            assert press(good)["turn"] == 1


def test_a_reload_resumes_its_game_and_another_tab_gets_its_own(app):
    with TestClient(app) as client:
        with client.websocket_connect("/ws") as ws:
            welcome, _ = join(ws)
            press(ws)
            state = press(ws, {**RIGHT, "name": "d"})
        with client.websocket_connect("/ws") as ws:  # the reload: the same token
            again, resumed = join(ws, welcome["token"])
            assert again["resumed"] and again["token"] == welcome["token"]
            assert resumed["turn"] == state["turn"] == 2 and resumed["beliefs"] == state["beliefs"]
        with client.websocket_connect("/ws") as ws:  # a new tab: no token
            other, fresh = join(ws)
            assert other["token"] != welcome["token"] and not other["resumed"]
            assert fresh["turn"] == 0


def test_a_second_connection_with_the_token_takes_the_game_over(app):
    with TestClient(app) as client:
        with client.websocket_connect("/ws") as first, client.websocket_connect("/ws") as second:
            welcome, _ = join(first)
            press(first)
            _, state = join(second, welcome["token"])  # a reload whose old page lingers
            assert state["turn"] == 1
            assert json.loads(first.receive_text()) == {
                "kind": "bye", "reason": "this game was opened in another tab"}
            assert close_of(first)[0] == protocol.NORMAL
            assert press(second)["turn"] == 2


def test_a_stale_or_forged_token_gets_a_new_game(app):
    with TestClient(app) as client, client.websocket_connect("/ws") as ws:
        welcome, state = join(ws, token="not-a-token-of-this-server")
        assert welcome["token"] != "not-a-token-of-this-server" and state["turn"] == 0


def test_the_sessions_are_bounded_and_idle_ones_end():
    settings = settings_from(args_for("--seed", "3"))
    settings.max_sessions, settings.idle_timeout = 1, 0.3
    app = create_app(settings)
    with TestClient(app) as client:
        with client.websocket_connect("/ws") as first:
            join(first)
            with client.websocket_connect("/ws") as second:
                second.send_text(json.dumps(HELLO))
                bye = json.loads(second.receive_text())
                assert bye == {"kind": "bye", "reason": "the server is full (1 sessions); try later"}
                assert close_of(second)[0] == protocol.NORMAL
            time.sleep(0.6)  # idle: the reaper ends it and tells the page why
            assert json.loads(first.receive_text()) == {"kind": "bye", "reason": "idle for too long"}
        assert len(app.state.server.manager) == 0
        with client.websocket_connect("/ws") as third:  # room again
            join(third)


def test_a_newcomer_to_a_full_server_ends_the_idle_session_and_its_page_hears_why(monkeypatch):
    from ghostbusters.web.app import Server

    async def no_reaper(self):  # only the join ends idle sessions here
        return None

    monkeypatch.setattr(Server, "reap_forever", no_reaper)
    settings = settings_from(args_for("--seed", "3"))
    settings.max_sessions, settings.idle_timeout = 1, 0.2
    app = create_app(settings)
    with TestClient(app) as client, client.websocket_connect("/ws") as first:
        idle = app.state.server.manager.find(join(first)[0]["token"])
        time.sleep(0.4)
        with client.websocket_connect("/ws") as second:
            welcome, state = join(second)
            assert state["turn"] == 0
            assert idle.connection is None  # its page was told (not left open on a lost game)
            assert json.loads(first.receive_text()) == {"kind": "bye", "reason": "idle for too long"}
            assert list(app.state.server.manager.sessions) == [welcome["token"]]


def test_quit_ends_the_session(app):
    with TestClient(app) as client, client.websocket_connect("/ws") as ws:
        welcome, _ = join(ws)
        state = press(ws, {**RIGHT, "name": "q"})
        assert state["ended"] == "quit"
        assert json.loads(ws.receive_text())["kind"] == "bye"
        assert app.state.server.manager.find(welcome["token"]) is None


def test_a_page_of_another_site_is_refused(app, caplog):
    with TestClient(app) as client:
        with pytest.raises(WebSocketDisconnect) as err:
            with client.websocket_connect("/ws", headers={"origin": "http://evil.example"}):
                pass
        assert err.value.code == POLICY
        with client.websocket_connect("/ws", headers={"origin": "http://testserver"}) as ws:
            join(ws)


def test_only_the_pages_own_files_are_served(app):
    with TestClient(app) as client:
        page = client.get("/")
        assert page.status_code == 200 and "<canvas" in page.text
        assert "default-src 'self'" in page.headers["content-security-policy"]
        assert client.get("/static/app.js").headers["content-type"].startswith("text/javascript")
        for path in ("/static/app.py", "/static/..%2Fapp.py", "/static/../session.py",
                     "/static/index.html", "/etc/passwd"):
            assert client.get(path).status_code == 404, path


class Heard:
    def __init__(self):
        self.calls = []

    def on_join(self, token, name):
        self.calls.append(("join", name))

    def on_turn(self, token, state):
        self.calls.append(("turn", state["turn"], state["seed"]))

    def on_game_end(self, token, result):
        self.calls.append(("end", result["won"], result["score"]))


def test_the_observer_hears_joins_turns_and_the_end_and_setup_for_picks_the_seed():
    result, moves, _ = greedy_game(3)
    heard = Heard()
    app = create_app(settings_from(args_for("--seed", "0")), observer=heard,
                     setup_for=lambda token, name: GameSetup(3))
    with TestClient(app) as client, client.websocket_connect("/ws") as ws:
        join(ws, name="bo")
        for move in moves:
            state = press(ws, {**RIGHT, "name": MOVE_NAMES[move]})
        press(ws, {**RIGHT, "name": "g"})  # not a turn: not heard again
    assert state["result"]["score"] == result.score and state["over"]
    assert heard.calls[0] == ("join", "bo")
    assert heard.calls[1] == ("turn", 0, 3)  # the seed setup_for chose
    assert [c[1] for c in heard.calls if c[0] == "turn"] == list(range(len(moves) + 1))
    assert heard.calls[-1] == ("end", True, result.score)
    assert sum(c[0] == "end" for c in heard.calls) == 1


def test_an_agent_plays_by_itself_and_the_page_is_sent_each_turn():
    app = build_app(args_for("--seed", "3", "--agent", "greedy", "--fps", "30"))
    result, _, beliefs = greedy_game(3)
    with TestClient(app) as client, client.websocket_connect("/ws") as ws:
        join(ws)
        turns, state = [], {"over": False}
        while not state["over"]:
            state = json.loads(ws.receive_text())
            if state["frame"]:
                ws.receive_bytes()
            turns.append(state["turn"])
    assert turns == sorted(turns) and turns[-1] == result.moves
    assert state["score"] == result.score and state["beliefs"] == beliefs


def test_renew_starts_a_new_game_in_a_session_and_sends_it():
    heard = Heard()
    app = create_app(settings_from(args_for("--seed", "3")), observer=heard)
    server = app.state.server
    with TestClient(app) as client, client.websocket_connect("/ws") as ws:
        welcome, _ = join(ws)
        assert press(ws)["turn"] == 1
        assert client.portal.call(server.renew, welcome["token"], GameSetup(8))
        state = json.loads(ws.receive_text())
        assert (state["seed"], state["turn"]) == (8, 0) and state["frame"]
        ws.receive_bytes()
        assert not client.portal.call(server.renew, "no-such-token", GameSetup(8))
    assert heard.calls[-1] == ("turn", 0, 8)


def test_a_page_gone_mid_move_and_a_failing_observer_affect_no_other_game(caplog):
    class Broken:
        def on_turn(self, token, state):
            raise RuntimeError("the classroom's database is locked")

    caplog.set_level(logging.WARNING, "ghostbusters.web")
    app = create_app(settings_from(args_for("--seed", "3")), observer=Broken())
    with TestClient(app) as client:
        with client.websocket_connect("/ws") as good:
            join(good)
            with client.websocket_connect("/ws") as gone:
                join(gone)
                for _ in range(5):
                    gone.send_text(json.dumps(RIGHT))
            # `gone` closed with its moves in flight; `good` plays on
            assert [press(good)["turn"] for _ in range(3)] == [1, 2, 3]
    lines = {r.getMessage() for r in caplog.records if r.name == "ghostbusters.web"}
    assert lines == {"the observer's on_turn failed: RuntimeError: the classroom's database is locked"}
