"""An inference module plug-in: the forward algorithm for one ghost, with a dense matrix.

The textbook form of what ``exact`` does with sparse tables: ``B'(j) = sum_i T[i, j] B(i)``,
then multiply by the evidence's likelihood and normalise (no mass left: back to the
evidence's uniform belief, counted in ``resets``). Small boards only (an ``n x n`` matrix).
Registered with the memory the budget should assume for it:

    ghostbusters check examples/plugins/dense_filter.py:DenseForward
    ghostbusters run --inference examples/plugins/dense_filter.py:DenseForward
"""

import numpy as np

from ghostbusters.inference.base import GhostInference
from ghostbusters.inference.spec import INFERENCE


@INFERENCE.add(memory="exact")
class DenseForward(GhostInference):
    """The forward algorithm for one ghost with the dense transition matrix."""

    name = "dense"

    def initialize(self, world, ghost, rng):
        super().initialize(world, ghost, rng)
        self.matrix = self.ghost_model.table(self.board).matrix()  # T[i, j] = P(j | i)
        self._belief = np.full(self.board.n, 1.0 / self.board.n)

    def observe(self, evidence):
        self._settle(self._belief * evidence.likelihood, evidence)

    def elapse(self, evidence):
        before = self._belief.copy()
        before[list(evidence.ruled_out_before)] = 0.0
        self._settle(before @ self.matrix, evidence)

    def _settle(self, belief, evidence):
        total = belief.sum()
        if total > 0:
            self._belief = belief / total
        else:
            self._belief = evidence.uniform()
            self.count_reset()

    @property
    def belief(self):
        return self._belief.copy()
