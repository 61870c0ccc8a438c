"""``ghostbusters serve`` in a real browser: Chromium driven by Playwright plays a seeded hunt
by key presses and a bust game by clicks to the engine's score and beliefs, and the canvas's
pixels are the pygame window's frame for the same seed and input. Skipped (one line) where
Chromium or Playwright is missing; .ci/run installs Chromium where it can."""

from __future__ import annotations

import base64
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from web_engine import MOVE_BROWSER, digest, greedy_game

from ghostbusters.cli import build_parser
from ghostbusters.display.render import surface_rgb
from ghostbusters.game.bust import BustGame
from ghostbusters.inference.spec import make_inference

CHROMIUM = os.environ.get("GHOSTBUSTERS_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
if not Path(CHROMIUM).exists():
    pytest.skip("Chromium is not installed (apt-get install chromium)", allow_module_level=True)
sync_api = pytest.importorskip("playwright.sync_api", reason="Playwright is not installed")
pytest.importorskip("starlette", reason="the web extra (starlette) is not installed")

from ghostbusters.commands.serve import settings_from  # noqa: E402
from ghostbusters.web.session import GameSetup, Session  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"]
WAIT = 30_000  # ms: a loaded machine


def start_server(*argv: str):
    """``ghostbusters serve --port 0 ARGV`` in its own process; (process, url)."""
    env = {**os.environ, "PYTHONPATH": str(REPO), "SDL_VIDEODRIVER": "dummy"}
    proc = subprocess.Popen([sys.executable, "-m", "ghostbusters", "serve", "--port", "0", *argv],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    line = proc.stdout.readline()
    if not line.startswith("serving on "):
        proc.kill()
        raise AssertionError(f"serve did not start: {line}{proc.stderr.read()}")
    return proc, line.split()[2]


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield chromium
        chromium.close()


@pytest.fixture(scope="module")
def hunt_url():
    proc, url = start_server("--seed", "3")
    yield url
    proc.terminate()
    proc.wait(timeout=20)


@pytest.fixture(scope="module")
def bust_url():
    proc, url = start_server("--mode", "bust", "--seed", "2")
    yield url
    proc.terminate()
    proc.wait(timeout=20)


def open_page(browser, url):
    # The page's CSP forbids eval; Playwright's waits evaluate their predicates.
    page = browser.new_page(bypass_csp=True, viewport={"width": 1200, "height": 800})
    page.goto(url)
    page.wait_for_function("window.ghostbusters.frames > 0", timeout=WAIT)
    return page


def drawn(page) -> dict:
    return page.evaluate("window.ghostbusters.drawn")


def wait_drawn(page, turn: int, score: int | None = None, over: bool = False) -> dict:
    """Until the canvas shows the state of ``turn`` (and ``score``; and the game's end)."""
    check = f"window.ghostbusters.drawn && window.ghostbusters.drawn.turn === {turn}"
    if score is not None:
        check += f" && window.ghostbusters.drawn.score === {score}"
    if over:
        check += " && window.ghostbusters.drawn.over"
    page.wait_for_function(check, timeout=WAIT)
    return drawn(page)


def canvas_rgb(page) -> np.ndarray:
    """The canvas's pixels (getImageData), as an (H, W, 3) array."""
    w, h, data = page.evaluate("""() => {
        const c = document.getElementById('board');
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let s = '';
        for (let i = 0; i < d.length; i += 0x8000) {
            s += String.fromCharCode.apply(null, d.subarray(i, i + 0x8000));
        }
        return [c.width, c.height, btoa(s)];
    }""")
    rgba = np.frombuffer(base64.b64decode(data), dtype=np.uint8).reshape(h, w, 4)
    return rgba[:, :, :3]


def test_a_seeded_hunt_played_by_key_presses_ends_as_ghostbusters_run(browser, hunt_url):
    result, moves, beliefs = greedy_game(3)
    page = open_page(browser, hunt_url)
    for turn, move in enumerate(moves, 1):
        page.keyboard.press(MOVE_BROWSER[move])
        state = wait_drawn(page, turn)
    assert state["over"] and state["result"]["won"] == result.won
    assert state["score"] == state["result"]["score"] == result.score
    assert state["beliefs"] == beliefs
    assert page.locator("#status").inner_text().endswith(state["result"]["text"])
    page.close()


def test_the_canvas_pixels_are_the_pygame_frame(browser, hunt_url, pygame_display):
    import pygame as pg

    from ghostbusters.commands import play
    from ghostbusters.display.window import make_play_window

    args = build_parser().parse_args(["play", "--seed", "3"])
    args.layout = play.HUNT_LAYOUT
    window = make_play_window(play._setup(args, [args.inference]), pg.Surface((1, 1)))
    window.screen = pg.Surface(window.size)  # as `play` opens it: its window, its size
    page = open_page(browser, hunt_url)
    assert np.array_equal(canvas_rgb(page), surface_rgb(window.draw()))  # turn 0, the hint
    _, moves, _ = greedy_game(3)
    for turn, move in enumerate(moves[:4], 1):
        page.keyboard.press(MOVE_BROWSER[move])
        name = {"ArrowUp": "up", "ArrowDown": "down", "ArrowRight": "right",
                "ArrowLeft": "left", "Space": "space"}[MOVE_BROWSER[move]]
        window.handle(pg.event.Event(pg.KEYDOWN, key=pg.key.key_code(name),
                                     unicode=" " if name == "space" else "", mod=0))
        wait_drawn(page, turn)
    page.keyboard.press("]")  # a live control: the sensor's noise up
    window.handle(pg.event.Event(pg.KEYDOWN, key=pg.key.key_code("]"), unicode="]", mod=0))
    page.wait_for_function("window.ghostbusters.drawn && window.ghostbusters.frames >= 6",
                           timeout=WAIT)
    assert np.array_equal(canvas_rgb(page), surface_rgb(window.draw()))
    page.close()


def test_a_bust_game_played_by_clicks_ends_as_the_engine(browser, bust_url, pygame_display):
    settings = settings_from(build_parser().parse_args(["serve", "--mode", "bust", "--seed", "2"]))
    layout = Session("t", "", GameSetup(2), settings.make_view)  # where the cells are drawn
    layout.update()
    view = layout.view
    engine = BustGame(view.game.world, make_inference("exact"), 2)
    page = open_page(browser, bust_url)
    box = page.locator("#board").bounding_box()

    def click(cell: int, shift: bool = False, over: bool = False) -> dict:
        x, y = view.view.centre(cell, view.renderer.origins()[0])
        if shift:
            page.keyboard.down("Shift")
        page.mouse.click(box["x"] + x + 0.5, box["y"] + y + 0.5)
        if shift:
            page.keyboard.up("Shift")
        return wait_drawn(page, engine.turn, engine.score, over)

    for cell in (0, 7, 19, 33):
        engine.probe(cell)
        click(cell)
    empty = next(c for c in range(engine.board.n) if c not in engine.ghosts)
    engine.bust(empty)
    click(empty, shift=True)  # a miss
    cell = int(engine.ghosts[0])
    engine.bust(cell)
    page.get_by_role("button", name="B", exact=True).click()  # the bust button, then a click
    state = click(cell, over=True)
    assert engine.won and state["over"] and state["score"] == engine.score == -4 - 10
    assert state["result"]["readings"] == 4 and state["result"]["misses"] == 1
    assert state["beliefs"] == digest(engine.beliefs)
    page.close()


def test_a_reload_resumes_the_tabs_game_and_a_new_tab_starts_its_own(browser, hunt_url):
    _, moves, _ = greedy_game(3)
    page = open_page(browser, hunt_url)
    for turn, move in enumerate(moves[:2], 1):
        page.keyboard.press(MOVE_BROWSER[move])
        before = wait_drawn(page, turn)
    page.reload()
    page.wait_for_function("window.ghostbusters.frames > 0", timeout=WAIT)
    again = wait_drawn(page, 2)
    assert page.evaluate("window.ghostbusters.welcome.resumed")
    assert again["beliefs"] == before["beliefs"]
    other = open_page(browser, hunt_url)
    assert drawn(other)["turn"] == 0 and not other.evaluate("window.ghostbusters.welcome.resumed")
    other.close()
    page.close()


def test_a_tab_smaller_than_the_frame_gets_the_board_refitted_to_it(browser, hunt_url):
    page = browser.new_page(bypass_csp=True, viewport={"width": 600, "height": 700})
    page.goto(hunt_url)
    page.wait_for_function("window.ghostbusters.drawn && window.ghostbusters.drawn.size[0] === 600",
                           timeout=WAIT)  # as a window resized to the tab: cells refitted
    w, h = page.evaluate("[document.getElementById('board').width, "
                         "document.getElementById('board').height]")
    assert w == 600 and h == drawn(page)["size"][1] <= 700
    page.close()


def test_side_buttons_and_sideways_scrolls_send_nothing_and_the_tab_plays_on(browser, hunt_url):
    page = open_page(browser, hunt_url)
    page.evaluate("""() => {
        window.sent = [];
        const send = WebSocket.prototype.send;
        WebSocket.prototype.send = function (data) {
            window.sent.push(JSON.parse(data));
            return send.call(this, data);
        };
        const c = document.getElementById('board');
        const at = { clientX: 100, clientY: 100, bubbles: true, cancelable: true };
        for (const button of [3, 4]) {  // a mouse's back and forward buttons
            c.dispatchEvent(new MouseEvent('mousedown', { ...at, button }));
            window.dispatchEvent(new MouseEvent('mouseup', { ...at, button }));
        }
        c.dispatchEvent(new WheelEvent('wheel', { ...at, deltaX: 40, deltaY: 0 }));  // sideways
    }""")
    assert page.evaluate("window.sent") == []
    page.evaluate("""() => document.getElementById('board').dispatchEvent(new WheelEvent('wheel',
        { clientX: 100, clientY: 100, deltaY: -100, bubbles: true, cancelable: true }))""")
    assert [(m["kind"], m["dy"]) for m in page.evaluate("window.sent")] == [("wheel", 1)]
    page.keyboard.press("ArrowRight")
    assert wait_drawn(page, 1)["turn"] == 1 and page.evaluate("window.ghostbusters.closed") is None
    page.close()
