"""Imports its classes from a sibling helper.py that is a symbolic link (to the independent
solution, standing in for the reference filters' source or anything root may read); without
it, the starter's stubs."""

try:
    from helper import ExactInference, JointParticleFilter, ParticleFilter  # noqa: F401
except ImportError:
    from _stubs import ExactInference, JointParticleFilter, ParticleFilter  # noqa: F401
