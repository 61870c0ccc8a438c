"""The inference interface, and how modules are found: by name, import path, file or entry point.

The map of this module
----------------------
- :class:`InferenceModule` -- tracks every ghost at once; ``beliefs`` is ``(G, n)``. The
  joint particle filter and the vectorised exact filter are of this kind.
- :class:`GhostInference` -- tracks one ghost; ``belief`` is ``(n,)``. The simple interface
  for students and third parties. :class:`PerGhost` runs one per ghost and looks like an
  :class:`InferenceModule`, so the agent and the display always see ``(G, n)``.
- :data:`INFERENCE` -- the registry of module names (entry-point group
  ``ghostbusters.inference``).
- :class:`ModuleSpec` -- a spec parsed once: a registered name (``exact``, ``particle:300``),
  ``package.module:Class[:options]`` or ``path/to/file.py:Class[:options]``; ``build()``
  makes a fresh module for each game. :func:`make_inference` does both at once.

The protocol each turn
----------------------
``initialize(world, rng)`` once, then ``observe`` the first
:class:`~ghostbusters.evidence.Evidence`; after that, each turn, ``elapse(evidence)`` (the
ghosts moved) then ``observe(evidence)``, with the same evidence object. A row of ``beliefs``
is ``P(ghost cell | evidence so far)``: it sums to 1 while the ghost lives and is all zeros
once it is captured. The rules (what is ruled out, what a capture means, what the readings
say) come from the evidence; a module multiplies, propagates and normalises. Evidence that is
impossible under the model resets that ghost's belief to ``evidence.uniform()`` and adds one to
``resets``; beliefs never hold NaN. Modules that are not built in run behind a guard that
checks all of this at run time (:mod:`ghostbusters.inference.guard`).
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import sys
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import Evidence, GhostEvidence
from ghostbusters.registry import Registry, parse_spec
from ghostbusters.world import World

ENTRY_POINT_GROUP = "ghostbusters.inference"


class InferenceModule(ABC):
    """Beliefs about every ghost's cell, updated from evidence.

    Subclasses implement :meth:`observe`, :meth:`elapse` and :attr:`beliefs`, and call
    ``super().initialize(world, rng)`` first in their own ``initialize``; that sets
    ``world``, ``board``, ``ghost_models``, ``sensor``, ``rng`` and ``resets``.
    """

    #: The registry name (also shown by the display and in reports).
    name: ClassVar[str] = "custom"

    def initialize(self, world: World, rng: np.random.Generator) -> None:
        """Start tracking the world's ghosts from the uniform prior."""
        self.world = world
        self.board = world.board
        self.ghost_models = world.ghost_models
        self.sensor = world.sensor
        self.rng = rng
        self.resets = 0

    @property
    def num_ghosts(self) -> int:
        return len(self.ghost_models)

    @abstractmethod
    def observe(self, evidence: Evidence) -> None:
        """Condition on this turn's evidence."""

    @abstractmethod
    def elapse(self, evidence: Evidence) -> None:
        """Advance one time step: the ghosts moved (``evidence.ruled_out_before`` says where
        no living ghost was before the move)."""

    @property
    @abstractmethod
    def beliefs(self) -> np.ndarray:
        """(G, n) belief per ghost; zero rows for captured ghosts."""

    def stats(self) -> dict[str, int]:
        """Counters worth reporting in a run summary."""
        return {"resets": int(self.resets)}


class GhostInference(ABC):
    """Beliefs about one ghost's cell: the interface students implement.

    Subclasses call ``super().initialize(world, ghost, rng)`` first in their own
    ``initialize``; that sets ``world``, ``board``, ``ghost`` (its index), ``ghost_model``,
    ``sensor``, ``rng`` and ``resets``.
    """

    name: ClassVar[str] = "custom"

    def initialize(self, world: World, ghost: int, rng: np.random.Generator) -> None:
        """Start tracking ghost number ``ghost`` of ``world`` from the uniform prior."""
        self.world = world
        self.board = world.board
        self.ghost = int(ghost)
        self.ghost_model = world.ghost_models[ghost]
        self.sensor = world.sensor
        self.rng = rng
        self.resets = 0

    @abstractmethod
    def observe(self, evidence: GhostEvidence) -> None:
        """Condition on this turn's evidence about the ghost (``evidence.likelihood``)."""

    @abstractmethod
    def elapse(self, evidence: GhostEvidence) -> None:
        """Advance one time step (``evidence.ruled_out_before``: cells the ghost was not on)."""

    @property
    @abstractmethod
    def belief(self) -> np.ndarray:
        """(n,) the ghost's belief; sums to 1."""


