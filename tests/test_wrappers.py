"""The filter protocol in one place: the wrapper base, the particle-set protocol, the reset count.

The wrapper contract iterates every subclass of :class:`ModuleWrapper` found in the package
(each module is imported first), so a new wrapper is checked without adding it to a list.
"""

from __future__ import annotations

import importlib
import pkgutil

import numpy as np
import pytest

import ghostbusters
from ghostbusters import Evidence, World
from ghostbusters.display.window import particles_of
from ghostbusters.experiments.compare import Timed
from ghostbusters.game.agents import make_agent
from ghostbusters.game.loop import GameSession, Hunter
from ghostbusters.inference.base import InferenceModule, ParticleSet, PerGhost
from ghostbusters.inference.guard import Guarded, ModuleError
from ghostbusters.inference.spec import INFERENCE, make_inference
from ghostbusters.inference.wrapper import ModuleWrapper


def _subclasses(cls: type) -> list[type]:
    out = []
    for sub in cls.__subclasses__():
        out += [sub, *_subclasses(sub)]
    return out


def _wrappers() -> list[type]:
    # Every module of the package, so a wrapper defined anywhere in it is found.
    for info in pkgutil.walk_packages(ghostbusters.__path__, "ghostbusters."):
        if ".grading.template" not in info.name and not info.name.endswith("__main__"):
            importlib.import_module(info.name)
    return sorted(set(_subclasses(ModuleWrapper)), key=lambda c: c.__qualname__)


WRAPPERS = _wrappers()


class Recording(InferenceModule):
    """A module that records what it is called with and answers with values of its own."""

    name = "recording"

    def __init__(self) -> None:
        self.calls: list[tuple[str, object]] = []
        self.set = ParticleSet.of(np.zeros((2, 3), dtype=np.int64), None, "per-ghost")

    def initialize(self, world, rng):
        super().initialize(world, rng)
        self.calls.append(("initialize", (world, rng)))
        self._beliefs = np.full((self.num_ghosts, self.board.n), 1.0 / self.board.n)

    def elapse(self, evidence):
        self.calls.append(("elapse", evidence))

    def observe(self, evidence):
        self.calls.append(("observe", evidence))
        self._beliefs = np.stack([evidence.uniform()] * self.num_ghosts)
        self.count_reset(2)

    @property
    def beliefs(self):
        return self._beliefs

    def stats(self):
        return {"resets": self.resets, "calls": len(self.calls)}

    def particle_set(self):
        return self.set


@pytest.fixture(scope="module")
def world() -> World:
    return World.from_spec("smallHunt", "clockwise", "sonar", num_ghosts=2)


def _evidence(world: World, turn: int) -> Evidence:
    return Evidence.hunt(world.board, world.sensor, turn, world.board.pacman_start, [3, 4],
                         [False, False])


def test_the_wrappers_are_found():
    names = {cls.__name__ for cls in WRAPPERS}
    assert {"Guarded", "Timed", "_Runner"} <= names


def test_the_base_forwards_every_method_of_the_protocol():
    """A method or property added to InferenceModule must be forwarded by the base (or be
    one of these: derived from the wrapper's own state, the template, or the module's own)."""
    own = {"update", "num_ghosts", "count_reset", "initialize"}
    protocol = {k for k, v in vars(InferenceModule).items()
                if not k.startswith("_") and (callable(v) or isinstance(v, property))}
    protocol |= {"resets", "unwrapped"}
    forwarded = set(vars(ModuleWrapper))
    assert protocol - own <= forwarded, protocol - own - forwarded
    assert "initialize" in forwarded


@pytest.mark.parametrize("cls", WRAPPERS, ids=lambda c: c.__qualname__)
def test_every_wrapper_forwards_the_protocol_and_unwraps(cls, world):
    inner = Recording()
    w = cls(inner)  # every wrapper can be built from its inner module alone
    assert "__getattr__" not in vars(cls)
    assert w.name == "recording" and w.unwrapped is inner
    assert ModuleWrapper(Guarded(w)).unwrapped is inner
    rng = np.random.default_rng(0)
    w.initialize(world, rng)
    assert inner.calls == [("initialize", (world, rng))]
    assert w.num_ghosts == 2 and w.board is world.board
    first, second, third = (_evidence(world, t) for t in range(3))
    w.update(first)
    w.update(second)
    w.elapse(third)
    w.observe(third)
    assert inner.calls[1:] == [("observe", first), ("elapse", second), ("observe", second),
                               ("elapse", third), ("observe", third)]
    assert np.array_equal(w.beliefs, inner.beliefs)
    assert w.resets == inner.resets == 6
    assert w.stats() == inner.stats() == {"resets": 6, "calls": 6}
    assert w.particle_set() is inner.set
    with pytest.raises(AttributeError):
        w.resets = 0


