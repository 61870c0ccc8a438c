"""A web session is the pygame view itself (ghostbusters/web/session.py): played through page
messages, a hunt, a bust game, compare panes and a replay end where the engine and the
window do for the same seed and input, and its frames are the window's, byte for byte;
``ghostbusters serve``'s command line (commands/serve.py) refuses bad input in one line."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from web_engine import MOVE_NAMES, digest, greedy_game

from ghostbusters.cli import build_parser, main
from ghostbusters.display.png import encode_rgb
from ghostbusters.display.render import surface_rgb
from ghostbusters.game.bust import BustGame
from ghostbusters.inference.spec import make_inference

pytest.importorskip("starlette", reason="the web extra (starlette) is not installed")

from ghostbusters.commands.serve import settings_from  # noqa: E402
from ghostbusters.web.session import GameSetup, Session  # noqa: E402

pytestmark = pytest.mark.usefixtures("pygame_display")
REPO = Path(__file__).resolve().parents[1]


def session_for(*argv: str, seed: int = 3) -> Session:
    settings = settings_from(build_parser().parse_args(["serve", *argv]))
    session = Session("token", "", GameSetup(seed), settings.make_view)
    session.update()
    return session


def key(name: str, char: str = "", shift: bool = False) -> dict:
    return {"kind": "key", "name": name, "char": char, "shift": shift}


def click(session: Session, cell: int, shift: bool = False) -> None:
    view = session.view
    x, y = view.view.centre(cell, view.renderer.origins()[0])
    for action in ("down", "up"):
        session.apply({"kind": "mouse", "action": action, "x": x, "y": y, "button": 1,
                       "shift": shift})


def test_a_hunt_played_by_keys_ends_as_ghostbusters_run_does():
    result, moves, beliefs = greedy_game(3)
    session = session_for("--seed", "3")
    for move in moves:
        state, _ = session.step([key(MOVE_NAMES[move])])
    assert state["over"] and state["result"]["won"] == result.won
    assert (state["score"], state["turn"]) == (result.score, result.moves)
    assert state["result"]["score"] == result.score and state["result"]["seed"] == 3
    assert state["beliefs"] == beliefs
    assert state["result"]["text"].startswith(f"won: score {result.score}")


def test_compare_panes_play_the_same_game():
    result, moves, beliefs = greedy_game(3)
    session = session_for("--seed", "3", "--compare", "exact", "particle:200")
    assert len(session.view.views) == 2
    for move in moves:
        state, _ = session.step([key(MOVE_NAMES[move])])
    assert state["score"] == result.score and state["over"]
    assert digest(session.view.match.pane_beliefs()[0]) == beliefs


def test_a_bust_game_played_by_clicks_ends_as_the_engine_does():
    session = session_for("--mode", "bust", "--seed", "2", seed=2)
    view = session.view
    engine = BustGame(view.game.world, make_inference("exact"), 2)
    for cell in (0, 7, 19, 33, 7):  # probes: a click each
        click(session, cell)
        engine.probe(cell)
    empty = next(c for c in range(engine.board.n) if c not in engine.ghosts)
    click(session, empty, shift=True)  # a miss: a shift-click busts
    engine.bust(empty)
    session.apply(key("b"))  # B then a click busts too
    click(session, int(engine.ghosts[0]))
    engine.bust(int(engine.ghosts[0]))
    state, _ = session.update()
    assert engine.won and state["over"]
    assert state["score"] == engine.score == -5 - 10
    assert state["result"] == {"won": True, "score": engine.score, "turns": engine.turn,
                               "readings": 5, "misses": 1, "captured": len(engine.ghosts),
                               "ghosts": len(engine.ghosts), "seed": 2,
                               "text": view.final_score()}
    assert state["beliefs"] == digest(engine.beliefs)


def test_a_replay_steps_through_its_record(tmp_path):
    record = tmp_path / "game.json"
    assert main(["run", "--seed", "3", "--record", str(record)]) == 0
    session = session_for("--replay", str(record))
    data = session.view.data
    for t in (1, 2, 3):
        state, png = session.step([key("right")])
        assert state["turn"] == t and png is not None
        assert state["beliefs"] == digest(data.filtered[t])
    state, _ = session.step([key("end")])
    assert state["turn"] == data.turns - 1 and not state["over"]
    state, _ = session.step([key("s")])  # smoothed
    assert state["beliefs"] == digest(data.smoothed[data.turns - 1])


def test_the_frames_are_the_windows_byte_for_byte():
    """The frame a session sends is the frame the pygame window draws after the same events
    (moves, the live noise control, help): the window built as ``play`` builds it."""
    import pygame as pg

    from ghostbusters.commands import play
    from ghostbusters.display.window import make_play_window

    args = build_parser().parse_args(["play", "--seed", "3"])
    args.layout = play.HUNT_LAYOUT
    window = make_play_window(play._setup(args, [args.inference]), pg.Surface((1, 1)))
    window.screen = pg.Surface(window.size)
    session = session_for("--seed", "3")
    assert session.frame() == encode_rgb(surface_rgb(window.draw()))  # the hint, untouched
    for name, char in (("right", ""), ("]", "]"), ("right", ""), ("h", "h")):
        session.apply(key(name, char))
        window.handle(pg.event.Event(pg.KEYDOWN, key=pg.key.key_code(name), unicode=char, mod=0))
        assert session.frame() == encode_rgb(surface_rgb(window.draw())), name
    assert window.sensor.spec() == session.view.sensor.spec() != "sonar"


def test_a_resize_refits_the_board_as_the_window_does():
    session = session_for("--seed", "3")
    before = session.view.cell
    state, png = session.step([{"kind": "resize", "w": 1600, "h": 900}])
    assert state["size"] == [1600, 900] and session.view.cell > before and png is not None


def test_an_agent_plays_on_the_views_clock():
    session = session_for("--seed", "3", "--agent", "greedy")
    assert session.moves_by_itself
    made = session.tick_update(10.0)  # 8 turns a second
    assert made is not None and made[0]["turn"] > 0
    assert session_for("--seed", "3", "--mode", "bust", seed=3).tick_update(1.0) is None


def test_without_the_web_extra_serve_says_which_in_one_line(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "uvicorn", None)
    assert main(["serve", "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'ghostbusters[web]'" in err


@pytest.mark.parametrize("argv, message", [
    (["--replay", "no-such-game.json"], "no-such-game.json"),
    (["--inference", "nope"], "nope"),
    (["--mode", "bust", "--probe", "99,99"], "(99, 99) is not an open cell"),
    (["--view", "nothing.py:Cls"], "nothing.py"),
])
def test_bad_options_fail_before_serving_in_one_line(capsys, argv, message):
    assert main(["serve", "--port", "0", *argv]) == 2
    out, err = capsys.readouterr()
    assert err.count("\n") == 1 and message in err and "serving" not in out


def test_max_sessions_games_must_fit_the_memory_budget(capsys):
    argv = ["--memory-budget", "200M", "serve", "--layout", "open:100x100:4", "--port", "0"]
    assert main([*argv, "--max-sessions", "100"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "once in each of 100 games (--max-sessions)" in err


def test_check_builds_the_first_game_and_exits_without_serving(capsys):
    assert main(["serve", "--check", "--compare", "exact", "particle:100", "--seed", "4"]) == 0
    assert capsys.readouterr().out == ("ok: would serve the compare view on 127.0.0.1:8000, "
                                       "seed 4, at most 64 games\n")


def test_a_port_in_use_is_one_line(capsys):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        port = taken.getsockname()[1]
        assert main(["serve", "--port", str(port)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"ghostbusters: error: cannot listen on 127.0.0.1:{port}")


def test_serve_on_port_0_prints_its_url_and_serves_the_page():
    import httpx

    env = {**os.environ, "PYTHONPATH": str(REPO), "SDL_VIDEODRIVER": "dummy"}
    proc = subprocess.Popen([sys.executable, "-m", "ghostbusters", "serve", "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = proc.stdout.readline()
        assert line.startswith("serving on http://127.0.0.1:"), line
        url = line.split()[2]
        for _ in range(50):
            try:
                page = httpx.get(url, timeout=5)
                break
            except httpx.TransportError:
                time.sleep(0.1)
        assert page.status_code == 200 and "<canvas" in page.text
    finally:
        proc.terminate()
        proc.wait(timeout=20)


def test_a_session_that_ends_tells_the_observer_it_left():
    """Quit (drop) or idle (reap): the observer hears ``on_leave`` once, for that token."""
    from types import SimpleNamespace

    from ghostbusters.web.session import SessionManager

    left: list[str] = []
    now = [0.0]
    manager = SessionManager(lambda setup: None, idle_timeout=10,
                             observer=SimpleNamespace(on_leave=left.append),
                             clock=lambda: now[0])
    for token, seen in (("quits", 0.0), ("idles", 0.0), ("stays", 15.0)):
        manager.sessions[token] = SimpleNamespace(token=token, last_seen=seen)
    assert manager.drop("quits").token == "quits" and manager.drop("quits") is None
    now[0] = 20.0
    assert [s.token for s in manager.reap()] == ["idles"]
    assert left == ["quits", "idles"] and list(manager.sessions) == ["stays"]
