"""``replay --html``: one self-contained page that scrubs a record with the replay view's frames.

The page's pixels are checked against the engine's renderer at test time (``render_replay``,
the replay window), never against stored colours. The browser tests drive Debian's Chromium
through Playwright and are skipped with one line where either is missing.
"""

from __future__ import annotations

import base64
import io
import json
import re
import shutil

import numpy as np
import pytest

from ghostbusters import Hunter, World, load_layout, make_agent, make_ghost_model, make_sensor
from ghostbusters.cli import main
from ghostbusters.display.render import surface_rgb
from ghostbusters.display.replay_view import ReplayData, ReplayWindow, render_replay
from ghostbusters.game.loop import play_game
from ghostbusters.game.record import Recorder, read_record, record_to_dict
from ghostbusters.inference.exact import ExactInference
from ghostbusters.web.replay_page import VIEWS, build_page

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run",
                 "--disable-quic"]
#: Hostile free-form metadata: it must stay text on the page.
HOSTILE = "</script><script>window.pwned = 1</script><!--"

pytestmark = pytest.mark.usefixtures("pygame_display")


def _record(tmp_path_factory, name, turns, truth=True, meta=None):
    board = load_layout("smallHunt")
    world = World(board, (make_ghost_model("clockwise"), make_ghost_model("random")),
                  make_sensor("sonar"), 9)
    rec = Recorder(seed=5, meta=meta)
    play_game(world, Hunter(ExactInference(), make_agent("greedy")), seed=5, listeners=[rec])
    data = record_to_dict(rec.record)
    assert len(data["turns"]["pacman"]) >= turns
    data["turns"] = {k: v[:turns] for k, v in data["turns"].items()}
    data["truth"]["ghosts"] = data["truth"]["ghosts"][:turns]
    if not truth:
        del data["truth"]
    path = tmp_path_factory.mktemp("html") / name
    path.write_text(json.dumps(data))
    return path


@pytest.fixture(scope="module")
def game(tmp_path_factory):
    return _record(tmp_path_factory, "game.json", 10)


@pytest.fixture(scope="module")
def one_turn(tmp_path_factory):
    """One turn, no true cells, and metadata that tries to end the page's script."""
    return _record(tmp_path_factory, "one.json", 1, truth=False, meta={"note": HOSTILE})


