"""The display's parts: the camera, layers that draw themselves and own their legend entries,
the frame of core fields plus overlays, the one renderer, and views that declare their own
command-line options."""

from __future__ import annotations

import numpy as np
import pygame
import pytest

from ghostbusters.board import load_layout
from ghostbusters.cli import build_parser, main
from ghostbusters.display import colours as pal
from ghostbusters.display import layers as lay
from ghostbusters.display.board_view import BoardView
from ghostbusters.display.board_view import render_frame as board_view_render_frame
from ghostbusters.display.camera import Camera
from ghostbusters.display.frame import Frame, MostLikely, Pacman, Paths, Probes, TrueGhosts
from ghostbusters.display.render import FrameSpec, render_frame, surface_rgb
from ghostbusters.display.shell import VIEWS, views


@pytest.fixture(scope="module")
def hunt():
    return load_layout("smallHunt")


def rgb_of(view: BoardView, frame: Frame) -> np.ndarray:
    surface = pygame.Surface(view.size)
    view.draw(surface, frame)
    return surface_rgb(surface)


def test_the_camera_maps_every_cell_to_its_pixels_and_back(hunt):
    camera = Camera(hunt, 20)
    assert camera.whole and camera.board_size == (20 * hunt.width, 20 * hunt.height)
    assert [camera.cell_at(camera.centre(i)) for i in range(hunt.n)] == list(range(hunt.n))
    assert camera.cell_rects(np.arange(hunt.n)).tolist() == [
        list(camera.cell_rect(i)) for i in range(hunt.n)]
    seen = Camera(hunt, 40, viewport=(200, 120))  # 5 x 3 cells of the board
    assert not seen.whole and seen.visible() == (0, 5, 0, 3)
    seen.pan(10_000, 10_000)  # clamped to the board's far corner
    assert seen.visible() == (hunt.width - 5, hunt.width, hunt.height - 3, hunt.height)
    seen.pan(-80, -40)  # two columns left, one row up: the view keeps its size
    assert seen.visible() == (hunt.width - 7, hunt.width - 2, hunt.height - 4, hunt.height - 1)
    mask = seen.visible_mask()
    assert mask.sum() == seen.visible_cells().size and all(
        mask[seen.cell_at(seen.centre(i))] for i in seen.visible_cells().tolist())
    assert Camera(hunt, 20).visible_mask() is None  # seen whole: every cell


def test_overlays_by_keyword_are_the_overlay_objects(hunt):
    beliefs = np.full((2, hunt.n), 1.0 / hunt.n)
    ghosts = np.array([3, -1])
    explicit = Frame(beliefs, readings=(4, None), overlays=(
        Pacman(0, 3), TrueGhosts(ghosts), Paths([[1, 2, 3]]), Probes({5: pal.ADVICE}), MostLikely()))
    keywords = Frame(beliefs, readings=(4, None), pacman=0, facing=3, ghosts=ghosts,
                     paths=[[1, 2, 3]], marks={5: pal.ADVICE}, numbers="argmax")
    assert keywords.pacman == 0 and keywords.ghosts is ghosts and keywords.numbers == "argmax"
    assert Frame(beliefs).ghosts is None and Frame(beliefs).marks == {}
    view = BoardView(hunt, 20, 2)
    assert np.array_equal(rgb_of(view, explicit), rgb_of(view, keywords))
    assert not np.array_equal(rgb_of(view, explicit), rgb_of(view, Frame(beliefs, readings=(4, None))))


class Halo(lay.Layer):
    """A plug-in layer: a white square on cell 0 of frames that carry a ``HaloAt``."""

    depth = 95
    drawn = 0

    def draw(self, surface, camera, frame):
        if frame.overlay(HaloAt) is not None:
            Halo.drawn += 1
            surface.fill((255, 255, 255), camera.cell_rect(0))

    def legend(self):
        return (lay.LegendEntry("halo, a test's own entry", lambda target, box, line: None),)


class HaloAt:
    pass


