"""Bust mode: the rules without a window, probe evidence against brute force, clicks."""

from __future__ import annotations

import numpy as np
import pygame
import pytest

from ghostbusters.board import load_layout
from ghostbusters.display import colours as pal
from ghostbusters.display.bust import (
    READING_COST,
    WRONG_BUST_COST,
    BustGame,
    BustWindow,
)
from ghostbusters.display.export import open_recording
from ghostbusters.errors import GhostbustersError
from ghostbusters.inference.spec import make_inference
from ghostbusters.models.ghosts import make_ghost_model
from ghostbusters.models.sensors import make_sensor
from ghostbusters.world import World


@pytest.fixture(scope="module")
def board():
    return load_layout("room")


def game(board, seed=0, ghosts=1, inference="exact") -> BustGame:
    world = World(board, (make_ghost_model("clockwise"),) * ghosts, make_sensor("colour"))
    return BustGame(world, make_inference(inference), seed)


def test_reading_costs_a_point_and_a_time_step(board):
    g = game(board)
    assert g.turn == 1 and g.score == 0
    readings = g.probe(5)
    assert len(readings) == 1 and readings[0] in range(4)
    assert g.score == -READING_COST and g.turn == 2 and g.readings_taken == 1
    g.wait()
    assert g.score == -READING_COST and g.turn == 3


def test_wrong_bust_costs_and_right_bust_wins(board):
    g = game(board, seed=4)
    truth = int(g.ghosts[0])
    wrong = (truth + 1) % board.n
    assert g.bust(wrong) is False
    assert g.score == -WRONG_BUST_COST and not g.over
    assert g.bust(truth) is True
    assert g.won and g.over and g.score == -WRONG_BUST_COST
    assert not g.beliefs.any()
    with pytest.raises(GhostbustersError):
        g.probe(0)


def test_two_ghosts_one_busted_keeps_tracking_the_other(board):
    g = game(board, seed=2, ghosts=2)
    assert g.bust(int(g.ghosts[0]))
    assert not g.over
    r = g.probe(3)
    assert r[0] is None and r[1] is not None
    b = g.beliefs
    assert not b[0].any() and b[1].sum() == pytest.approx(1.0)


def test_beliefs_match_the_forward_algorithm_with_no_cell_ruled_out(board):
    """Probe evidence: P(X_t | e_1:t) with the sensor read at the probed cell."""
    g = game(board, seed=7)
    model, sensor = g.ghost_models[0], g.sensor
    trans = model.table(board).matrix()
    table = sensor.table(board)
    b = np.full(board.n, 1.0 / board.n) @ trans
    np.testing.assert_allclose(g.beliefs[0], b, atol=1e-12)
    rng = np.random.default_rng(1)
    for cell in rng.integers(board.n, size=8).tolist():
        r = g.probe(cell)[0]
        b = b @ trans
        b = b * table[board.manhattan(cell), r]
        b /= b.sum()
        np.testing.assert_allclose(g.beliefs[0], b, atol=1e-12)
    assert g.inference.stats()["resets"] == 0


def test_probed_cell_keeps_its_mass(board):
    g = game(board, seed=3)
    here = int(g.ghosts[0])
    for _ in range(3):
        g.probe(int(g.ghosts[0]))
    # A probe on the ghost's own cell makes that neighbourhood likely; it is never ruled out.
    assert g.beliefs[0][int(g.ghosts[0])] > 0
    assert here >= 0


def click(w, pos) -> None:
    """A left click: pressed and released where it was pressed (a drag would pan)."""
    w.handle(pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1, pos=pos))
    w.handle(pygame.event.Event(pygame.MOUSEBUTTONUP, button=1, pos=pos))


def test_bust_window_clicks_and_keys(board, tmp_path):
    pygame.display.init()
    try:
        w = BustWindow(lambda s: game(board, seed=s), 0,
                       recording=open_recording(tmp_path))
        cell = 10
        pos = w.view.centre(cell)
        click(w, pos)
        assert w.game.readings_taken == 1 and w.game.score == -1
        surface = w.draw()
        label = w.game.sensor.labels[w.game.readings[0]]
        r = w.view.cell_rect(cell)
        frame = (r.x + 1 + max(3, w.view.cell // 8) // 2, r.centery)  # the reading's frame
        assert tuple(surface.get_at(frame))[:3] == pal.READING_COLOURS[label]
        truth = int(w.game.ghosts[0])
        w.handle(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_b, unicode="b", mod=0))
        assert w.armed
        click(w, w.view.centre(truth))
        assert w.game.won and not w.armed
        w.draw()  # the win banner
        assert len(list(tmp_path.glob("*.png"))) == 3  # the start, the probe, the bust
        w.key("r")
        assert w.game.seed == 1 and not w.game.over
        w.key("q")
        assert not w.running
    finally:
        pygame.display.quit()


def test_key_a_shows_the_advisors_suggestion_on_the_board(board):
    from ghostbusters.display import colours as pal
    from ghostbusters.game.bust_advisor import BustAdvisor

    w = BustWindow(lambda s: game(board, seed=s), 3)
    assert w.frame().marks == {} and "advice" not in w.frame().note
    w.key("a", "a")
    action, cell = BustAdvisor().suggest(w.game)
    frame = w.frame()
    assert frame.marks.get(cell) == pal.ADVICE
    x, y = board.cell(cell)
    assert f"advice: {'BUST' if action == 'bust' else 'probe'} ({x},{y})" in frame.note
    w.draw()
    w.key("a", "a")
    assert "advice" not in w.frame().note
    assert any(k.label == "A" and "advisor" in k.action for k in w.KEYS)