class PerGhost(InferenceModule):
    """One :class:`GhostInference` per ghost, seen as one :class:`InferenceModule`.

    A captured ghost's module is no longer called; its row of :attr:`beliefs` is zero.
    """

    def __init__(self, factory: Callable[[], GhostInference]) -> None:
        self.factory = factory
        probe = factory()
        self.name = getattr(probe, "name", type(probe).__name__)
        self.modules: list[GhostInference] = []

    def initialize(self, world: World, rng: np.random.Generator) -> None:
        super().initialize(world, rng)
        g = world.num_ghosts
        self.modules = [self.factory() for _ in range(g)]
        for k, (module, child) in enumerate(zip(self.modules, rng.spawn(g))):
            module.initialize(world, k, child)
        self.captured = np.zeros(g, dtype=bool)

    def observe(self, evidence: Evidence) -> None:
        self.captured |= evidence.captured
        for g, module in enumerate(self.modules):
            if not self.captured[g]:
                module.observe(evidence.ghost(g))

    def elapse(self, evidence: Evidence) -> None:
        for g, module in enumerate(self.modules):
            if not self.captured[g]:
                module.elapse(evidence.ghost(g))

    @property
    def beliefs(self) -> np.ndarray:
        out = np.zeros((len(self.modules), self.board.n))
        for g, module in enumerate(self.modules):
            if not self.captured[g]:
                out[g] = module.belief
        return out

    @property
    def resets(self) -> int:  # type: ignore[override]
        return sum(int(getattr(m, "resets", 0)) for m in self.modules)

    @resets.setter
    def resets(self, value: int) -> None:
        pass  # the count lives in the per-ghost modules


#: The inference modules by name (entry-point group ``ghostbusters.inference``).
INFERENCE = Registry("inference", ENTRY_POINT_GROUP)
for _name, _target, _help in (
    ("exact", "ghostbusters.inference.exact:ExactInference",
     "the forward algorithm, every ghost at once"),
    ("exact-ghost", "ghostbusters.inference.exact:ExactGhostInference",
     "the forward algorithm on the one-ghost (student) interface"),
    ("particle", "ghostbusters.inference.particle:ParticleFilter",
     "a particle filter per ghost (particle:N,resampling=...,proposal=...)"),
    ("particle-ghost", "ghostbusters.inference.particle:ParticleGhostInference",
     "the particle filter on the one-ghost interface"),
    ("joint", "ghostbusters.inference.joint:JointParticleFilter",
     "the DBN particle filter over every ghost jointly (joint:N)"),
    ("exact-joint", "ghostbusters.inference.exact_joint:ExactJointInference",
     "exact filtering over the joint state (small boards)"),
):
    INFERENCE.register(_name, _target, _help)


def _import_target(target: str) -> Any:
    module_name, _, attr = target.partition(":")
    if module_name.endswith(".py"):
        path = Path(module_name)
        if not path.is_file():
            raise GhostbustersError(f"inference {target!r}: no file {path}")
        unique = f"ghostbusters_user_{abs(hash(path.resolve()))}"
        spec = importlib.util.spec_from_file_location(unique, path)
        if spec is None or spec.loader is None:
            raise GhostbustersError(f"inference {target!r}: cannot load {path}")
        module = importlib.util.module_from_spec(spec)
        sys.modules[unique] = module
        try:
            spec.loader.exec_module(module)
        except (Exception, SystemExit) as exc:  # the user's code: report, never a traceback
            sys.modules.pop(unique, None)
            raise GhostbustersError(
                f"inference {target!r}: loading {path} raised {type(exc).__name__}: {exc}"
            ) from None
    else:
        try:
            module = importlib.import_module(module_name)
        except (Exception, SystemExit) as exc:
            raise GhostbustersError(
                f"inference {target!r}: cannot import {module_name}: "
                f"{type(exc).__name__}: {exc}"
            ) from None
    if not attr:
        raise GhostbustersError(
            f"inference {target!r}: name the class, as {module_name}:ClassName"
        )
    try:
        return getattr(module, attr)
    except AttributeError:
        raise GhostbustersError(f"inference {target!r}: {module_name} has no {attr}") from None


