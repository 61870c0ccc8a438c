"""The belief scale, by rendered pixels: linear by default (brightness says probability), log
as an option (``--belief-scale``, key L); the most likely markers on by default; the window's
defaults shared by ``snapshot`` and ``ghostbusters.show()``."""

from __future__ import annotations

import inspect

import numpy as np
import pygame
import pytest

from ghostbusters.board import load_layout
from ghostbusters.cli import build_parser, main
from ghostbusters.display import colours as pal
from ghostbusters.display.board_view import BoardView, Frame
from ghostbusters.display.defaults import DEFAULTS
from ghostbusters.display.frame import MostLikely
from ghostbusters.display.window import PlaySetup, make_play_window
from ghostbusters.errors import GhostbustersError
from ghostbusters.models.ghosts import make_ghost_model
from ghostbusters.models.sensors import make_sensor
from ghostbusters.world import World

pytestmark = pytest.mark.usefixtures("pygame_display")
CELL = 24
#: Within this many levels of 255 per channel a cell "is background" (the floor colour):
#: a thousandth of the peak moves it by 0.001 * (hue - floor) < 1 level before rounding.
BACKGROUND_TOLERANCE = 1


@pytest.fixture(scope="module")
def hunt():
    return load_layout("smallHunt")


def pixels(view: BoardView, beliefs: np.ndarray, overlays=()) -> np.ndarray:
    surface = pygame.Surface(view.size)
    view.draw(surface, Frame(beliefs=beliefs, overlays=overlays))
    return pygame.surfarray.array3d(surface)


def centre(rgb: np.ndarray, view: BoardView, cell: int) -> np.ndarray:
    x, y = view.centre(cell)
    return rgb[x, y].astype(int)


def three_cells(board) -> tuple[np.ndarray, int, int, int]:
    """One ghost's beliefs with a peak, a cell at 0.3 of it and one at 1/1000 of it."""
    peak, mid, faint = 5, 20, 40
    b = np.zeros((1, board.n))
    b[0, [peak, mid, faint]] = [1.0, 0.3, 1e-3]
    return b / b.sum(), peak, mid, faint


@pytest.mark.parametrize("scale", pal.SCALES)
def test_the_peak_is_the_brightest_cell_on_either_scale(hunt, scale):
    b, peak, mid, faint = three_cells(hunt)
    view = BoardView(hunt, CELL, 1, belief_scale=scale)
    rgb = pixels(view, b)
    hue = np.array(pal.ghost_colour(0))
    assert (centre(rgb, view, peak) == hue).all()
    brightness = [centre(rgb, view, c).sum() for c in (peak, mid, faint)]
    assert brightness[0] > brightness[1] > brightness[2] >= np.sum(pal.FLOOR)


def test_a_thousandth_of_the_peak_is_background_by_default_and_visible_on_the_log_scale(hunt):
    b, peak, mid, faint = three_cells(hunt)
    floor = np.array(pal.FLOOR)
    linear = BoardView(hunt, CELL, 1)
    assert linear.belief_scale == "linear"
    rgb = pixels(linear, b)
    assert np.abs(centre(rgb, linear, faint) - floor).max() <= BACKGROUND_TOLERANCE
    # 0.3 of the peak: the floor moved 0.08 + 0.92 * 0.3 of the way to the hue, exactly.
    hue = np.array(pal.ghost_colour(0))
    alpha = pal.LINEAR_FLOOR + (1 - pal.LINEAR_FLOOR) * 0.3
    assert (centre(rgb, linear, mid) == np.rint(floor * (1 - alpha) + hue * alpha)).all()
    log = BoardView(hunt, CELL, 1, belief_scale="log")
    rgb = pixels(log, b)
    # The log scale's floor strength: 10% of the way to the hue, 20+ levels in a channel.
    assert np.abs(centre(rgb, log, faint) - floor).max() >= 20


def test_at_turn_0_only_the_cells_of_real_mass_glow(hunt):
    """smallHunt's first reading (seed 0, 4 ghosts) lights 42-48 cells of 59 per ghost on the
    log scale; on the default scale a ghost lights fewer than half the board, every cell with
    a tenth of its peak or more by at least the floor strength, and leaves the cells under
    1/200 of its peak background."""
    window = make_play_window(PlaySetup(World(hunt, (make_ghost_model("clockwise"),) * 4,
                                              make_sensor("sonar")), seed=0))
    beliefs = window.match.event.beliefs
    floor = np.array(pal.FLOOR)
    for g in range(4):
        rel = beliefs[g] / beliefs[g].max()
        lift = np.abs(np.array(pal.ghost_colour(g)) - floor).max()
        lit = {}
        for scale in pal.SCALES:
            view = BoardView(hunt, CELL, 1, belief_scale=scale)
            rgb = pixels(view, beliefs[g:g + 1])
            diff = np.array([np.abs(centre(rgb, view, c) - floor).max() for c in range(hunt.n)])
            lit[scale] = diff
        assert (lit["log"] > 8).sum() >= 40  # the old default: nearly the whole board glows
        assert (lit["linear"] > 8).sum() < hunt.n / 2
        assert (lit["linear"][rel >= pal.LINEAR_CUTOFF] >= pal.LINEAR_FLOOR * lift - 1).all()
        assert (lit["linear"][rel < 1 / 200] <= BACKGROUND_TOLERANCE).all()


