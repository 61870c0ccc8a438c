"""The one base of every module that wraps a module (in the manner of Gymnasium's ``Wrapper``).

- :class:`ModuleWrapper` -- holds ``inner`` and forwards the whole protocol to it, one explicit
  method each (no ``__getattr__``): ``initialize``, ``elapse``, ``observe``, ``beliefs``,
  ``stats``, ``resets``, ``particle_set``; ``unwrapped`` is the innermost module. A wrapper
  overrides only what it adds (the guard checks, ``Timed`` times, the checker checks) and
  calls ``super()`` for the rest.

``update`` is not forwarded: it is the template method of
:class:`~ghostbusters.inference.base.InferenceModule` ("elapse unless first, then observe")
run on the wrapper's own ``elapse`` and ``observe``, so what a wrapper adds to either part
applies to every turn a caller feeds it.

Every wrapper can be built from its inner module alone (its other arguments have defaults):
the contract test builds each subclass that way, so a new wrapper is checked without a list.
"""

from __future__ import annotations

import numpy as np

from ghostbusters.evidence import Evidence
from ghostbusters.inference.base import InferenceModule, ParticleSet
from ghostbusters.world import World


class ModuleWrapper(InferenceModule):
    """A module around ``inner`` that forwards the protocol (see the module docstring).

    ``initialize`` also initialises the wrapper's own base (``world``, ``board``, ...,
    ``num_ghosts``) so a wrapper can read them.
    """

    def __init__(self, inner: InferenceModule) -> None:
        self.inner = inner
        self.name = inner.name

    @property
    def unwrapped(self) -> InferenceModule:
        return self.inner.unwrapped

    def initialize(self, world: World, rng: np.random.Generator) -> None:
        super().initialize(world, rng)
        self.inner.initialize(world, rng)

    def elapse(self, evidence: Evidence) -> None:
        self.inner.elapse(evidence)

    def observe(self, evidence: Evidence) -> None:
        self.inner.observe(evidence)

    @property
    def beliefs(self) -> np.ndarray:
        return self.inner.beliefs

    @property
    def resets(self) -> int:
        return self.inner.resets

    def stats(self) -> dict[str, int]:
        return self.inner.stats()

    def particle_set(self) -> ParticleSet | None:
        return self.inner.particle_set()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.inner!r})"