def test_a_module_counts_resets_through_the_base_only(world):
    module = Recording()
    module.initialize(world, np.random.default_rng(0))
    module.count_reset()
    module.count_reset(3)
    assert module.resets == 4
    with pytest.raises(AttributeError, match="resets"):
        module.resets += 1  # the old way: refused, not swallowed
    assert module.resets == 4


# -- the particle-set protocol, as the display reads it --------------------------------------
def _play(world: World, module: InferenceModule, turns: int) -> None:
    session = GameSession(world, Hunter(module, make_agent("greedy")), seed=3)
    session.start()
    while not session.over and session.game.turn < turns:
        session.advance()


def _own_particles(module: InferenceModule) -> np.ndarray:
    """(G, N) the particles as the module keeps them."""
    if isinstance(module, PerGhost):
        return np.stack([m.particles for m in module.modules])
    if module.name == "joint":
        return module.particles.T
    return module.particles


WRAPS = {
    "none": lambda m: m,
    "Timed": lambda m: Timed(m, "spec"),
    "Guarded": lambda m: Guarded(m, "spec"),
    "Timed(Guarded)": lambda m: Timed(Guarded(m, "spec"), "spec"),
}


@pytest.mark.parametrize("wrap", WRAPS, ids=str)
@pytest.mark.parametrize("spec", ["particle:40", "joint:40", "particle-ghost:40",
                                  "particle:40,proposal=optimal"])
def test_the_display_sees_particles_through_every_wrapper(spec, wrap, world):
    module = make_inference(spec)
    wrapped = WRAPS[wrap](module)
    _play(world, wrapped, 6)
    shown = particles_of(wrapped, world.num_ghosts)
    assert shown is not None and len(shown) == world.num_ghosts
    own = _own_particles(module.unwrapped)
    assert own.shape == (world.num_ghosts, 40)
    assert np.array_equal(np.stack(shown), own)
    found = wrapped.particle_set()
    assert found is not None and not found.positions.flags.writeable


@pytest.mark.parametrize("wrap", WRAPS, ids=str)
def test_a_module_without_particles_shows_none(wrap, world):
    wrapped = WRAPS[wrap](make_inference("exact"))
    _play(world, wrapped, 3)
    assert wrapped.particle_set() is None and particles_of(wrapped, world.num_ghosts) is None


def test_the_guard_refuses_a_particle_set_that_is_not_one(world):
    class Lies(Recording):
        def particle_set(self):
            return [[1, 2, 3]]

    guarded = Guarded(Lies(), "lies.py:Lies")
    guarded.initialize(world, np.random.default_rng(0))
    with pytest.raises(ModuleError, match=r"^inference 'lies.py:Lies': particle_set returned "
                                          r"list, not a ParticleSet or None$"):
        guarded.particle_set()


def test_a_particle_set_says_what_is_wrong_with_it():
    with pytest.raises(ValueError, match="per-ghost or"):
        ParticleSet(np.zeros(4, dtype=int), None, "per-ghost")
    with pytest.raises(ValueError, match="per-ghost or"):
        ParticleSet(np.zeros((4, 2), dtype=int), None, "flat")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"joint log weights must have shape \(4,\)"):
        ParticleSet(np.zeros((4, 2), dtype=int), np.zeros((4, 2)), "joint")
    with pytest.raises(ValueError, match="joint cells"):
        ParticleSet(np.zeros((4, 2)), None, "joint")  # floats are not cells
    joint = ParticleSet(np.arange(8).reshape(4, 2), np.zeros(4), "joint")
    assert joint.by_ghost.tolist() == [[0, 2, 4, 6], [1, 3, 5, 7]]


# -- the reset count ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", INFERENCE.names(plugins=False))
def test_resets_are_counted_by_the_base_and_cannot_be_written(name, world):
    module = make_inference(f"{name}:40" if INFERENCE.entry(name).memory in ("particle", "joint")
                            else name)
    module.initialize(world, np.random.default_rng(0))
    assert module.resets == 0
    first = _evidence(world, 0)
    module.update(first)
    impossible = Evidence.hunt(world.board, world.sensor, 1, world.board.pacman_start,
                               np.full(2, world.sensor.readings_on(world.board)), [False, False])
    module.update(impossible)
    assert module.resets >= 1 and module.stats()["resets"] == module.resets
    with pytest.raises(AttributeError):
        module.resets = 0
    if isinstance(module, PerGhost):
        for ghost in module.modules:
            with pytest.raises(AttributeError):
                ghost.resets = 0

