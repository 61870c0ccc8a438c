"""The inference interface: modules of every ghost at once, or of one ghost.

The map of this module
----------------------
- :class:`InferenceModule` -- tracks every ghost at once; ``beliefs`` is ``(G, n)``. The
  joint particle filter and the vectorised exact filter are of this kind.
- :class:`GhostInference` -- tracks one ghost; ``belief`` is ``(n,)``. The simple interface
  for students and third parties. :class:`PerGhost` runs one per ghost and looks like an
  :class:`InferenceModule`, so the agent and the display always see ``(G, n)``.

Finding modules by name is :mod:`ghostbusters.inference.spec` (``ModuleSpec``,
``make_inference``, the ``INFERENCE`` registry).

The protocol each turn
----------------------
``initialize(world, rng)`` once, then ``observe`` the first
:class:`~ghostbusters.evidence.Evidence`; after that, each turn, ``elapse(evidence)`` (the
ghosts moved) then ``observe(evidence)``, with the same evidence object. A row of ``beliefs``
is ``P(ghost cell | evidence so far)``: it sums to 1 while the ghost lives and is all zeros
once it is captured. The rules (what is ruled out, what a capture means, what the readings
say) come from the evidence; a module multiplies, propagates and normalises. Evidence that is
impossible under the model resets that ghost's belief to ``evidence.uniform()`` and adds one to
``resets``; beliefs never hold NaN. Modules that are not built in run behind a guard that
checks all of this at run time (:mod:`ghostbusters.inference.guard`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import ClassVar

import numpy as np

from ghostbusters.evidence import Evidence, GhostEvidence
from ghostbusters.world import World


class InferenceModule(ABC):
    """Beliefs about every ghost's cell, updated from evidence.

    Subclasses implement :meth:`observe`, :meth:`elapse` and :attr:`beliefs`, and call
    ``super().initialize(world, rng)`` first in their own ``initialize``; that sets
    ``world``, ``board``, ``ghost_models``, ``sensor``, ``rng`` and ``resets``.
    """

    #: The registry name (also shown by the display and in reports); a wrapper sets its own.
    name: str = "custom"

    def initialize(self, world: World, rng: np.random.Generator) -> None:
        """Start tracking the world's ghosts from the uniform prior."""
        self.world = world
        self.board = world.board
        self.ghost_models = world.ghost_models
        self.sensor = world.sensor
        self.rng = rng
        self.resets = 0

    @property
    def num_ghosts(self) -> int:
        return len(self.ghost_models)

    def update(self, evidence: Evidence) -> None:
        """Take in one turn's evidence: the protocol every caller uses. The ghosts moved
        since the last evidence (:meth:`elapse`) unless this is the first, then it is
        observed (:meth:`observe`)."""
        if evidence.turn > 0:
            self.elapse(evidence)
        self.observe(evidence)

    @abstractmethod
    def observe(self, evidence: Evidence) -> None:
        """Condition on this turn's evidence."""

    @abstractmethod
    def elapse(self, evidence: Evidence) -> None:
        """Advance one time step: the ghosts moved (``evidence.ruled_out_before`` says where
        no living ghost was before the move)."""

    @property
    @abstractmethod
    def beliefs(self) -> np.ndarray:
        """(G, n) belief per ghost; zero rows for captured ghosts."""

    def stats(self) -> dict[str, int]:
        """Counters worth reporting in a run summary."""
        return {"resets": int(self.resets)}


class GhostInference(ABC):
    """Beliefs about one ghost's cell: the interface students implement.

    Subclasses call ``super().initialize(world, ghost, rng)`` first in their own
    ``initialize``; that sets ``world``, ``board``, ``ghost`` (its index), ``ghost_model``,
    ``sensor``, ``rng`` and ``resets``.
    """

    name: ClassVar[str] = "custom"

    def initialize(self, world: World, ghost: int, rng: np.random.Generator) -> None:
        """Start tracking ghost number ``ghost`` of ``world`` from the uniform prior."""
        self.world = world
        self.board = world.board
        self.ghost = int(ghost)
        self.ghost_model = world.ghost_models[ghost]
        self.sensor = world.sensor
        self.rng = rng
        self.resets = 0

    @abstractmethod
    def observe(self, evidence: GhostEvidence) -> None:
        """Condition on this turn's evidence about the ghost (``evidence.likelihood``)."""

    @abstractmethod
    def elapse(self, evidence: GhostEvidence) -> None:
        """Advance one time step (``evidence.ruled_out_before``: cells the ghost was not on)."""

    @property
    @abstractmethod
    def belief(self) -> np.ndarray:
        """(n,) the ghost's belief; sums to 1."""


class PerGhost(InferenceModule):
    """One :class:`GhostInference` per ghost, seen as one :class:`InferenceModule`.

    A captured ghost's module is no longer called; its row of :attr:`beliefs` is zero.
    """

    def __init__(self, factory: Callable[[], GhostInference]) -> None:
        self.factory = factory
        probe = factory()
        self.name = getattr(probe, "name", type(probe).__name__)
        self.modules: list[GhostInference] = []

    def initialize(self, world: World, rng: np.random.Generator) -> None:
        super().initialize(world, rng)
        g = world.num_ghosts
        self.modules = [self.factory() for _ in range(g)]
        for k, (module, child) in enumerate(zip(self.modules, rng.spawn(g))):
            module.initialize(world, k, child)
        self.captured = np.zeros(g, dtype=bool)

    def observe(self, evidence: Evidence) -> None:
        self.captured |= evidence.captured
        for g, module in enumerate(self.modules):
            if not self.captured[g]:
                module.observe(evidence.ghost(g))

    def elapse(self, evidence: Evidence) -> None:
        for g, module in enumerate(self.modules):
            if not self.captured[g]:
                module.elapse(evidence.ghost(g))

    @property
    def beliefs(self) -> np.ndarray:
        out = np.zeros((len(self.modules), self.board.n))
        for g, module in enumerate(self.modules):
            if not self.captured[g]:
                out[g] = module.belief
        return out

    @property
    def resets(self) -> int:
        return sum(int(getattr(m, "resets", 0)) for m in self.modules)

    @resets.setter
    def resets(self, value: int) -> None:
        pass  # the count lives in the per-ghost modules
