"""q8's planted bug: observe() starts from the particles of the last elapse, so readings that
arrive without an elapse between them forget each other (a real game hides this)."""

from _bugs import ForgetfulObserve, Joint
from independent_solution import *  # noqa: F403
from independent_solution import JointParticleFilter as _Joint


class JointParticleFilter(ForgetfulObserve, Joint):
    def __init__(self, particles=600):
        self.particles_asked = particles

    def make_inner(self):
        return _Joint(particles=self.particles_asked)
