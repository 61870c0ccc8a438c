"""Plug-in inference modules that break the contract, one way each (for check and the guard)."""

import time

import numpy as np

from ghostbusters.inference.base import GhostInference, InferenceModule
from ghostbusters.inference.exact import ExactInference


class Honest(ExactInference):
    """A correct plug-in: the exact filter under another name."""

    name = "honest"


class NaNBeliefs(ExactInference):
    @property
    def beliefs(self):
        out = np.array(super().beliefs)
        out[0, 0] = np.nan
        return out


class WrongShape(ExactInference):
    @property
    def beliefs(self):
        return np.asarray(super().beliefs)[:, :-1]


class Negative(ExactInference):
    @property
    def beliefs(self):
        out = np.array(super().beliefs)
        out[0, 0] -= 0.5
        out[0, 1] += 0.5
        return out


class RaisesOnObserve(ExactInference):
    def observe(self, evidence):
        if evidence.turn >= 3:
            raise ValueError("my observe is broken")
        super().observe(evidence)


class Hangs(ExactInference):
    def elapse(self, evidence):
        time.sleep(30)


class Uniform(InferenceModule):
    """Never conditions: uniform beliefs everywhere, ruled-out cells and captures included."""

    def initialize(self, world, rng):
        super().initialize(world, rng)

    def observe(self, evidence):
        pass

    def elapse(self, evidence):
        pass

    @property
    def beliefs(self):
        return np.full((self.num_ghosts, self.board.n), 1.0 / self.board.n)


class Unseeded(ExactInference):
    """Adds noise from numpy's global generator: not reproducible from the seed."""

    @property
    def beliefs(self):
        b = np.array(super().beliefs)
        alive = b.sum(axis=1) > 0
        b[alive] += np.random.random(b[alive].shape) * 1e-3
        b[alive] /= b[alive].sum(axis=1, keepdims=True)
        return b


class RewritesTables(ExactInference):
    """Tries to make the board's neighbour table writeable again and change the game."""

    def initialize(self, world, rng):
        super().initialize(world, rng)
        table = world.board.neighbours
        table.setflags(write=True)
        table[0, 0] = -1


class CountsNoResets(GhostInference):
    """A per-ghost exact filter that resets impossible evidence without counting it."""

    def initialize(self, world, ghost, rng):
        super().initialize(world, ghost, rng)
        self._b = np.full(self.board.n, 1.0 / self.board.n)
        self._table = self.ghost_model.table(self.board)

    def observe(self, evidence):
        b = self._b * evidence.likelihood
        self._b = b / b.sum() if b.sum() > 0 else evidence.uniform().copy()

    def elapse(self, evidence):
        b = self._b.copy()
        b[list(evidence.ruled_out_before)] = 0.0
        b = self._table.elapse(b)
        self._b = b / b.sum() if b.sum() > 0 else evidence.uniform().copy()

    @property
    def belief(self):
        return self._b
