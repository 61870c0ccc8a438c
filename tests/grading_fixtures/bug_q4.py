"""q4's planted bug: the initial spread puts N // n particles on every cell and drops the
remainder, so N that is not a multiple of n gets too few (and a uniform histogram)."""

from independent_solution import *  # noqa: F403
from independent_solution import ParticleFilter as _Particle


class ParticleFilter(_Particle):
    def __init__(self, particles=300, **options):
        self._asked, self._options = particles, options
        super().__init__(particles=particles, **options)

    def initialize(self, world, ghost, rng):
        n, m = world.board.n, self._asked
        super().__init__(particles=(m // n) * n if m >= n else m, **self._options)
        super().initialize(world, ghost, rng)
