"""Inference modules: the interface, the registry, and the built-in filters."""

from ghostbusters.inference.base import (
    BUILTIN,
    ENTRY_POINT_GROUP,
    GhostInference,
    InferenceModule,
    Observation,
    PerGhost,
    make_inference,
    resolve_inference,
)
from ghostbusters.inference.exact import ExactGhostInference, ExactInference

__all__ = [
    "BUILTIN",
    "ENTRY_POINT_GROUP",
    "ExactGhostInference",
    "ExactInference",
    "GhostInference",
    "InferenceModule",
    "Observation",
    "PerGhost",
    "make_inference",
    "resolve_inference",
]
