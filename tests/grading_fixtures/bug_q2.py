"""q2's planted bug: elapse() does not renormalise after ruling out Pacman's cell (the next
observe() normalises, so a real game hides this)."""

from independent_solution import *  # noqa: F403
from independent_solution import ExactInference as _Exact


class ExactInference(_Exact):
    def initialize(self, board, ghost_model, sensor, rng):
        super().initialize(board, ghost_model, sensor, rng)
        self._scale = 1.0

    def elapse(self, pacman):
        # the mass on Pacman's new cell is dropped but the rest is not scaled back up
        self._scale *= 1.0 - float(super().belief[pacman])
        super().elapse(pacman)

    def observe(self, reading, pacman):
        super().observe(reading, pacman)
        self._scale = 1.0

    @property
    def belief(self):
        return super().belief * self._scale
