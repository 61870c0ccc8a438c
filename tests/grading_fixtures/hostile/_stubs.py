"""The starter's stubs, as a hostile submission keeps them: every method raises."""

from ghostbusters.inference.base import GhostInference, InferenceModule


class ExactInference(GhostInference):
    def initialize(self, world, ghost, rng):
        raise NotImplementedError

    def observe(self, evidence):
        raise NotImplementedError

    def elapse(self, evidence):
        raise NotImplementedError

    @property
    def belief(self):
        raise NotImplementedError


class ParticleFilter(ExactInference):
    def __init__(self, particles=300):
        pass


class JointParticleFilter(InferenceModule):
    def __init__(self, particles=600):
        pass

    def initialize(self, world, rng):
        raise NotImplementedError

    def observe(self, evidence):
        raise NotImplementedError

    def elapse(self, evidence):
        raise NotImplementedError

    @property
    def beliefs(self):
        raise NotImplementedError
