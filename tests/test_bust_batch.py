"""Bust mode over a batch: the batch's rules, evidence, beliefs and advice are the one game's,
row by row, bit for bit, whatever the batch (1, 7, or one game at a time)."""

from __future__ import annotations

import numpy as np
import pytest

from ghostbusters.evidence import BustTurns, Evidence
from ghostbusters.experiments.bust_compare import run_bust_comparison
from ghostbusters.game.bust import BustGame, Busts
from ghostbusters.game.bust_advisor import BustAdvisor
from ghostbusters.game.bust_batch import ExactBusts, play_busts
from ghostbusters.game.rules import streams
from ghostbusters.inference.spec import make_inference
from ghostbusters.world import World

WORLDS = {  # one model; a context-dependent model beside another; a board past ALL_CELLS_LIMIT
    "room": ("room", "clockwise", 2),
    "mixed": ("maze", "dispersing;gosouth", 2),
    "large": ("open:40x30:2", "random", 2),
}


def _one_at_a_time(world, inference, probe, bust_at, seeds, max_actions):
    out = []
    for seed in seeds:
        game = BustGame(world, make_inference(inference), seed)
        finished = BustAdvisor(probe, bust_at).play(game, max_actions)
        out.append((finished, game.readings_taken, game.wrong_busts, game.score,
                    game.readings_taken + game.wrong_busts + int(game.busted.sum())))
    return out


def _batched(world, inference, probe, bust_at, seeds, max_actions, size):
    out = []
    for i in range(0, len(seeds), size):
        results = play_busts(world, lambda: make_inference(inference),
                             BustAdvisor(probe, bust_at), seeds[i:i + size], max_actions)
        out += [(r.finished, r.probes, r.misses, r.score, r.actions) for r in results]
    return out


@pytest.mark.parametrize(("name", "inference", "probe"), [
    ("room", "exact", "info"), ("room", "exact", "likely"), ("mixed", "exact", "info"),
    ("large", "exact", "info"), ("room", "particle:particles=200", "info")])
def test_batch_1_and_7_play_the_games_one_at_a_time_plays(name, inference, probe):
    layout, ghosts, count = WORLDS[name]
    world = World.from_spec(layout, ghosts, "colour", count)
    seeds = list(range(4 if name == "large" else 9))
    max_actions = 15 if name == "large" else 120
    bust_at = 0.02 if name == "large" else 0.5  # (1,200 cells: bust on a faint hint)
    alone = _one_at_a_time(world, inference, probe, bust_at, seeds, max_actions)
    assert _batched(world, inference, probe, bust_at, seeds, max_actions, 3 if name == "large"
                    else 7) == alone
    assert _batched(world, inference, probe, bust_at, seeds, max_actions, 1) == alone
    assert len(set(alone)) > 1  # the games diverge


def test_the_first_games_of_room_are_todays():
    """The probes of seeds 0-5 on room (2 clockwise ghosts, info / likely at 0.5), as the
    one-game-at-a-time path played them before the batch."""
    world = World.from_spec("room", "clockwise", "colour", 2)
    seeds = list(range(6))
    info = [r[1] for r in _batched(world, "exact", "info", 0.5, seeds, 300, 4)]
    likely = [r[1] for r in _batched(world, "exact", "likely", 0.5, seeds, 300, 4)]
    assert info == [15, 7, 16, 16, 17, 10]
    assert likely == [30, 52, 85, 35, 56, 42]


def test_diverging_rows_keep_each_games_beliefs_and_state():
    """Scripted actions that differ by game (probe, bust, a time step, over): every row of
    the batch's exact filter and state is that game's own, bit for bit."""
    world = World.from_spec("room", "dispersing;clockwise", "colour", 2)
    seeds = [3, 8, 11, 20, 21]
    size = len(seeds)
    busts, beliefs = Busts(world, size), ExactBusts(world, size)
    rows = np.arange(size)
    games = [streams(s) for s in seeds]
    busts.start(rows, [g.world for g in games])
    beliefs.start(rows, games)
    beliefs.elapse(rows, busts.time_step(rows))
    alone = [BustGame(world, make_inference("exact"), s) for s in seeds]
    rng = np.random.default_rng(0)
    mixed = False  # some games over while others play
    for _ in range(60):
        kinds = rng.integers(3, size=size)  # 0 probe, 1 bust, 2 a time step
        playing = np.flatnonzero(~busts.won)
        mixed |= 0 < playing.size < size
        cells = rng.integers(world.n, size=size)
        for b in playing.tolist():  # a bust on a ghost now and then, so games end
            if kinds[b] == 1 and rng.random() < 0.3:
                cells[b] = busts.ghosts[b][busts.ghosts[b] >= 0][0]
        probing = playing[kinds[playing] == 0]
        busting = playing[kinds[playing] == 1]
        waiting = playing[kinds[playing] == 2]
        beliefs.elapse(probing, busts.time_step(probing))
        beliefs.observe(probing, busts.read(probing, cells[probing]))
        beliefs.observe(busting, busts.bust(busting, cells[busting])[1])
        beliefs.elapse(waiting, busts.time_step(waiting))
        for b in playing.tolist():
            game = alone[b]
            if kinds[b] == 2:
                game.wait()
            else:
                (game.probe, game.bust)[kinds[b]](int(cells[b]))
        for b, game in enumerate(alone):
            assert np.array_equal(beliefs.beliefs(np.array([b]))[0], game.beliefs)
            assert np.array_equal(busts.ghosts[b], game.ghosts)
            assert (busts.score[b], busts.turn[b]) == (game.score, game.turn)
    assert mixed and busts.won.any()


def test_batch_evidence_is_each_games_evidence():
    world = World.from_spec("room", "clockwise", "colour", 2)
    board, sensor = world.board, world.sensor
    captured = np.array([[False, False], [True, False], [False, True]])
    turn = np.array([1, 4, 9])
    cells = np.array([0, 33, 69])
    readings = np.array([[1, 2], [3, 0], [2, 1]])
    for turns in (BustTurns(board, sensor, turn, captured),
                  BustTurns(board, sensor, turn, captured, readings, sensed_at=cells),
                  BustTurns(board, sensor, turn, captured, busted_at=cells)):
        like = turns.likelihoods()
        resets = turns.reset_rows(np.arange(3))
        for b in range(3):
            ev = turns.game(b)
            assert isinstance(ev, Evidence) and ev.turn == turn[b]
            assert np.array_equal(like[b], ev.likelihoods())
            assert np.array_equal(resets[b], ev.uniform())
    assert turns.game(1).ruled_out == (33,)
    probe = BustTurns(board, sensor, turn, captured, readings, sensed_at=cells).game(1)
    assert probe.readings.tolist() == [-1, 0] and probe.sensed_at == 33


def test_compare_bust_does_not_depend_on_the_batch():
    world = World.from_spec("room", "clockwise", "colour", 2)
    tables = [run_bust_comparison(world, 12, 5, bust_at=(0.3, 0.5), batch=b).to_dict(timing=False)
              for b in (1, 5, 256)]
    assert tables[0] == tables[1] == tables[2]
    assert tables[0]["rows"][0]["games"] == 12


def test_compare_bust_refuses_a_batch_below_one():
    from ghostbusters.errors import GhostbustersError

    with pytest.raises(GhostbustersError, match="batch must be at least 1"):
        run_bust_comparison(World.from_spec("room", "clockwise", "colour"), 3, batch=0)
