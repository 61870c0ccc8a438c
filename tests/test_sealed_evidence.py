"""The game's evidence is read as it is by the package's modules; a plug-in is handed a sealed
copy (issue 18: no frozen copy a turn on the one-game path; issue 22's isolation kept)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ghostbusters import World, make_inference
from ghostbusters.game.agents import make_agent
from ghostbusters.game.loop import Hunter, Listener, TurnEvent, Watcher, play_game
from ghostbusters.game.rules import Game, Hunts
from ghostbusters.inference.exact import ExactInference
from ghostbusters.inference.guard import Guarded
from ghostbusters.tables import is_frozen

HOSTILE = Path(__file__).parent / "inference_fixtures" / "hostile_modules.py"


@pytest.fixture
def world() -> World:
    return World.from_spec("smallHunt", "random", "sonar", num_ghosts=3)


def test_the_games_evidence_is_read_only_and_its_sealed_copy_frozen(world):
    game = Game(world, np.random.default_rng(3))
    for _ in range(40):  # past a capture: the captured mask is the game's too
        if game.over:
            break
        game.step(0)
    ev = game.evidence
    assert not ev.is_sealed
    for a in (ev.readings, ev.captured, ev.likelihoods(), ev.uniform()):
        with pytest.raises(ValueError):
            a[...] = 0
    sealed = ev.sealed()
    assert sealed.is_sealed and sealed.sealed() is sealed and sealed is not ev
    assert sealed.to_plain() == ev.to_plain()
    for a in (sealed.readings, sealed.captured, sealed.likelihoods(), sealed.uniform()):
        assert is_frozen(a)
    assert sealed.likelihoods().tobytes() == ev.likelihoods().tobytes()
    assert sealed.uniform().tobytes() == ev.uniform().tobytes()


class _Seen(Listener):
    def __init__(self) -> None:
        self.turns: list[tuple] = []

    def on_turn(self, event: TurnEvent) -> None:
        ev = event.evidence
        self.turns.append((ev.to_plain(), event.beliefs.tobytes()))


def _play(world: World, inference, watch_exact: Watcher) -> tuple[list, object, list]:
    seen = _Seen()
    result = play_game(world, Hunter(inference, make_agent("greedy")), seed=5,
                       listeners=[seen, watch_exact])
    return seen.turns, result, watch_exact.inference.beliefs.tobytes()


def test_a_guarded_plugin_cannot_write_the_games_evidence(world):
    """FlipsEvidence makes every evidence array writeable and zeroes it: behind the guard it
    writes only its own sealed copy, so the game, the listeners and a watcher see the same
    numbers as with ``exact`` (unguarded, the same module changes them: the test can fail)."""
    alone = _play(world, ExactInference(), Watcher(ExactInference()))
    guarded = make_inference(f"{HOSTILE}:FlipsEvidence")
    assert isinstance(guarded, Guarded)
    beside = _play(world, guarded, Watcher(ExactInference()))
    assert beside[0] == alone[0] and beside[1] == alone[1] and beside[2] == alone[2]
    bare = _play(world, make_inference(f"{HOSTILE}:FlipsEvidence", guard=False),
                 Watcher(ExactInference()))
    assert bare[0] != alone[0]


def test_the_guard_hands_elapse_and_observe_one_sealed_copy_a_turn(world):
    got = []

    class Keeps(ExactInference):
        def elapse(self, evidence):
            got.append(evidence)
            super().elapse(evidence)

        def observe(self, evidence):
            got.append(evidence)
            super().observe(evidence)

    module = Guarded(Keeps(), "keeps")
    game = Game(world, np.random.default_rng(1))
    module.initialize(world, np.random.default_rng(0))
    module.update(game.evidence)
    game.step(0)
    module.update(game.evidence)
    assert [e.turn for e in got] == [0, 1, 1] and got[1] is got[2]
    assert all(e.is_sealed for e in got) and got[0].to_plain() == Game(
        world, np.random.default_rng(1)).evidence.to_plain()


def test_a_batchs_counters_are_its_games_turn_and_score(world):
    """The batch settles its turns when read; one game reads them as numbers: the same, and
    the same as each game played alone (Stop every turn), a restarted row included."""
    hunts = Hunts(world, 3)
    hunts.start(np.arange(3), [np.random.default_rng(s) for s in range(3)])
    games = [Game(world, np.random.default_rng(s)) for s in range(3)]
    turns = [0, 0, 0]
    for t in range(60):
        hunts.step(np.zeros(3, dtype=np.int64), legal=True)
        turns = [k + 1 for k in turns]
        for b, g in enumerate(games):
            if not g.over:
                g.step(0)
                assert (g.turn, g.score) == hunts.counters(b)
                assert g.ghosts.tolist() == hunts.ghosts[b].tolist()
        assert [hunts.counters(b)[0] for b in range(3)] == turns == hunts.turn.tolist()
        assert [hunts.counters(b)[1] for b in range(3)] == hunts.score.tolist()
        if t == 10:
            hunts.start(np.array([1]), [np.random.default_rng(9)])
            games[1], turns[1] = Game(world, np.random.default_rng(9)), 0
            assert hunts.counters(1) == (0, 0)
    assert any(g.score > 0 for g in games)  # captures were scored


# -- agents: one that is not the package's own reads sealed views ----------------------------

from ghostbusters.game.agents import GreedyAgent, acts_on_batches, built_in  # noqa: E402
from ghostbusters.game.batch import play_games  # noqa: E402


class _ScribblingAgent(GreedyAgent):
    """Greedy's moves, after trying to rewrite what it was handed (a plug-in's mistake)."""

    def __init__(self) -> None:
        super().__init__()
        self.refused = 0
        self.tries = 0

    def _scribble(self, *arrays: np.ndarray) -> None:
        for a in arrays:
            self.tries += 1
            try:
                a.setflags(write=True)
                a[...] = 0
            except ValueError:
                self.refused += 1

    def act(self, evidence, beliefs):
        move = super().act(evidence, beliefs)  # greedy's choice on what it was shown
        self._scribble(evidence.readings, evidence.captured, beliefs)
        return move

    def act_batch(self, pacman, beliefs, active=None):
        moves = super().act_batch(pacman, beliefs, active)
        self._scribble(pacman, beliefs)
        return moves


class _OneGameScribbler(_ScribblingAgent):
    def act(self, evidence, beliefs):  # `act` rewritten below `act_batch`: plays game by game
        return super().act(evidence, beliefs)


def test_an_agent_from_outside_the_package_cannot_rewrite_what_others_read(world):
    assert built_in(make_agent("greedy")) and not built_in(_ScribblingAgent())

    def turns_of(agent):
        seen = _Seen()
        result = play_game(world, Hunter(ExactInference(), agent), seed=5, listeners=[seen])
        return seen.turns, result

    plain_turns, plain = turns_of(make_agent("greedy"))
    scribbler = _ScribblingAgent()
    turns, result = turns_of(scribbler)
    assert scribbler.tries > 0 and scribbler.refused == scribbler.tries
    assert turns == plain_turns and result == plain


@pytest.mark.parametrize("agent_class", [_ScribblingAgent, _OneGameScribbler])
def test_a_batch_of_games_is_the_same_with_an_agent_that_scribbles(world, agent_class):
    def scores(make):
        return [(r.score, r.moves, r.won)
                for r in play_games(world, ExactInference, make, range(6), batch=3)]

    made: list = []

    def make():
        made.append(agent_class())
        return made[-1]

    assert acts_on_batches(agent_class()) == (agent_class is _ScribblingAgent)
    assert scores(make) == scores(lambda: make_agent("greedy"))
    assert sum(a.tries for a in made) > 0
    assert sum(a.refused for a in made) == sum(a.tries for a in made)
