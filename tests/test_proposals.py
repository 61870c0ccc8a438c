"""Proposals as strategies of both particle layouts, and the one options object they share."""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np
import pytest

from ghostbusters.board import load_layout
from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import NO_READING, Evidence
from ghostbusters.game.agents import make_agent
from ghostbusters.game.loop import Hunter, Listener, play_game
from ghostbusters.inference.joint import JointParticleFilter
from ghostbusters.inference.options import MAX_PARTICLES, ParticleOptions
from ghostbusters.inference.particle import ParticleFilter, ParticleGhostInference
from ghostbusters.inference.proposals import PROPOSALS, Bootstrap, Optimal, Proposal
from ghostbusters.inference.resampling import stratified, systematic
from ghostbusters.inference.spec import make_inference
from ghostbusters.models.ghosts import make_ghost_model
from ghostbusters.models.sensors import make_sensor
from ghostbusters.world import World

FILTERS = (ParticleFilter, ParticleGhostInference, JointParticleFilter)


def _hunt(board, sensor, turn, pacman, readings):
    return Evidence.hunt(board, sensor, turn, pacman,
                         [NO_READING if r is None else r for r in readings],
                         [r is None for r in readings])


# -- the options ----------------------------------------------------------------------------

def test_options_are_checked_once_into_a_frozen_object():
    options = ParticleOptions(particles=500.0, resampling="stratified", ess="0.5", init="uniform",
                              proposal="optimal")
    assert (options.particles, options.resampling, options.ess, options.init,
            options.proposal) == (500, "stratified", 0.5, "uniform", "optimal")
    assert type(options.particles) is int and options.scheme is stratified
    assert ParticleOptions().scheme is systematic and ParticleOptions(ess="none").ess is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.particles = 3  # type: ignore[misc]


@pytest.mark.parametrize(("options", "message"), [
    ({"particles": 0}, f"particles must be a whole number 1..{MAX_PARTICLES:,}, got 0"),
    ({"particles": 2.5}, "particles must be a whole number"),
    ({"resampling": "nope"}, "unknown resampling scheme 'nope'; choose from multinomial"),
    ({"ess": 0}, "ess must be a fraction in (0, 1] or None, got 0"),
    ({"init": "x"}, "unknown init 'x'; choose from stratified, uniform, random"),
    ({"proposal": "best"}, "unknown proposal 'best'; choose from bootstrap, optimal"),
    ({"proposal": 5}, "unknown proposal 5; choose from bootstrap, optimal"),
    # Several bad options: the first in field order is the one reported.
    ({"proposal": "best", "particles": 0}, "particles must be"),
])
def test_a_bad_option_is_one_line_naming_what_was_wanted(options, message):
    with pytest.raises(GhostbustersError) as err:
        ParticleOptions(**options)
    assert str(err.value).startswith(message) and "\n" not in str(err.value)
    for cls in FILTERS:  # every filter refuses it the same way, at construction
        with pytest.raises(GhostbustersError, match="^" + message[:20].replace("(", r"\(")):
            cls(**options)


@pytest.mark.parametrize("cls", FILTERS)
def test_every_filter_takes_exactly_the_options_with_their_defaults(cls):
    """The constructors list the options (the registry and --help read their keywords): the
    names, order and defaults are the options object's, the particle count excepted."""
    params = inspect.signature(cls).parameters
    fields = [f for f in dataclasses.fields(ParticleOptions) if f.init]
    assert list(params) == [f.name for f in fields]
    for f in fields[1:]:
        assert params[f.name].default == f.default, f.name
    assert params["particles"].default == (1000 if cls is JointParticleFilter else 300)


def test_the_spec_parser_reads_the_values_the_options_check():
    module = make_inference("joint:700,proposal=optimal,ess=0.25,init=random")
    assert module.options == ParticleOptions(700, ess=0.25, init="random", proposal="optimal")
    assert make_inference("particle:ess=none").options.ess is None
    ghost = make_inference("particle-ghost:50,resampling=residual").factory()
    assert ghost.options == ParticleOptions(50, resampling="residual")


@pytest.mark.parametrize(("make", "spec"), [
    (lambda: ParticleFilter(), "particle:particles=300"),
    (lambda: JointParticleFilter(), "joint:particles=1000"),
    (lambda: ParticleFilter(500, proposal="optimal", ess=0.5),
     "particle:particles=500,ess=0.5,proposal=optimal"),
    (lambda: JointParticleFilter(20, resampling="residual", init="uniform"),
     "joint:particles=20,resampling=residual,init=uniform"),
])
def test_spec_is_derived_from_the_options_and_reads_back(make, spec):
    module = make()
    assert module.spec() == spec
    again = make_inference(spec)
    assert type(again) is type(module) and again.options == module.options