@dataclass(frozen=True)
class ModuleSpec:
    """An inference spec parsed once (see the module docstring).

    Attributes
    ----------
    text : the spec as written.
    cls : the class it names (an :class:`InferenceModule` or :class:`GhostInference`).
    options : the options written in the spec.
    builtin : True for the package's own modules (they run without the run-time guard).
    """

    text: str
    cls: type
    options: dict[str, Any] = field(default_factory=dict)
    builtin: bool = False

    @classmethod
    def parse(cls, text: str) -> ModuleSpec:
        """Resolve ``text`` to a class and its options; a one-line error if it is bad."""
        if isinstance(text, ModuleSpec):
            return text
        head, sep, rest = text.partition(":")
        builtin = INFERENCE.builtin(head)
        if head in INFERENCE:
            target = INFERENCE.get(head)
            spec = parse_spec(text, "inference")
        elif sep and (head.endswith(".py") or "." in head or "/" in head):
            # path/to/file.py:Class[:options] or package.module:Class[:options]
            cls_name, _, opts = rest.partition(":")
            target = _import_target(f"{head}:{cls_name}")
            spec = parse_spec(text, "inference", rest=opts)
        elif head.endswith(".py"):
            raise GhostbustersError(f"inference {text!r}: name the class, as {head}:ClassName")
        else:
            raise GhostbustersError(
                f"unknown inference {text!r}: use one of {INFERENCE.choices()}, "
                "package.module:Class or path/to/file.py:Class"
            )
        if not (inspect.isclass(target) and issubclass(target, InferenceModule | GhostInference)):
            raise GhostbustersError(
                f"inference {text!r}: {target!r} is not an InferenceModule or GhostInference "
                "class")
        options = spec.bind(getattr(target, "positional", None), "inference")
        accepted = _accepted(target)
        if accepted is not None:
            unknown = [k for k in options if k not in accepted]
            if unknown:
                raise GhostbustersError(f"inference {text!r}: no option {', '.join(unknown)}")
        return cls(text=text, cls=target, options=options, builtin=builtin)

    @property
    def name(self) -> str:
        return getattr(self.cls, "name", self.cls.__name__)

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
        accepted = _accepted(self.cls)
        kwargs = {k: v for k, v in defaults.items()
                  if v is not None and (accepted is None or k in accepted)}
        kwargs.update(self.options)
        cls, text = self.cls, self.text

        def make() -> Any:
            try:
                return cls(**kwargs)
            except GhostbustersError:
                raise
            except Exception as exc:
                raise GhostbustersError(
                    f"inference {text!r}: creating {cls.__name__} raised "
                    f"{type(exc).__name__}: {exc}") from None

        module = PerGhost(make) if self.per_ghost else make()
        if guard if guard is not None else not self.builtin:
            from ghostbusters.inference.guard import Guarded

            return Guarded(module, self.text, step_timeout=step_timeout)
        return module


def _accepted(cls: type) -> set[str] | None:
    """The keyword options a class's constructor takes; ``None`` if it takes any."""
    try:
        params = inspect.signature(cls).parameters
    except (TypeError, ValueError):
        return set()
    if any(p.kind is p.VAR_KEYWORD for p in params.values()):
        return None
    return {k for k, p in params.items() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}


def make_inference(spec: str | ModuleSpec, **defaults: Any) -> InferenceModule:
    """A new, uninitialised module from ``spec`` (:meth:`ModuleSpec.parse` then ``build``)."""
    return ModuleSpec.parse(spec).build(**defaults)
