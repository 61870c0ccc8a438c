"""The starter's stubs, as a hostile submission keeps them: every method raises."""

from ghostbusters.inference.base import GhostInference, InferenceModule


class ExactInference(GhostInference):
    def initialize(self, board, ghost_model, sensor, rng):
        raise NotImplementedError

    def observe(self, reading, pacman):
        raise NotImplementedError

    def elapse(self, pacman):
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

    def initialize(self, board, ghost_models, sensor, rng):
        raise NotImplementedError

    def observe(self, observation):
        raise NotImplementedError

    def elapse(self, observation):
        raise NotImplementedError

    @property
    def beliefs(self):
        raise NotImplementedError
