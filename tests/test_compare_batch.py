"""The comparisons through the batched core: the same figures whatever the batch, and the same
as playing each seed's games one at a time (the per-game loop, its watchers, as they were)."""

from __future__ import annotations

import numpy as np
import pytest

from ghostbusters import kernels
from ghostbusters.analysis.metrics import argmax_hit, prob_true, tv_distance
from ghostbusters.experiments.agent_compare import run_agent_comparison
from ghostbusters.experiments.compare import (
    Plan,
    check_specs,
    play_compared,
    run_comparison,
    stream_key,
)
from ghostbusters.game.agents import make_agent
from ghostbusters.game.loop import Hunter, Listener, Watcher, play_game
from ghostbusters.inference.spec import make_inference
from ghostbusters.world import World

WORLDS = {
    # one model (the compiled exact turn when numba is on), and captures along the way
    "one-model": dict(layout="smallHunt", ghosts="clockwise", max_moves=80),
    # three model groups: the exact filter's numpy path, group by group
    "mixed": dict(layout="smallHunt", ghosts="clockwise;random;gosouth", num_ghosts=3,
                  max_moves=60),
}


class Measures(Listener):
    """The per-game measurement the comparison makes: per turn, each watcher against the
    hunter's beliefs on the living ghosts (the oracle: one game, one turn at a time)."""

    def __init__(self, watchers):
        self.watchers, self.turns = watchers, []

    def on_turn(self, event):
        alive = np.flatnonzero(event.ghosts >= 0)
        if alive.size:
            stacked = np.stack([w.beliefs[alive] for w in self.watchers])
            cells = np.broadcast_to(event.ghosts[alive], stacked.shape[:-1])
            tv = tv_distance(stacked, np.asarray(event.beliefs)[alive][None])
            self.turns.append((tv, prob_true(stacked, cells), argmax_hit(stacked, cells),
                               alive.size))


def one_at_a_time(world, specs, seed, agent="greedy"):
    """Seed ``seed`` as the per-game loop plays it: the reference game (``exact``) with every
    module watching on its extra stream, then each module driving its own game."""
    watchers = [Watcher(make_inference(s), stream_key(s)) for s in specs]
    measures = Measures(watchers)
    hunter = Hunter(make_inference(specs[0]), make_agent(agent))
    reference = play_game(world, hunter, seed=seed, listeners=[*watchers, measures])
    driven = [play_game(world, Hunter(make_inference(s), make_agent(agent)), seed=seed)
              for s in specs]
    return reference, measures, driven


@pytest.mark.parametrize("compiled", [False, True])
@pytest.mark.parametrize("name", sorted(WORLDS))
def test_a_batch_measures_what_one_game_at_a_time_measures(monkeypatch, compiled, name):
    """Every TV, P(true) and hit, bit for bit, and every game's result, in batches of 3 of
    five seeds (slots take new games as theirs end)."""
    if compiled and not kernels.ENABLED:
        pytest.skip("numba is not installed")
    monkeypatch.setattr(kernels, "ENABLED", compiled)
    monkeypatch.setattr(kernels, "LOAD_WORTH", 0)  # the compiled paths even on a small map
    world = World.from_spec(**WORLDS[name])
    specs = check_specs(["exact", "particle:60", "joint:80", "exact-ghost"])
    seeds = [3, 4, 5, 6, 7]
    records = play_compared(Plan(world, specs, batch=3), seeds)
    for seed, record in zip(seeds, records):
        reference, measures, driven = one_at_a_time(world, specs, seed)
        assert record.seed == seed
        assert (record.reference.won, record.reference.score, record.reference.moves) == \
            (reference.won, reference.score, reference.moves)
        assert record.turn_count.tolist() == [t[3] for t in measures.turns]
        for m, (module, game) in enumerate(zip(record.modules, driven)):
            for j, column in enumerate((module.tv, module.p_true, module.hit)):
                expected = np.concatenate([t[j][m] for t in measures.turns])
                assert column.dtype == expected.dtype
                assert column.tobytes() == expected.tobytes()
            summed = np.array([t[0][m].sum() for t in measures.turns])
            assert module.turn_tv.tobytes() == summed.tobytes()
            assert (module.won, module.score, module.moves) == (game.won, game.score, game.moves)
            assert module.updates == reference.moves - reference.won  # a won game's last turn


def test_the_comparison_does_not_depend_on_the_batch():
    world = World.from_spec(layout="smallHunt", ghosts="clockwise", max_moves=80)
    specs = ["exact", "particle:50", "joint:100"]
    one = run_comparison(world, specs, games=9, seed=20, batch=1).to_dict(timing=False)
    seven = run_comparison(world, specs, games=9, seed=20, batch=7).to_dict(timing=False)
    assert one == seven
    assert one["modules"][1]["tv_mean"] > 0 and len(one["games"]) == 9


def test_the_agent_comparison_is_each_agent_playing_each_seed_alone():
    world = World.from_spec(layout="smallHunt", ghosts="clockwise", max_moves=80)
    agents = ("greedy", "planner", "lookahead", "clairvoyant", "random")
    results = {b: run_agent_comparison(world, agents, 9, seed=30, batch=b) for b in (1, 7)}
    assert results[1].to_dict(timing=False) == results[7].to_dict(timing=False)
    for agent in agents:
        alone = [play_game(world, Hunter(make_inference("exact"),
                                         make_agent(agent, allow_truth=True)), seed=s).score
                 for s in range(30, 39)]
        assert results[7].scores[agent] == alone, agent
    assert all(row.ms_per_move > 0 for row in results[7].agents)
