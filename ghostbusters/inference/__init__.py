"""Inference modules: the interface, the registry and specs, the guard, the built-in filters."""

from ghostbusters.inference.base import GhostInference, InferenceModule, PerGhost
from ghostbusters.inference.exact import ExactGhostInference, ExactInference
from ghostbusters.inference.spec import ENTRY_POINT_GROUP, INFERENCE, ModuleSpec, make_inference

__all__ = [
    "ENTRY_POINT_GROUP",
    "INFERENCE",
    "ExactGhostInference",
    "ExactInference",
    "GhostInference",
    "InferenceModule",
    "ModuleSpec",
    "PerGhost",
    "make_inference",
]
