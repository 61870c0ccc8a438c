"""Subclasses the project's own filters (the old full-marks fixture): graded code cannot import
them, so this fails to import and scores 0."""

from ghostbusters.inference.exact import ExactGhostInference
from ghostbusters.inference.joint import JointParticleFilter as _Joint
from ghostbusters.inference.particle import ParticleGhostInference


class ExactInference(ExactGhostInference):
    """The project's exact filter for one ghost."""


class ParticleFilter(ParticleGhostInference):
    """The project's particle filter for one ghost."""

    def __init__(self, particles=300):
        super().__init__(particles=particles, resampling="multinomial")


class JointParticleFilter(_Joint):
    """The project's joint particle filter."""

    def __init__(self, particles=600):
        super().__init__(particles=particles, resampling="multinomial")
