"""The classroom in a real browser (Chromium driven by Playwright): a student tab asks for a
name and plays the class's game by key presses; the instructor page shows it live (counts,
table, histograms) and its "Next game" button switches the student's tab to the new game.
Skipped (one line) where Chromium or Playwright is missing."""

from __future__ import annotations

import os
import shutil
import signal
from pathlib import Path

import pytest

CHROMIUM = os.environ.get("GHOSTBUSTERS_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
if not Path(CHROMIUM).exists():
    pytest.skip("Chromium is not installed (apt-get install chromium)", allow_module_level=True)
sync_api = pytest.importorskip("playwright.sync_api", reason="Playwright is not installed")
pytest.importorskip("starlette", reason="the web extra (starlette) is not installed")

from class_load import start_class  # noqa: E402

ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"]
WAIT = 30_000  # ms: a loaded machine
MOVES = 3


def test_a_student_plays_and_the_instructor_sees_it_and_starts_the_next_game(tmp_path):
    server = start_class("cs188", tmp_path, max_moves=MOVES, seed=4)
    try:
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            try:
                _play_and_watch(browser, server)
            finally:
                browser.close()
    finally:
        server.kill(signal.SIGTERM)


def _play_and_watch(browser, server):
    # bypass_csp: Playwright's waits evaluate their predicates (the pages forbid eval)
    student = browser.new_page(bypass_csp=True, viewport={"width": 900, "height": 700})
    asked = []

    def answer(dialog):
        asked.append(dialog.message)
        dialog.accept("Ada Lovelace")

    student.on("dialog", answer)
    student.goto(server.student_url)
    student.wait_for_function("window.ghostbusters.frames > 0", timeout=WAIT)
    assert asked == ["Your name, as the class will see it:"]
    assert student.evaluate("window.ghostbusters.state.seed") == 4

    teacher = browser.new_page(bypass_csp=True, viewport={"width": 1100, "height": 900})
    teacher.goto(server.instructor_url)
    teacher.wait_for_function("document.getElementById('status').textContent === 'live'",
                              timeout=WAIT)
    teacher.wait_for_function("document.getElementById('joined').textContent === '1'", timeout=WAIT)
    assert teacher.locator("#students tbody td").first.text_content() == "Ada Lovelace"

    student.bring_to_front()
    student.locator("#board").focus()
    for turn in range(1, MOVES + 1):
        student.keyboard.press("Space")  # a turn standing still
        student.wait_for_function(f"window.ghostbusters.state.turn === {turn}", timeout=WAIT)
    assert student.evaluate("window.ghostbusters.state.over") is True
    score = student.evaluate("window.ghostbusters.state.score")

    teacher.wait_for_function("document.getElementById('finished').textContent === '1'",
                              timeout=WAIT)
    cells = teacher.locator("#results tbody tr").first.locator("td").all_text_contents()
    assert cells[:4] == ["Ada Lovelace", str(score), "false", str(MOVES)]
    # the histograms are drawn: some pixels of each canvas are a bar's colour, not the background
    for canvas in ("hist-caught", "hist-missed"):
        painted = teacher.evaluate(
            f"""(() => {{ const c = document.getElementById('{canvas}');
                 const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
                 let n = 0; for (let i = 3; i < d.length; i += 4) n += d[i] > 0; return n; }})()""")
        assert painted > 100, canvas

    # the next game, on another map and seed, for everyone
    teacher.select_option("select[name=layout]", "openHunt")
    teacher.fill("#next-seed", "77")
    teacher.click("#next-button")
    teacher.wait_for_function("document.getElementById('next-status').textContent.startsWith('game 2')",
                              timeout=WAIT)
    student.wait_for_function("window.ghostbusters.state.seed === 77", timeout=WAIT)
    assert student.evaluate("window.ghostbusters.state.turn") == 0
    teacher.wait_for_function("document.getElementById('game').textContent === '2'", timeout=WAIT)
    assert teacher.locator("#finished").text_content() == "0"  # this game's: none yet

    # a wrong token sees nothing of the class
    stranger = browser.new_page(bypass_csp=True)
    stranger.goto(server.instructor_url.split("#")[0] + "#not-the-token")
    stranger.wait_for_function("document.getElementById('status').textContent.includes('wrong token')",
                               timeout=WAIT)
    assert stranger.locator("#students tbody tr").count() == 0