def test_a_new_layer_draws_itself_and_adds_its_own_legend_entry(hunt):
    beliefs = np.full((1, hunt.n), 1.0 / hunt.n)
    plain = BoardView(hunt, 24, 1, legend=lay.HUNT_LEGEND)
    more = BoardView(hunt, 24, 1, legend=(*lay.HUNT_LEGEND, Halo))
    assert [type(layer).depth for layer in more.layers] == sorted(
        type(layer).depth for layer in more.layers)
    # Its entry is in the legend's rows (laid out, its label rendered), the others' too.
    labels = [e.label for row in more.status.rows for e, _ in row]
    assert labels[-1] == "halo, a test's own entry" and labels[:-1] == [
        e.label for row in plain.status.rows for e, _ in row]
    assert ("halo, a test's own entry", pal.DIM_TEXT, True) in more._texts
    frame = Frame(beliefs, overlays=(HaloAt(),))
    image = rgb_of(more, frame)
    r = more.cell_rect(0)
    assert Halo.drawn == 1 and tuple(image[r.centery, r.centerx]) == (255, 255, 255)
    # A frame without its overlay draws what a view without the layer draws.
    top = plain.board_size[1]
    assert np.array_equal(rgb_of(more, Frame(beliefs))[:top], rgb_of(plain, Frame(beliefs))[:top])


def test_each_views_legend_comes_from_its_layers(hunt):
    """No legend entry is written twice: every view's LEGEND names layers, and the entries
    they give are the legend's rows, in that order (a one-ghost board has no outline)."""
    for name, cls in views().items():
        view = BoardView(hunt, 24, 2, legend=cls.LEGEND)
        labels = [e.label for row in view.status.rows for e, _ in row]
        by_kind = {type(layer): layer for layer in view.layers}
        assert labels == [e.label for k in cls.LEGEND for e in by_kind[k].legend()], name
        one = BoardView(hunt, 24, 1, legend=cls.LEGEND)
        assert "2nd ghost there too" not in [e.label for row in one.status.rows for e, _ in row]
    assert BoardView(hunt, 24, 2, legend=()).status.rows == []


def test_one_renderer_draws_the_surface_and_the_array(hunt):
    frame = Frame(np.full((2, hunt.n), 1.0 / hunt.n), pacman=hunt.pacman_start, readings=(3, 4))
    surface = board_view_render_frame(hunt, frame, 20)
    assert np.array_equal(surface_rgb(surface), render_frame(FrameSpec(hunt, frame, cell=20)))
    again = board_view_render_frame(hunt, Frame(np.zeros((2, hunt.n))), 20)
    assert np.array_equal(surface_rgb(surface), render_frame(FrameSpec(hunt, frame, cell=20)))
    assert not np.array_equal(surface_rgb(again), surface_rgb(surface))  # its own Surface


def test_every_view_declares_its_options_for_play_and_snapshot():
    parser = build_parser()
    sub = next(a for a in parser._actions if hasattr(a, "choices") and isinstance(a.choices, dict)
               and "play" in a.choices)
    for command in ("play", "snapshot"):
        options = {o for a in sub.choices[command]._actions for o in a.option_strings}
        assert {"--probe", "--probe-script", "--mode", "--replay", "--stationary", "--agent",
                "--view"} <= options
        assert ("--compare" in options) == (command == "play")
        assert ({"--smoothed", "--viterbi"} <= options) == (command == "snapshot")


def test_a_view_registered_with_its_own_option_gets_it_on_the_command_line(capsys):
    seen = {}

    def arguments(p, command):
        p.add_argument("--glow", type=int, default=0, help="a test view's own option")

    def launch(args, view):
        seen["glow"] = args.glow
        return 0

    VIEWS.register("glowing", "ghostbusters.display.window:PlayWindow", help="a test's view",
                   launch=launch, arguments=arguments)
    try:
        assert main(["play", "--view", "glowing", "--glow", "3"]) == 0
        assert seen == {"glow": 3}
    finally:
        VIEWS.unregister("glowing")
    with pytest.raises(SystemExit) as exit_:  # gone with its view
        main(["play", "--glow", "3"])
    assert exit_.value.code == 2 and "unrecognized arguments: --glow 3" in capsys.readouterr().err


def test_a_message_takes_the_place_of_the_turn_and_the_readings(hunt):
    from ghostbusters.display.frame import Message

    beliefs = np.full((1, hunt.n), 1.0 / hunt.n)
    told = BoardView(hunt, 24, 1)
    image = rgb_of(told, Frame(beliefs, readings=(3,), overlays=(Message(("unique: one class",)),)))
    assert ("unique: one class", pal.DIM_TEXT, True) in told._texts
    assert not any(key[0].startswith(("turn ", " 1: ")) for key in told._texts)
    plain = BoardView(hunt, 24, 1)
    other = rgb_of(plain, Frame(beliefs, readings=(3,)))
    assert ("turn 0    score 0", pal.DIM_TEXT, False) in plain._texts
    top = told.board_size[1]
    assert np.array_equal(image[:top], other[:top]) and not np.array_equal(image, other)
