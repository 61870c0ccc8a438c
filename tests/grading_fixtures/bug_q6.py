"""q6's planted bug: elapse() moves the particles left by the last observe (or initialize), so
time steps without a reading between them do not add up (a real game hides this)."""

from _bugs import Ghost, StaleElapse
from independent_solution import *  # noqa: F403
from independent_solution import ParticleFilter as _Particle


class ParticleFilter(StaleElapse, Ghost):
    def __init__(self, particles=300):
        self.particles_asked = particles

    def make_inner(self):
        return _Particle(particles=self.particles_asked)
