"""Finding inference modules: by name, import path, file or entry point, parsed once.

- :data:`INFERENCE` -- the registry of module names (entry-point group
  ``ghostbusters.inference``).
- :class:`ModuleSpec` -- a spec parsed once: a registered name (``exact``, ``particle:300``),
  ``package.module:Class[:options]`` or ``path/to/file.py:Class[:options]``; ``build()``
  makes a fresh module for each game, behind the run-time guard
  (:mod:`ghostbusters.inference.guard`) unless the package wrote it.
- :func:`make_inference` -- both at once.
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import inspect
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ghostbusters.errors import GhostbustersError
from ghostbusters.inference.base import GhostInference, InferenceModule, PerGhost
from ghostbusters.inference.guard import Guarded
from ghostbusters.registry import Registry, parse_spec

ENTRY_POINT_GROUP = "ghostbusters.inference"

#: The inference modules by name (entry-point group ``ghostbusters.inference``).
INFERENCE = Registry("inference", ENTRY_POINT_GROUP)
for _name, _target in (
    ("exact", "ghostbusters.inference.exact:ExactInference"),  # the forward algorithm
    ("exact-ghost", "ghostbusters.inference.exact:ExactGhostInference"),  # one-ghost interface
    ("particle", "ghostbusters.inference.particle:ParticleFilter"),  # one filter per ghost
    ("particle-ghost", "ghostbusters.inference.particle:ParticleGhostInference"),
    ("joint", "ghostbusters.inference.joint:JointParticleFilter"),  # the DBN particle filter
    ("exact-joint", "ghostbusters.inference.exact_joint:ExactJointInference"),
):
    INFERENCE.register(_name, _target)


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
            return Guarded(module, self.text, step_timeout=step_timeout)
        return module


@functools.lru_cache(maxsize=256)
def _accepted(cls: type) -> frozenset[str] | None:
    """The keyword options a class's constructor takes; ``None`` if it takes any (cached per
    class: a module is built for every game)."""
    try:
        params = inspect.signature(cls).parameters
    except (TypeError, ValueError):
        return frozenset()
    if any(p.kind is p.VAR_KEYWORD for p in params.values()):
        return None
    return frozenset(k for k, p in params.items()
                     if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY))


def make_inference(spec: str | ModuleSpec, **defaults: Any) -> InferenceModule:
    """A new, uninitialised module from ``spec`` (:meth:`ModuleSpec.parse` then ``build``)."""
    return ModuleSpec.parse(spec).build(**defaults)
