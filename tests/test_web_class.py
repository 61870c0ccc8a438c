"""``ghostbusters serve --class NAME`` as a real server process: the join code's gate, the
instructor's routes, "next game" pushed to every tab, a SIGKILL mid-class losing no finished
game, and ``--export``'s refusals."""

from __future__ import annotations

import asyncio
import csv
import json
import signal
import urllib.request

import pytest

pytest.importorskip("starlette", reason="the web extra (starlette) is not installed")
pytest.importorskip("websockets", reason="the websockets client is not installed")

from class_load import _connect, _state, play, start_class  # noqa: E402

from ghostbusters.cli import main  # noqa: E402


def _refused(url: str) -> str:
    """How the server answers a websocket to ``url`` (the HTTP status of a refusal)."""
    from websockets.exceptions import InvalidStatus

    async def go() -> str:
        try:
            async with _connect(url) as ws:
                await ws.send(json.dumps({"kind": "hello", "token": None, "name": "x"}))
                return (await _state(ws))["kind"]
        except InvalidStatus as exc:
            return f"HTTP {exc.response.status_code}"

    return asyncio.run(go())


def _fetch(url: str) -> tuple[int, bytes, str]:
    try:
        with urllib.request.urlopen(url, timeout=30) as r:
            return r.status, r.read(), r.headers.get("content-type", "")
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read(), ""


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    folder = tmp_path_factory.mktemp("classes")
    srv = start_class("room-101", folder, max_moves=4, seed=5)
    srv.folder = folder
    yield srv
    srv.kill(signal.SIGTERM)


def test_the_urls_the_gate_and_the_instructor_routes(server):
    assert server.student_url.startswith("http://127.0.0.1:") and "/?join=" in server.student_url
    code = server.student_url.split("join=")[1]
    assert len(code) == 6 and len(server.token) >= 32 and server.token not in server.student_url
    ws = server.ws_url
    assert _refused(ws.split("?")[0]) == "HTTP 403"  # no code
    assert _refused(ws.replace(code, "AAAAAA" if code != "AAAAAA" else "BBBBBB")) == "HTTP 403"
    assert _refused(ws) == "state"
    assert server.get("/class/state", token="not-it")[0] == 403
    assert server.get("/class/state", token="")[0] == 403
    assert server.post("/class/next", {}, token=code)[0] == 403  # the join code is no token
    status, page, kind = _fetch(server.base + "/class/instructor")
    assert status == 200 and kind.startswith("text/html") and b"instructor.js" in page
    assert server.token.encode() not in page  # the token lives only in the URL's fragment
    assert _fetch(server.base + "/class/static/instructor.js")[0] == 200
    for name in ("app.py", "..%2Fclassroom.py", "instructor.html%00"):
        assert _fetch(server.base + f"/class/static/{name}")[0] == 404


def test_next_game_is_pushed_to_every_tab_and_checked(server):
    async def go() -> tuple[dict, dict, dict]:
        async with _connect(server.ws_url) as a, _connect(server.ws_url) as b:
            for ws, name in ((a, "ann"), (b, "bob")):
                await ws.send(json.dumps({"kind": "hello", "token": None, "name": name}))
            first = await _state(a)
            await _state(b)
            status, answer = await asyncio.to_thread(
                server.post, "/class/next", {"setup": {"layout": "openHunt"}, "seed": 11})
            assert status == 200 and answer["seed"] == 11 and answer["restarted"] >= 2, answer
            return first, await _state(a), await _state(b)

    first, pushed_a, pushed_b = asyncio.run(go())
    assert first["seed"] == 5
    assert (pushed_a["seed"], pushed_a["turn"], pushed_b["seed"]) == (11, 0, 11)
    live = server.get("/class/state")[1]
    assert (live["seed"], live["setup"]["layout"]) == (11, "openHunt")
    for body, words in [({"setup": {"layout": "/etc/passwd"}}, "not one of the server's choices"),
                        ({"setup": {"inference": "x.py:Evil"}}, "not one of the server's choices"),
                        ({"seed": -3}, "a seed is a whole number"), ({"seed": 1.5}, "a seed"),
                        ({"setup": {"layout": "oneHunt"}, "x": 1}, "the request is"),
                        ({"setup": {"file": "a"}}, "setup takes names")]:
        status, answer = server.post("/class/next", body)
        assert status == 400 and words in answer["error"], (body, answer)
    assert server.get("/class/state")[1]["game"] == live["game"]  # nothing started by those


