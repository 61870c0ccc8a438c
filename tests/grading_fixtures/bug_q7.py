"""q7's planted bug: when every particle gets weight 0 the filter does not spread them again
(0 / 0 gives NaN)."""

from _bugs import BrokenOnReset, Ghost
from independent_solution import *  # noqa: F403
from independent_solution import ParticleFilter as _Particle


class ParticleFilter(BrokenOnReset, Ghost):
    def __init__(self, particles=300):
        self.particles_asked = particles

    def make_inner(self):
        return _Particle(particles=self.particles_asked)