# -- the proposals --------------------------------------------------------------------------

def test_the_proposals_are_registered_strategies():
    assert PROPOSALS.names(plugins=False) == ["bootstrap", "optimal"]
    assert PROPOSALS.get("bootstrap") is Bootstrap and PROPOSALS.get("optimal") is Optimal
    assert all(issubclass(PROPOSALS.get(n), Proposal) for n in PROPOSALS.names(plugins=False))


class _Trace(Listener):
    def __init__(self, hunter):
        self.hunter, self.beliefs = hunter, []

    def on_turn(self, event):
        self.beliefs.append(np.array(self.hunter.inference.beliefs))


def _game(spec, seed=4):
    world = World.from_spec("smallHunt", "dispersing", "sonar", num_ghosts=2, max_moves=40)
    hunter = Hunter(make_inference(spec), make_agent("greedy"))
    trace = _Trace(hunter)
    play_game(world, hunter, seed=seed, listeners=[trace])
    return trace.beliefs


def test_a_proposal_registered_in_one_file_moves_both_layouts():
    """A proposal is one class registered by name: every particle filter takes it. This one
    composes the same steps as the bootstrap, so it gives the bootstrap's games bit for bit
    (and one that did not would differ: the optimal proposal's)."""

    @PROPOSALS.add
    class Copy(Proposal):
        """The bootstrap, written again (a test's throwaway proposal)."""

        name = "copy-test"

        def elapse(self, layout, blocks, evidence):
            for block in blocks:
                if layout.condition(block, evidence):
                    layout.move(block, evidence)

        def observe(self, layout, blocks, evidence):
            for block in blocks:
                layout.reweight(block, evidence)

    try:
        for layout in ("particle:200", "joint:300", "particle-ghost:100"):
            ours = _game(f"{layout},proposal=copy-test")
            assert len(ours) > 5
            assert all(np.array_equal(a, b) for a, b in zip(ours, _game(layout), strict=True))
            assert not all(np.array_equal(a, b) for a, b in
                           zip(ours, _game(f"{layout},proposal=optimal"), strict=False))
    finally:
        PROPOSALS.unregister("copy-test")
    with pytest.raises(GhostbustersError, match="unknown proposal 'copy-test'"):
        ParticleFilter(proposal="copy-test")


def test_the_optimal_proposals_deferred_move_is_a_prediction_until_the_reading():
    """While the optimal proposal's move waits, the one-ghost filter's beliefs are its
    histogram pushed through the model; a new game starts with no move waiting."""
    board = load_layout("oneHunt")
    model, sensor = make_ghost_model("clockwise:p=0.6"), make_sensor("sonar")
    world = World(board, (model,), sensor)
    pf = ParticleFilter(400, proposal="optimal")
    pf.initialize(world, np.random.default_rng(5))
    pf.observe(_hunt(board, sensor, 0, board.pacman_start, (4,)))
    before = np.array(pf.beliefs[0])
    particles = pf.particles.copy()
    pf.elapse(_hunt(board, sensor, 1, board.pacman_start, (4,)))
    assert np.array_equal(pf.particles, particles)  # nothing moved yet
    predicted = model.table(board).elapse(before)
    np.testing.assert_allclose(pf.beliefs[0], predicted / predicted.sum(), rtol=0, atol=1e-15)
    pf.initialize(world, np.random.default_rng(5))
    fresh = np.bincount(pf.particles[0], minlength=board.n) / pf.num_particles
    np.testing.assert_array_equal(pf.beliefs[0], fresh)


@pytest.mark.parametrize("proposal", ["bootstrap", "optimal"])
def test_the_filters_state_holds_no_proposal_flags(proposal):
    """The deferred move lives in the strategy: neither layout keeps a flag of its own."""
    world = World.from_spec("smallHunt", "clockwise", "sonar", num_ghosts=2)
    for module in (ParticleFilter(50, proposal=proposal),
                   JointParticleFilter(50, proposal=proposal)):
        module.initialize(world, np.random.default_rng(0))
        assert not {"_pending", "_deferred", "_at_prior"} & set(vars(module))
        assert type(module._proposal) is PROPOSALS.get(proposal)
