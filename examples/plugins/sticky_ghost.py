"""A ghost model plug-in: a ghost that stays put with probability ``q``, else moves at random.

Its one parameter is a dataclass field, so ``spec()`` (``sticky:q=0.9``), game records and
the tables cached per board all know it: ``sticky:q=0.9`` and ``sticky:q=0.1`` get tables of
their own. Registering it here makes the name ``sticky`` work once this file is loaded:

    ghostbusters run --ghosts examples/plugins/sticky_ghost.py:Sticky:q=0.9
"""

from dataclasses import dataclass

import numpy as np

from ghostbusters.models.ghosts import GHOST_MODELS, GhostModel


@GHOST_MODELS.add
@dataclass(frozen=True)
class Sticky(GhostModel):
    """Stays put with probability q, else moves uniformly among its legal moves."""

    q: float = 0.5
    name = "sticky"
    positional = "q"  # sticky:0.9 means q=0.9

    def cell_probs(self, board):
        legal = (board.neighbours >= 0).astype(float)  # column 0 (Stop) is always legal
        stay = np.zeros_like(legal)
        stay[:, 0] = 1.0
        return self.q * stay + (1 - self.q) * legal / legal.sum(axis=1, keepdims=True)
