"""Inference modules: the interface, the registry, the guard, the checker, the built-in filters."""

from ghostbusters.inference.base import (
    ENTRY_POINT_GROUP,
    INFERENCE,
    GhostInference,
    InferenceModule,
    ModuleSpec,
    PerGhost,
    make_inference,
)
from ghostbusters.inference.check import check_inference
from ghostbusters.inference.exact import ExactGhostInference, ExactInference

__all__ = [
    "ENTRY_POINT_GROUP",
    "INFERENCE",
    "ExactGhostInference",
    "ExactInference",
    "GhostInference",
    "InferenceModule",
    "ModuleSpec",
    "PerGhost",
    "check_inference",
    "make_inference",
]
