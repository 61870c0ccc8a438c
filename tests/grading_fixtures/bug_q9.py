"""q9's planted bug: elapse() moves each ghost as if the others were not there (the ghost
model's one-ghost probabilities), which is wrong for ghosts that avoid each other."""

from independent_solution import *  # noqa: F403
from independent_solution import JointParticleFilter as _Joint

from ghostbusters.models.ghosts import GhostModel


class _Blind(GhostModel):
    """The same model, blind to the other ghosts."""

    uses_context = False

    def __init__(self, inner):
        self.inner, self.name = inner, inner.name

    def params(self):
        return self.inner.params()

    def cell_probs(self, board):
        return self.inner.cell_probs(board)


class JointParticleFilter(_Joint):
    def initialize(self, world, rng):
        super().initialize(world.with_models([_Blind(m) for m in world.ghost_models]), rng)