@pytest.fixture(scope="module")
def page(game, tmp_path_factory):
    out = tmp_path_factory.mktemp("page") / "game.html"
    assert main(["replay", str(game), "--html", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def one_page(one_turn, tmp_path_factory):
    out = tmp_path_factory.mktemp("page") / "one.html"
    assert main(["replay", str(one_turn), "--html", str(out)]) == 0
    return out


def page_json(path) -> dict:
    text = path.read_text()
    found = re.search(r'<script type="application/json" id="replay-data">(.*?)</script>', text, re.S)
    assert found
    return json.loads(found.group(1))


def expected(data: ReplayData, turn: int, view: str, viterbi: bool, ghosts: bool) -> np.ndarray:
    """The engine's frame: what ``snapshot --replay`` draws (the window, for beliefs off)."""
    if view != "off":
        return surface_rgb(render_replay(data, turn, smoothed=view == "smoothed",
                                         viterbi=viterbi, show_ghosts=ghosts))
    window = ReplayWindow(data, show_ghosts=ghosts)
    window.seek(turn)
    window.viterbi, window.show_beliefs = viterbi, False
    return surface_rgb(window.draw())


def decode(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


# -- the file -------------------------------------------------------------------------------

def test_the_page_is_one_self_contained_file(page):
    text = page.read_text()
    assert text.startswith("<!DOCTYPE html>")
    assert not re.search(r"https?://", text)
    assert not re.search(r"\b(src|href|action)\s*=", text, re.I)
    for fetching in ("<link", "@import", "url(", "fetch(", "XMLHttpRequest", "WebSocket",
                     "import(", "<iframe"):
        assert fetching not in text
    assert text.count("<script") == 2 and text.count("</script>") == 2  # the data, the code


def test_the_page_lists_the_facts_and_the_readings_of_every_turn(game, page):
    rec = read_record(game)
    data = page_json(page)
    facts = dict(data["facts"])
    assert facts["record"] == "game.json" and facts["seed"] == "5"
    assert facts["map"].startswith("smallHunt") and facts["sensor"] == rec.sensor.spec()
    assert facts["ghosts"] == "1 x clockwise:p=0.8, 1 x random"
    assert facts["filtered by"] == "exact"
    assert data["turns"] == rec.turns == 10
    for t, row in enumerate(data["rows"]):
        assert row["readings"] == [rec.sensor.format(r) for r in rec.evidence(t).reading_list()]
        assert row["pacman"] == "({},{})".format(*rec.board.cell(int(rec.pacman[t])))


def test_the_patches_rebuild_every_frame_exactly(game, page):
    """Every turn, view and overlay, composed as the page's script composes them."""
    data = page_json(page)
    replay = ReplayData(read_record(game))
    images = [decode(base64.b64decode(png)) for png in data["images"]]
    whole = sum(im.shape[0] * im.shape[1] for im in images)
    assert whole < 12 * data["turns"] * data["width"] * data["height"] / 4  # patches, not frames
    for view in VIEWS:
        for t in range(data["turns"]):
            turn = data["patches"][view][t]
            for v in (False, True):
                for g in (False, True):
                    canvas = images[data["static"][view]].copy()
                    bands = turn["base"] + (turn["v"] if v else []) + (turn["g"] if g else []) \
                        + (turn["vg"] if v and g else [])
                    for x, y, w, h, k in bands:
                        assert images[k].shape == (h, w, 3)
                        canvas[y:y + h, x:x + w] = images[k]
                    assert np.array_equal(canvas, expected(replay, t, view, v, g)), (view, t, v, g)


def test_a_record_with_nothing_to_hide_escapes_its_metadata(one_page):
    text = one_page.read_text()
    assert HOSTILE not in text and text.count("</script>") == 2
    data = page_json(one_page)
    assert dict(data["facts"])["meta: note"] == HOSTILE
    assert data["truth"] is False and data["turns"] == 1
    assert "g" not in data["patches"]["filtered"][0]


def test_refuses_to_overwrite_without_force_and_never_through_a_link(one_turn, one_page, tmp_path, capsys):
    out = tmp_path / "page.html"
    out.write_text("mine")
    assert main(["replay", str(one_turn), "--html", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--html" in err and "--force" in err
    assert out.read_text() == "mine"
    assert main(["replay", str(one_turn), "--html", str(out), "--force"]) == 0
    assert out.read_text() == one_page.read_text()  # the same record, the same page
    assert "wrote" in capsys.readouterr().out
    link = tmp_path / "link.html"
    link.symlink_to(out)
    assert main(["replay", str(one_turn), "--html", str(link), "--force"]) == 2
    assert "symbolic link" in capsys.readouterr().err
    assert link.is_symlink() and out.read_text() == one_page.read_text()


def test_a_page_on_standard_output_sends_the_report_to_stderr(one_turn, one_page, capsys):
    assert main(["replay", str(one_turn), "--html", "-"]) == 0
    captured = capsys.readouterr()
    assert captured.out == one_page.read_text()
    assert "1 turns" in captured.err


@pytest.mark.parametrize(("edit", "expect"), [
    (lambda d: d["turns"].update(pacman=[], readings=[]), "at least turn 0"),
    (lambda d: d.update(format="nope"), "format"),
])
def test_a_bad_record_is_one_line_and_writes_no_page(game, tmp_path, capsys, edit, expect):
    data = json.loads(game.read_text())
    edit(data)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    out = tmp_path / "bad.html"
    assert main(["replay", str(bad), "--html", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expect in err and "Traceback" not in err
    assert not out.exists() and list(tmp_path.iterdir()) == [bad]


def test_every_mark_of_the_template_is_filled_in_and_a_name_is_not_read_as_one(one_turn):
    name = "REPLAY_TITLE /*REPLAY_DATA*/ <b>"
    page = build_page(ReplayData(read_record(one_turn)), name)
    assert "<title>REPLAY_TITLE /*REPLAY_DATA*/ &lt;b&gt; - ghostbusters replay</title>" in page
    data = re.search(r'id="replay-data">(.*?)</script>', page, re.S).group(1)
    assert json.loads(data)["name"] == name
    assert "REPLAY_" not in page.replace("REPLAY_TITLE /*REPLAY_DATA*/", "")


def test_indexed_png_keeps_the_pixels_and_falls_back_to_rgb_past_256_colours():
    from ghostbusters.display.png import encode_indexed

    rng = np.random.default_rng(0)
    few = rng.integers(0, 4, (9, 7, 3), dtype=np.uint8) * 60  # 64 colours at most
    many = rng.integers(0, 256, (40, 40, 3), dtype=np.uint8)  # ~1600 colours
    for rgb, colour_type in ((few, 3), (many, 2)):
        png = encode_indexed(rgb)
        assert png[25] == colour_type  # IHDR's colour type: 3 indexed, 2 RGB
        assert np.array_equal(decode(png), rgb)


# -- in a browser ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def browser():
    sync_api = pytest.importorskip("playwright.sync_api", reason="Playwright is not installed")
    if shutil.which(CHROMIUM) is None:
        pytest.skip(f"no Chromium at {CHROMIUM}")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture
def open_page(browser):
    opened = []

    def go(path):
        tab = browser.new_page(viewport={"width": 1280, "height": 900})
        errors: list[str] = []
        tab.on("pageerror", lambda e: errors.append(str(e)))
        tab.on("request", lambda r: errors.append("request " + r.url)
               if not r.url.startswith(("file:", "data:", "blob:")) else None)
        tab.goto(path.as_uri())
        opened.append((tab, errors))
        return tab

    yield go
    for tab, errors in opened:
        assert errors == []
        tab.close()


def shown(tab, turn, view, viterbi, ghosts) -> np.ndarray:
    """Wait for the page to have drawn that state; its canvas's pixels."""
    tab.wait_for_function(f"document.body.dataset.shown === '{turn},{view},{int(viterbi)},{int(ghosts)}'",
                          timeout=10_000)
    url = tab.evaluate("document.getElementById('frame').toDataURL('image/png')")
    return decode(base64.b64decode(url.split(",", 1)[1]))


def check(tab, data: ReplayData, turn: int, view: str, viterbi: bool, ghosts: bool) -> None:
    """The page shows, pixel for pixel, the engine's frame of that turn, view and overlays."""
    assert np.array_equal(shown(tab, turn, view, viterbi, ghosts),
                          expected(data, turn, view, viterbi, ghosts))


def readings_shown(tab) -> list[str]:
    return tab.eval_on_selector_all("#now-readings li", "els => els.map(e => e.dataset.reading)")


def test_the_page_scrubs_to_a_turn_and_shows_the_engines_frame(game, page, open_page):
    rec = read_record(game)
    data = ReplayData(rec)
    tab = open_page(page)
    check(tab, data, 0, "filtered", False, False)
    for _ in range(6):
        tab.keyboard.press("ArrowRight")
    tab.keyboard.press("ArrowLeft")
    check(tab, data, 5, "filtered", False, False)
    assert readings_shown(tab) == [rec.sensor.format(r) for r in rec.evidence(5).reading_list()]
    assert tab.inner_text("#rows tr.current td") == "5"
    for key in ("s", "v", "g"):  # the replay window's keys
        tab.keyboard.press(key)
    check(tab, data, 5, "smoothed", True, True)
    tab.check("input[name=view][value=off]")
    tab.uncheck("#viterbi")
    check(tab, data, 5, "off", False, True)
    tab.eval_on_selector("#turn", "s => { s.value = '8'; s.dispatchEvent(new Event('input')); }")
    tab.keyboard.press("b")  # beliefs back on: the view they were last in
    tab.keyboard.press("v")
    check(tab, data, 8, "smoothed", True, True)
    assert readings_shown(tab) == [rec.sensor.format(r) for r in rec.evidence(8).reading_list()]
    tab.keyboard.press("End")
    tab.keyboard.press("s")
    tab.keyboard.press("g")
    last = rec.turns - 1
    check(tab, data, last, "filtered", True, False)


def test_the_page_plays_to_the_end_and_stops(page, open_page):
    tab = open_page(page)
    shown(tab, 0, "filtered", False, False)
    for _ in range(5):
        tab.keyboard.press("+")  # 8 turns/s * 1.5**5: the ten turns in under a second
    tab.keyboard.press(" ")
    shown(tab, 9, "filtered", False, False)
    tab.wait_for_function("document.getElementById('play').textContent === 'play'", timeout=10_000)


def test_a_one_turn_record_without_true_cells(one_turn, one_page, open_page):
    data = ReplayData(read_record(one_turn))
    tab = open_page(one_page)
    check(tab, data, 0, "filtered", False, False)
    tab.keyboard.press("ArrowRight")
    tab.keyboard.press("g")  # nothing to show: the toggle is off and disabled
    tab.keyboard.press("v")
    check(tab, data, 0, "filtered", True, False)
    assert tab.is_disabled("#ghosts")
    assert tab.evaluate("window.pwned === undefined")
    assert HOSTILE in tab.inner_text("#facts")
