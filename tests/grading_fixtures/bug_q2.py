"""q2's planted bug: elapse() does not renormalise after ruling out Pacman's cell (the next
observe() normalises, so a real game hides this)."""

from independent_solution import *  # noqa: F403
from independent_solution import ExactInference as _Exact


class ExactInference(_Exact):
    def initialize(self, world, ghost, rng):
        super().initialize(world, ghost, rng)
        self._scale = 1.0

    def elapse(self, evidence):
        # the mass on Pacman's new cell is dropped but the rest is not scaled back up
        self._scale *= 1.0 - float(super().belief[list(evidence.ruled_out_before)].sum())
        super().elapse(evidence)

    def observe(self, evidence):
        super().observe(evidence)
        self._scale = 1.0

    @property
    def belief(self):
        return super().belief * self._scale