def test_a_sigkill_mid_class_loses_no_finished_game(tmp_path):
    srv = start_class("cs188", tmp_path, max_moves=3, seed=9)

    async def go():
        done = await asyncio.gather(*[play(srv.ws_url, f"done{i}", 3, seed=i) for i in range(5)])
        busy = [_connect(srv.ws_url) for _ in range(3)]
        sockets = [await c.__aenter__() for c in busy]
        for i, ws in enumerate(sockets):  # in progress: one move made, not finished
            await ws.send(json.dumps({"kind": "hello", "token": None, "name": f"busy{i}"}))
            await _state(ws)
            await ws.send(json.dumps({"kind": "key", "name": "space", "char": "", "shift": False}))
            await _state(ws)
        live = (await asyncio.to_thread(srv.get, "/class/state"))[1]
        await asyncio.to_thread(srv.kill, signal.SIGKILL)  # mid-class: three games open
        for c in busy:
            try:
                await c.__aexit__(None, None, None)
            except Exception:  # noqa: BLE001 - the server is gone
                pass
        return done, live

    try:
        done, live = asyncio.run(go())
    finally:
        srv.kill(signal.SIGKILL)
    assert all(p.over for p in done)
    assert live["joined"] == 8 and len(live["results"]) == 5 and live["playing"] == 3
    assert srv.proc.returncode == -signal.SIGKILL
    again = start_class("cs188", tmp_path, max_moves=3, seed=1234)  # the file's game wins
    try:
        live = again.get("/class/state")[1]
        assert (live["game"], live["seed"]) == (1, 9)
        assert sorted(r["student"] for r in live["results"]) == [f"done{i}" for i in range(5)]
        assert live["histogram"]["caught"] and sum(live["histogram"]["caught"]) == 5
        late = asyncio.run(play(again.ws_url, "late", 3))
        assert late.over and late.result["seed"] == 9  # the same game as before the kill
    finally:
        again.kill(signal.SIGKILL)
    out = tmp_path / "results.csv"
    assert main(["serve", "--class", "cs188", "--class-dir", str(tmp_path), "--export", str(out)]) == 0
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert sorted(r["student"] for r in rows) == [f"done{i}" for i in range(5)] + ["late"]
    assert {r["seed"] for r in rows} == {"9"} and {r["turns"] for r in rows} == {"3"}


def _one_line(err: str) -> bool:
    return err.count("\n") == 1 and err.startswith("ghostbusters: error: ") and "Traceback" not in err


@pytest.mark.parametrize("argv, words", [
    (["--class", "../etc"], "a class name is 1 to 64 letters"),
    (["--class", "a/b", "--export", "x.csv"], "a class name is"),
    (["--export", "x.csv"], "--export needs --class NAME"),
    (["--class", "nobody", "--export", "x.csv"], "no such class"),
    (["--class", "c", "--replay", "g.json"], "--class plays hunt or bust games"),
    (["--class", "c", "--agent", "greedy"], "the students play"),
])
def test_refusals_are_one_line(tmp_path, capsys, monkeypatch, argv, words):
    monkeypatch.chdir(tmp_path)
    assert main(["serve", *argv]) == 2
    err = capsys.readouterr().err
    assert _one_line(err) and words in err, err
    assert not (tmp_path / "x.csv").exists()


def test_check_checks_and_makes_no_class_file(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["serve", "--class", "c", "--check"]) == 0
    assert "ok: would serve class c (games kept in classes/c.sqlite3)" in capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "classes").mkdir()
    (tmp_path / "classes" / "c.sqlite3").symlink_to(tmp_path / "elsewhere")
    assert main(["serve", "--class", "c", "--check"]) == 2
    assert "symbolic link" in capsys.readouterr().err


def test_export_never_writes_over_a_file_without_force(tmp_path, capsys, monkeypatch):
    from ghostbusters.web.class_store import ClassStore, class_path

    monkeypatch.chdir(tmp_path)
    with ClassStore(class_path("c")) as store:
        store.add_game(1, {"mode": "hunt"})
        store.add_result(1, "ann", "s", {"score": 3, "won": False, "turns": 2, "ghosts": 1})
    (tmp_path / "x.csv").write_text("keep me")
    assert main(["serve", "--class", "c", "--export", "x.csv"]) == 2
    assert "already exists; add --force" in capsys.readouterr().err
    assert (tmp_path / "x.csv").read_text() == "keep me"
    assert main(["serve", "--class", "c", "--export", "x.csv", "--force"]) == 0
    assert "wrote 1 finished game(s) of class c to x.csv" in capsys.readouterr().out
    assert (tmp_path / "x.csv").read_text().splitlines()[1].split(",")[8] == "ann"


def test_a_stop_with_tabs_open_ends_within_the_grace(tmp_path):
    """SIGTERM with games open: the server closes them after its grace (3 s) and exits; the
    finished game is kept (it was stored as it ended)."""
    import time

    srv = start_class("stop", tmp_path, max_moves=2, seed=3)

    async def go():
        await play(srv.ws_url, "finished", 2, seed=0)
        conn = _connect(srv.ws_url)
        ws = await conn.__aenter__()
        await ws.send(json.dumps({"kind": "hello", "token": None, "name": "open"}))
        await _state(ws)
        started = time.monotonic()
        await asyncio.to_thread(srv.kill, signal.SIGTERM)  # waits for the process to end
        took = time.monotonic() - started
        try:
            await conn.__aexit__(None, None, None)
        except Exception:  # noqa: BLE001 - the server is gone
            pass
        return took

    try:
        took = asyncio.run(go())
    finally:
        srv.kill(signal.SIGKILL)
    assert took < 20, f"the server took {took:.1f} s to stop with a tab open"
    out = tmp_path / "stop.csv"
    assert main(["serve", "--class", "stop", "--class-dir", str(tmp_path), "--export", str(out)]) == 0
    assert "finished" in out.read_text()