def test_key_l_switches_the_scale_in_every_pane_and_its_legend(hunt):
    window = make_play_window(PlaySetup(World(hunt, (make_ghost_model("clockwise"),) * 2,
                                              make_sensor("sonar")), specs=["exact", "exact"]))
    assert ("L", "belief scale: linear (brightness = probability) / log") in window.help_rows()
    height = window.view.status_height
    before = pygame.surfarray.array3d(window.draw()).copy()
    window.key("l", "l")
    assert window.belief_scale == "log" and all(v.belief_scale == "log" for v in window.views)
    after = pygame.surfarray.array3d(window.draw())
    assert (before != after).any()
    assert "peak (log, L)" in {key[0] for key in window.view._texts}
    assert window.view.status_height == height  # the legend keeps its layout
    window.resize(900, 700)  # new views keep the scale
    assert all(v.belief_scale == "log" for v in window.views)
    window.key("l", "l")
    assert window.belief_scale == "linear"


def test_most_likely_markers_are_on_by_default_and_n_hides_them(hunt):
    window = make_play_window(PlaySetup(World(hunt, (make_ghost_model("clockwise"),) * 2,
                                              make_sensor("sonar"))))
    assert window.numbers and all(f.overlay(MostLikely) for f in window.frames())
    window.key("n")
    assert not window.numbers and not any(f.overlay(MostLikely) for f in window.frames())


def test_snapshot_takes_the_scale_and_the_markers_with_the_windows_defaults(tmp_path, capsys):
    args = build_parser().parse_args(["snapshot", "out.png"])
    assert (args.belief_scale, args.numbers, args.palette, args.zoom, args.show_ghosts) == (
        DEFAULTS.belief_scale, DEFAULTS.numbers, DEFAULTS.palette, DEFAULTS.zoom,
        DEFAULTS.show_ghosts)
    shots = {}
    for name, extra in (("default", []), ("log", ["--belief-scale", "log"]),
                        ("plain", ["--no-numbers"]), ("linear", ["--belief-scale", "linear"])):
        out = tmp_path / f"{name}.png"
        assert main(["snapshot", "--turn", "2", *extra, str(out)]) == 0
        shots[name] = out.read_bytes()
    assert shots["default"] == shots["linear"]
    assert shots["default"] != shots["log"] and shots["default"] != shots["plain"]
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_info:
        main(["snapshot", "--belief-scale", "gamma", str(tmp_path / "x.png")])
    assert exit_info.value.code == 2
    assert "invalid choice: 'gamma'" in capsys.readouterr().err


def test_show_takes_the_windows_options_and_defaults(hunt):
    from ghostbusters.display import notebook
    from ghostbusters.game.agents import make_agent
    from ghostbusters.game.loop import GameSession, Hunter
    from ghostbusters.inference.spec import make_inference

    defaults = {k: p.default for k, p in inspect.signature(notebook.frame).parameters.items()
                if k != "session"}
    assert defaults == {"show_ghosts": DEFAULTS.show_ghosts, "zoom": DEFAULTS.zoom,
                        "palette": DEFAULTS.palette, "belief_scale": DEFAULTS.belief_scale,
                        "numbers": DEFAULTS.numbers}
    setup = {f.name: f.default for f in PlaySetup.__dataclass_fields__.values()}
    assert all(setup[k] == v for k, v in defaults.items() if k in setup)
    session = GameSession(World(hunt, (make_ghost_model("clockwise"),) * 2, make_sensor("sonar")),
                          Hunter(make_inference("exact"), make_agent("greedy")), seed=1)
    session.start()
    shown = notebook.frame(session)
    assert not np.array_equal(shown, notebook.frame(session, belief_scale="log"))
    assert not np.array_equal(shown, notebook.frame(session, numbers=False))
    pytest.importorskip("PIL")
    with pytest.raises(GhostbustersError, match="show\\(\\): unknown option 'scale'"):
        notebook.show(session, scale="log")
    assert notebook.show(session).size == shown.shape[1::-1]
