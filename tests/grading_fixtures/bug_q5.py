"""q5's planted bug: observe() starts from the particles of the last elapse, so readings that
arrive without an elapse between them forget each other (a real game hides this)."""

from _bugs import ForgetfulObserve, Ghost
from independent_solution import *  # noqa: F403
from independent_solution import ParticleFilter as _Particle


class ParticleFilter(ForgetfulObserve, Ghost):
    def __init__(self, particles=300):
        self.particles_asked = particles

    def make_inner(self):
        return _Particle(particles=self.particles_asked)
