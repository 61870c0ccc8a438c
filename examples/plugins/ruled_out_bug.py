"""The planted bug of ``ruled_out_question.toml``: a student's exact inference whose elapse
forgets ``evidence.ruled_out_before`` (the cells Pacman has just ruled out). Everything else is
right, so the question it was written for is the one that must catch it:

    ghostbusters grade examples/plugins/ruled_out_bug.py --add-cases examples/plugins \\
        --questions q10
"""

import numpy as np

from ghostbusters.inference.base import GhostInference


class ExactInference(GhostInference):
    def initialize(self, world, ghost, rng):
        super().initialize(world, ghost, rng)
        self._belief = np.full(self.board.n, 1.0 / self.board.n)
        self._table = self.ghost_model.table(self.board)

    def observe(self, evidence):
        b = self._belief * evidence.likelihood
        if b.sum() > 0:
            self._belief = b / b.sum()
        else:  # impossible evidence: start again
            self.resets += 1
            self._belief = np.array(evidence.uniform())

    def elapse(self, evidence):
        # THE PLANTED BUG: the cells in evidence.ruled_out_before keep their probability
        b = self._table.elapse(self._belief)
        self._belief = b / b.sum()

    @property
    def belief(self):
        return self._belief
