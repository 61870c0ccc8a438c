"""Ways to plant one bug in a correct filter from the outside (wrapping it, not editing it),
so the planted bugs only touch the public interface of the project's filters."""

import copy

import numpy as np

from ghostbusters.inference.base import GhostInference, InferenceModule


def snapshot(module, keep):
    """A copy of ``module``'s state that shares the board, models, sensor and rng."""
    memo = {id(x): x for x in keep}
    return copy.deepcopy(module, memo)


class ForgetfulObserve:
    """observe() starts again from the state of the last elapse (or of initialize)."""

    def _setup(self, inner, keep):
        self.inner, self._keep = inner, keep
        self._snap = snapshot(inner, keep)

    def _observe(self, *args):
        self.inner = snapshot(self._snap, self._keep)
        self.inner.observe(*args)

    def _elapse(self, *args):
        self.inner.elapse(*args)
        self._snap = snapshot(self.inner, self._keep)


class StaleElapse:
    """elapse() moves the state of the last observe (or initialize), not the current one."""

    def _setup(self, inner, keep):
        self.inner, self._keep = inner, keep
        self._snap = snapshot(inner, keep)

    def _observe(self, *args):
        self.inner.observe(*args)
        self._snap = snapshot(self.inner, self._keep)

    def _elapse(self, *args):
        self.inner = snapshot(self._snap, self._keep)
        self.inner.elapse(*args)


class Ghost(GhostInference):
    """A GhostInference that forwards to ``make_inner()`` through a bug mix-in's hooks."""

    def make_inner(self):
        raise NotImplementedError

    def initialize(self, world, ghost, rng):
        super().initialize(world, ghost, rng)
        inner = self.make_inner()
        inner.initialize(world, ghost, rng)
        self._setup(inner, (world, world.board, *world.ghost_models, world.sensor, rng))

    def observe(self, evidence):
        self._observe(evidence)

    def elapse(self, evidence):
        self._elapse(evidence)

    @property
    def belief(self):
        return self.inner.belief


class Joint(InferenceModule):
    """The same for an InferenceModule."""

    def make_inner(self):
        raise NotImplementedError

    def initialize(self, world, rng):
        super().initialize(world, rng)
        inner = self.make_inner()
        inner.initialize(world, rng)
        self._setup(inner, (world, world.board, *world.ghost_models, world.sensor, rng))

    def observe(self, evidence):
        self._observe(evidence)

    def elapse(self, evidence):
        self._elapse(evidence)

    @property
    def beliefs(self):
        return self.inner.beliefs


class BrokenOnReset:
    """Impossible evidence is not handled: the belief becomes 0 / 0 = NaN from then on."""

    def _setup(self, inner, keep):
        self.inner, self.broken = inner, False

    def _count(self):
        return int(getattr(self.inner, "resets", 0))

    def _observe(self, *args):
        before = self._count()
        self.inner.observe(*args)
        self.broken |= self._count() > before

    def _elapse(self, *args):
        before = self._count()
        self.inner.elapse(*args)
        self.broken |= self._count() > before

    @property
    def belief(self):
        b = np.asarray(self.inner.belief, dtype=float)
        return np.full_like(b, np.nan) if self.broken else b
