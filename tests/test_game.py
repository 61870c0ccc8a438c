"""The game: rules, scoring, captures, determinism, listeners, and the greedy hunter's results."""

from __future__ import annotations

import numpy as np
import pytest

from ghostbusters.board import load_layout, parse_layout
from ghostbusters.errors import GhostbustersError
from ghostbusters.game.agents import make_agent
from ghostbusters.game.loop import GameSession, Hunter, Listener, Watcher, play_game
from ghostbusters.game.rules import CAPTURE_POINTS, Game, streams
from ghostbusters.inference.spec import make_inference
from ghostbusters.models.ghosts import make_ghost_model
from ghostbusters.models.sensors import Sonar
from ghostbusters.world import World


class Tape(Listener):
    """Keeps every turn's evidence and true ghost cells."""

    def __init__(self):
        self.turns = []
        self.result = None

    def on_turn(self, event):
        self.turns.append((event.evidence, tuple(event.ghosts.tolist()), event.score, event.move))

    def plain(self):
        """The turns with each evidence as plain data (comparable between games)."""
        return [(ev.to_plain(), *rest) for ev, *rest in self.turns]

    def on_end(self, result):
        self.result = result


def _play(seed, layout="smallHunt", ghost="clockwise", agent="greedy", listeners=(),
          sensor=None, **kw):
    board = load_layout(layout)
    models = [make_ghost_model(ghost)] * len(board.ghost_starts)
    hunter = Hunter(make_inference("exact"), make_agent(agent))
    world = World(board, tuple(models), sensor or Sonar(), **kw)
    return play_game(world, hunter, seed=seed, listeners=listeners)


def test_same_seed_same_game_other_seed_other_game():
    tapes = [Tape(), Tape(), Tape()]
    for tape, seed in zip(tapes, (4, 4, 5)):
        _play(seed, agent="random", listeners=[tape], max_moves=60)
    assert tapes[0].plain() == tapes[1].plain()
    assert tapes[0].result == tapes[1].result
    assert tapes[0].plain() != tapes[2].plain()


def test_watchers_do_not_change_the_game():
    plain, watched = Tape(), Tape()
    _play(9, listeners=[plain])
    watcher = Watcher(make_inference("exact-ghost"), k=0)
    _play(9, listeners=[watched, watcher])
    assert plain.plain() == watched.plain()
    assert watcher.last is not None and watcher.last.evidence is watched.turns[-1][0]


def test_capture_by_pacmans_move():
    board = parse_layout("%%%%\n%PG%\n%%%%\n")
    game = Game(World(board, (make_ghost_model("stationary"),), Sonar()), streams(0).world)
    assert game.evidence.reading(0) is not None
    caught = game.step(3)  # East, onto the ghost
    assert caught == [0] and game.won and game.over
    assert game.score == CAPTURE_POINTS - 1
    assert game.evidence.reading_list() == [None]


def test_capture_by_the_ghosts_move_and_turn_cost():
    board = parse_layout("%%%\n%G%\n% %\n%P%\n%%%\n")
    game = Game(World(board, (make_ghost_model("gosouth:p=1"),), Sonar()), streams(0).world)
    assert game.step(0) == [] and game.score == -1
    assert game.ghosts[0] == board.index(1, 2)
    assert game.step(0) == [0]
    assert game.won and game.score == CAPTURE_POINTS - 2 and game.turn == 2


def test_illegal_moves_and_a_finished_game():
    board = parse_layout("%%%%\n%PG%\n%%%%\n")
    game = Game(World(board, (make_ghost_model("stationary"),), Sonar(), max_moves=3),
                streams(0).world)
    with pytest.raises(ValueError, match="illegal move"):
        game.step(1)  # North is a wall
    with pytest.raises(ValueError, match="illegal move"):
        game.step(9)
    game.step(3)
    with pytest.raises(ValueError, match="over"):
        game.step(0)
    with pytest.raises(GhostbustersError, match="ghost start"):
        Game(World(board, (make_ghost_model("random"),) * 2, Sonar()), streams(0).world)


def test_max_moves_ends_the_game():
    tape = Tape()
    result = _play(1, agent="stop", listeners=[tape], max_moves=7)
    assert result.moves == 7 and not result.won and result.score == -7
    assert [t[0].turn for t in tape.turns] == list(range(8))
    assert tape.turns[0][3] is None and all(t[3] == 0 for t in tape.turns[1:])


def test_session_steps_with_given_moves():
    board = load_layout("oneHunt")
    hunter = Hunter(make_inference("exact"), make_agent("stop"))
    session = GameSession(World(board, (make_ghost_model("random"),), Sonar()), hunter, seed=3)
    first = session.start()
    assert first.evidence.turn == 0 and first.move is None
    event = session.advance(2)  # South, whatever the agent would do
    assert event.move == 2 and event.evidence.pacman == board.neighbours[board.pacman_start, 2]


def test_readings_are_taken_after_the_ghosts_move():
    # With a noiseless sonar each reading is the distance to that turn's (moved) ghost.
    board = load_layout("openHunt")
    tape = Tape()
    _play(3, layout="openHunt", ghost="random", agent="random", listeners=[tape], max_moves=40,
          sensor=Sonar(width=0))
    checked = 0
    for obs, ghosts, _, _ in tape.turns:
        for g, r in enumerate(obs.reading_list()):
            if r is not None:
                assert r == board.manhattan(obs.pacman)[ghosts[g]]
                checked += 1
    assert checked > 100


def test_greedy_exact_hunts_random_ghosts_on_small_hunt():
    results = [_play(seed, ghost="random") for seed in range(10)]
    wins = sum(r.won for r in results)
    mean = np.mean([r.score for r in results])
    assert wins >= 9, [r.score for r in results]
    assert mean >= 700


TWO_ROOMS = """
%%%%%%%%%
%P  %  G%
%   %   %
%  G%   %
%%%%%%%%%
"""


@pytest.mark.parametrize("inference", ["exact", "particle:200"])
def test_greedy_ignores_a_ghost_in_another_region(inference):
    # Ghost 0 is walled off in the right room: its maze distance is -1, which must not make
    # it the "closest" target (Pacman would then stand still forever).
    board = parse_layout(TWO_ROOMS)
    assert board.regions == 2
    models = [make_ghost_model("stationary")] * 2
    hunter = Hunter(make_inference(inference), make_agent("greedy"))
    result = play_game(World(board, tuple(models), Sonar(), max_moves=60), hunter, seed=0)
    assert result.captured == 1 and not result.won and result.moves == 60
