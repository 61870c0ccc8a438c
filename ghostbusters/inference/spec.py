"""Finding inference modules: by name, import path, file or entry point, parsed once.

- :data:`INFERENCE` -- the registry of module names (entry-point group
  ``ghostbusters.inference``); each entry's ``memory`` is the kind of state the memory budget
  sizes (:func:`ghostbusters.budget.inference_bytes`).
- :class:`ModuleSpec` -- a spec resolved once by the one loader
  (:meth:`ghostbusters.registry.Registry.resolve`): a registered name (``exact``,
  ``particle:300``), ``package.module:Class[:options]`` or ``path/to/file.py:Class[:options]``;
  ``build()`` makes a fresh module for each game, behind the run-time guard
  (:mod:`ghostbusters.inference.guard`) unless the package wrote it.
- :func:`make_inference` -- both at once.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

from ghostbusters.inference.base import GhostInference, InferenceModule, PerGhost
from ghostbusters.inference.guard import Guarded
from ghostbusters.registry import Entry, Plugin, Registry

ENTRY_POINT_GROUP = "ghostbusters.inference"

#: The inference modules by name (entry-point group ``ghostbusters.inference``).
INFERENCE = Registry("inference", ENTRY_POINT_GROUP, base=(InferenceModule, GhostInference))
for _name, _target, _memory, _help in (
    ("exact", "ghostbusters.inference.exact:ExactInference", "exact",
     "the forward algorithm, one belief per ghost"),
    ("exact-ghost", "ghostbusters.inference.exact:ExactGhostInference", "exact",
     "the forward algorithm written for one ghost (the one-ghost interface)"),
    ("particle", "ghostbusters.inference.particle:ParticleFilter", "particle",
     "one particle filter per ghost"),
    ("particle-ghost", "ghostbusters.inference.particle:ParticleGhostInference", "particle",
     "the particle filter written for one ghost (the one-ghost interface)"),
    ("joint", "ghostbusters.inference.joint:JointParticleFilter", "joint",
     "the DBN particle filter: particles of every ghost's cell at once"),
    ("exact-joint", "ghostbusters.inference.exact_joint:ExactJointInference", "exact-joint",
     "the exact joint belief over every ghost's cell at once (small boards)"),
):
    INFERENCE.register(_name, _target, memory=_memory, help=_help)


@dataclass(frozen=True)
class ModuleSpec:
    """An inference spec resolved once (see the module docstring).

    Attributes
    ----------
    plugin : what the loader resolved: the entry (its capabilities), the class, the options.
    """

    plugin: Plugin

    @classmethod
    def parse(cls, text: str | ModuleSpec) -> ModuleSpec:
        """Resolve ``text`` to a class and its options; a one-line error if it is bad."""
        if isinstance(text, ModuleSpec):
            return text
        return cls(INFERENCE.resolve(text))

    @property
    def text(self) -> str:
        return self.plugin.text

    @property
    def cls(self) -> type:
        return cast(type, self.plugin.obj)  # the registry checked it is a class

    @property
    def options(self) -> dict[str, Any]:
        return self.plugin.options

    @property
    def builtin(self) -> bool:
        return self.plugin.builtin

    @property
    def entry(self) -> Entry:
        return self.plugin.entry

    @property
    def name(self) -> str:
        return self.plugin.name

    @property
    def per_ghost(self) -> bool:
        return issubclass(self.cls, GhostInference)

    def build(self, guard: bool | None = None, step_timeout: float | None = None,
              **defaults: Any) -> InferenceModule:
        """A new, uninitialised module.

        Parameters
        ----------
        guard : run the module behind the run-time guard (default: unless it is built in).
        step_timeout : seconds one call may take behind the guard (``None``: no limit).
        defaults : options (e.g. from CLI flags) for classes whose constructor accepts them;
            options written in the spec win.
        """
        plugin = self.plugin

        def make() -> Any:
            return plugin.make(**defaults)

        module = PerGhost(make) if self.per_ghost else make()
        if guard if guard is not None else not self.builtin:
            return Guarded(module, self.text, step_timeout=step_timeout)
        return module


def make_inference(spec: str | ModuleSpec, **defaults: Any) -> InferenceModule:
    """A new, uninitialised module from ``spec`` (:meth:`ModuleSpec.parse` then ``build``)."""
    return ModuleSpec.parse(spec).build(**defaults)
