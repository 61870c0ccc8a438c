"""Inference modules: the interface, the wrapper base, the registry and specs, the guard, the
built-in filters."""

from ghostbusters.inference.base import GhostInference, InferenceModule, ParticleSet, PerGhost
from ghostbusters.inference.exact import ExactGhostInference, ExactInference
from ghostbusters.inference.spec import ENTRY_POINT_GROUP, INFERENCE, ModuleSpec, make_inference
from ghostbusters.inference.wrapper import ModuleWrapper

__all__ = [
    "ENTRY_POINT_GROUP",
    "INFERENCE",
    "ExactGhostInference",
    "ExactInference",
    "GhostInference",
    "InferenceModule",
    "ModuleSpec",
    "ModuleWrapper",
    "ParticleSet",
    "PerGhost",
    "make_inference",
]
