"""The inference interface: modules of every ghost at once, or of one ghost.

The map of this module
----------------------
- :class:`InferenceModule` -- tracks every ghost at once; ``beliefs`` is ``(G, n)``. The
  joint particle filter and the vectorised exact filter are of this kind.
- :class:`GhostInference` -- tracks one ghost; ``belief`` is ``(n,)``. The simple interface
  for students and third parties. :class:`PerGhost` runs one per ghost and looks like an
  :class:`InferenceModule`, so the agent and the display always see ``(G, n)``. (It is an
  adapter, not a wrapper: it holds ``G`` modules of the other interface, so it is the
  ``unwrapped`` module itself.)
- :class:`ParticleSet` -- what :meth:`InferenceModule.particle_set` returns for a module that
  keeps particles (the display draws them); ``None`` for one that does not.

Wrappers (a module around a module: the guard, timing, the checker) build on
:class:`~ghostbusters.inference.wrapper.ModuleWrapper`; ``module.unwrapped`` is the innermost.

Finding modules by name is :mod:`ghostbusters.inference.spec` (``ModuleSpec``,
``make_inference``, the ``INFERENCE`` registry).

The protocol each turn
----------------------
``initialize(world, rng)`` once, then ``observe`` the first
:class:`~ghostbusters.evidence.Evidence`; after that, each turn, ``elapse(evidence)`` (the
ghosts moved) then ``observe(evidence)``, with the same evidence object: every caller does this
through :meth:`InferenceModule.update`, the one place it is written. A row of ``beliefs``
is ``P(ghost cell | evidence so far)``: it sums to 1 while the ghost lives and is all zeros
once it is captured. The rules (what is ruled out, what a capture means, what the readings
say) come from the evidence; a module multiplies, propagates and normalises. Evidence that is
impossible under the model resets that ghost's belief to ``evidence.uniform()`` and is counted
by ``self.count_reset()`` (``resets`` is read-only: the base class owns the count); beliefs
never hold NaN. Modules that are not built in run behind a guard that checks all of this at
run time (:mod:`ghostbusters.inference.guard`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from ghostbusters.evidence import Evidence, GhostEvidence
from ghostbusters.world import World


@dataclass(frozen=True)
class ParticleSet:
    """A module's particles as the display reads them (read them before the next update: the
    arrays are read-only views of the module's own).

    Attributes
    ----------
    positions : the particles' cells (integers): ``(G, N)`` (one row of ``N`` per ghost) for the
        ``"per-ghost"`` layout, ``(N, G)`` (one row per particle, a cell per ghost) for
        ``"joint"``.
    log_weights : the particles' log weights, shaped as ``positions`` for ``"per-ghost"`` and
        ``(N,)`` for ``"joint"``; ``None`` when they are equal.
    layout : ``"per-ghost"`` or ``"joint"``.
    """

    positions: np.ndarray
    log_weights: np.ndarray | None
    layout: Literal["per-ghost", "joint"]

    def __post_init__(self) -> None:
        if self.layout not in ("per-ghost", "joint") or np.ndim(self.positions) != 2 \
                or not np.issubdtype(np.asarray(self.positions).dtype, np.integer):
            raise ValueError(f"a particle set is (G, N) per-ghost or (N, G) joint cells, got "
                             f"{np.shape(self.positions)} {self.layout!r}")
        weights = self.log_weights
        shape = self.positions.shape if self.layout == "per-ghost" else self.positions.shape[:1]
        if weights is not None and np.shape(weights) != shape:
            raise ValueError(f"{self.layout} log weights must have shape {shape}, got "
                             f"{np.shape(weights)}")

    @classmethod
    def of(cls, positions: np.ndarray, log_weights: np.ndarray | None,
           layout: Literal["per-ghost", "joint"]) -> ParticleSet:
        """A set of read-only views of a module's arrays (no copy)."""
        def frozen(a: np.ndarray) -> np.ndarray:
            view = a.view()
            view.flags.writeable = False
            return view
        return cls(frozen(positions), None if log_weights is None else frozen(log_weights),
                   layout)

    @property
    def by_ghost(self) -> np.ndarray:
        """``(G, N)``: each ghost's particle cells, whatever the layout."""
        return self.positions if self.layout == "per-ghost" else self.positions.T


class _ResetCounter:
    """The count of belief resets (impossible evidence), owned by the base classes: a module
    calls :meth:`count_reset`; ``resets`` is read-only."""

    _resets: int = 0

    @property
    def resets(self) -> int:
        """How many times impossible evidence reset a belief since ``initialize``."""
        return self._resets

    def count_reset(self, count: int = 1) -> None:
        """Count ``count`` belief resets (impossible evidence)."""
        self._resets += int(count)


class InferenceModule(_ResetCounter, ABC):
    """Beliefs about every ghost's cell, updated from evidence.

    Subclasses implement :meth:`observe`, :meth:`elapse` and :attr:`beliefs`, and call
    ``super().initialize(world, rng)`` first in their own ``initialize``; that sets
    ``world``, ``board``, ``ghost_models``, ``sensor`` and ``rng`` and zeroes ``resets``
    (counted by :meth:`count_reset`). A module that keeps particles says so in
    :meth:`particle_set`.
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
        self._resets = 0

    @property
    def num_ghosts(self) -> int:
        return len(self.ghost_models)

    @property
    def unwrapped(self) -> InferenceModule:
        """The module itself; a wrapper's is the innermost module it wraps."""
        return self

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

    def particle_set(self) -> ParticleSet | None:
        """The particles, for a module that keeps them (the display draws them); ``None``
        (the default) for one that does not."""
        return None


class GhostInference(_ResetCounter, ABC):
    """Beliefs about one ghost's cell: the interface students implement.

    Subclasses call ``super().initialize(world, ghost, rng)`` first in their own
    ``initialize``; that sets ``world``, ``board``, ``ghost`` (its index), ``ghost_model``,
    ``sensor`` and ``rng`` and zeroes ``resets`` (counted by :meth:`count_reset`).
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
        self._resets = 0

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

    def particle_set(self) -> ParticleSet | None:
        """The ghost's particles (a ``(1, N)`` ``"per-ghost"`` set) for a module that keeps
        them; ``None`` (the default) for one that does not."""
        return None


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
        return sum(int(m.resets) for m in self.modules)  # each ghost's module counts its own

    def particle_set(self) -> ParticleSet | None:
        """Every ghost's particles as one ``"per-ghost"`` set, when each ghost's module keeps
        the same number of them."""
        sets = [s for s in (m.particle_set() for m in self.modules) if s is not None]
        if not sets or len(sets) < len(self.modules) or any(
                s.positions.shape != sets[0].positions.shape
                or (s.log_weights is None) != (sets[0].log_weights is None) for s in sets):
            return None
        weights = [s.log_weights for s in sets if s.log_weights is not None]
        return ParticleSet.of(np.concatenate([s.positions for s in sets]),
                              np.concatenate(weights) if weights else None, "per-ghost")
