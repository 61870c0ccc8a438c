"""The inference interface, and how modules are found by name, by import path or by file.

The map of this module
----------------------
- :class:`Observation` -- what Pacman knows at the start of a turn: his cell and one reading
  per ghost (``None`` once a ghost is captured). Never the ghosts' true cells.
- :class:`InferenceModule` -- tracks every ghost at once; ``beliefs`` is ``(G, n)``. The
  joint particle filter and the vectorised exact filter are of this kind.
- :class:`GhostInference` -- tracks one ghost; ``belief`` is ``(n,)``. The simple interface
  for students and third parties. :class:`PerGhost` runs one per ghost and looks like an
  :class:`InferenceModule`, so the agent and the display always see ``(G, n)``.
- :func:`make_inference` -- a module from a spec: a registered name (``exact``,
  ``particle:300``), ``package.module:Class``, ``path/to/file.py:Class``, or a name in the
  entry-point group ``ghostbusters.inference``.

The protocol each turn
----------------------
``initialize`` once, then ``observe`` the first observation; after that, each turn, ``elapse``
(the ghosts moved, with Pacman already on his new cell) then ``observe``. A row of ``beliefs``
is ``P(ghost cell | readings so far)``: it sums to 1 while the ghost lives and is all zeros once
it is captured. Evidence that is impossible under the model resets that ghost's belief to
uniform and adds one to ``resets``; beliefs never hold NaN.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import sys
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ghostbusters.board import Board
from ghostbusters.errors import GhostbustersError
from ghostbusters.models.ghosts import GhostModel
from ghostbusters.models.sensors import Sensor

ENTRY_POINT_GROUP = "ghostbusters.inference"


@dataclass(frozen=True)
class Observation:
    """What Pacman knows at the start of a turn.

    Attributes
    ----------
    turn : 0 for the first observation, then one more per turn.
    pacman : Pacman's cell (when the ghosts moved and when the readings were taken).
    readings : one reading per ghost, ``None`` for a captured ghost.
    """

    turn: int
    pacman: int
    readings: tuple[int | None, ...]

    @property
    def captured(self) -> np.ndarray:
        """(G,) bool: which ghosts are captured."""
        return self.reading_array < 0

    @cached_property
    def reading_array(self) -> np.ndarray:
        """(G,) int: the readings as an array, ``-1`` for a captured ghost (read-only)."""
        values = np.array([-1 if r is None else r for r in self.readings], dtype=np.int64)
        values.flags.writeable = False
        return values


class InferenceModule(ABC):
    """Beliefs about every ghost's cell, updated from observations.

    Subclasses implement :meth:`observe`, :meth:`elapse` and :attr:`beliefs`, and call
    ``super().initialize(...)`` first in their own ``initialize``.
    """

    #: The registry name (also shown by the display and in reports).
    name: ClassVar[str] = "custom"

    def initialize(
        self,
        board: Board,
        ghost_models: Sequence[GhostModel],
        sensor: Sensor,
        rng: np.random.Generator,
    ) -> None:
        """Start tracking ``len(ghost_models)`` ghosts on ``board`` from the uniform prior."""
        self.board = board
        self.ghost_models = tuple(ghost_models)
        self.sensor = sensor
        self.rng = rng
        self.resets = 0

    @property
    def num_ghosts(self) -> int:
        return len(self.ghost_models)

    @abstractmethod
    def observe(self, observation: Observation) -> None:
        """Condition on the readings of ``observation``."""

    @abstractmethod
    def elapse(self, observation: Observation) -> None:
        """Advance one time step: the ghosts moved with Pacman on ``observation.pacman``."""

    @property
    @abstractmethod
    def beliefs(self) -> np.ndarray:
        """(G, n) belief per ghost; zero rows for captured ghosts."""

    def stats(self) -> dict[str, int]:
        """Counters worth reporting in a run summary."""
        return {"resets": int(self.resets)}


class GhostInference(ABC):
    """Beliefs about one ghost's cell: the interface students implement.

    Subclasses call ``super().initialize(...)`` first in their own ``initialize``.
    """

    name: ClassVar[str] = "custom"

    def initialize(
        self, board: Board, ghost_model: GhostModel, sensor: Sensor, rng: np.random.Generator
    ) -> None:
        """Start tracking one ghost on ``board`` from the uniform prior."""
        self.board = board
        self.ghost_model = ghost_model
        self.sensor = sensor
        self.rng = rng
        self.resets = 0

    @abstractmethod
    def observe(self, reading: int, pacman: int) -> None:
        """Condition on one reading taken with Pacman on ``pacman``."""

    @abstractmethod
    def elapse(self, pacman: int) -> None:
        """Advance one time step; Pacman is on ``pacman`` as the ghost moves."""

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

    def initialize(
        self,
        board: Board,
        ghost_models: Sequence[GhostModel],
        sensor: Sensor,
        rng: np.random.Generator,
    ) -> None:
        super().initialize(board, ghost_models, sensor, rng)
        self.modules = [self.factory() for _ in ghost_models]
        for module, model, child in zip(self.modules, ghost_models, rng.spawn(len(ghost_models))):
            module.initialize(board, model, sensor, child)
        self.captured = np.zeros(len(ghost_models), dtype=bool)

    def observe(self, observation: Observation) -> None:
        for g, module in enumerate(self.modules):
            reading = observation.readings[g]
            if reading is None:
                self.captured[g] = True
            elif not self.captured[g]:
                module.observe(reading, observation.pacman)

    def elapse(self, observation: Observation) -> None:
        for g, module in enumerate(self.modules):
            if not self.captured[g]:
                module.elapse(observation.pacman)

    @property
    def beliefs(self) -> np.ndarray:
        out = np.zeros((len(self.modules), self.board.n))
        for g, module in enumerate(self.modules):
            if not self.captured[g]:
                out[g] = module.belief
        return out

    @property
    def resets(self) -> int:  # type: ignore[override]
        return sum(int(getattr(m, "resets", 0)) for m in getattr(self, "modules", ()))

    @resets.setter
    def resets(self, value: int) -> None:
        pass  # the count lives in the per-ghost modules


#: Built-in modules: name -> "module:Class" (imported only when asked for).
BUILTIN: dict[str, str] = {
    "exact": "ghostbusters.inference.exact:ExactInference",
    "exact-ghost": "ghostbusters.inference.exact:ExactGhostInference",
    "particle": "ghostbusters.inference.particle:ParticleFilter",
    "particle-ghost": "ghostbusters.inference.particle:ParticleGhostInference",
    "joint": "ghostbusters.inference.joint:JointParticleFilter",
    "exact-joint": "ghostbusters.inference.exact_joint:ExactJointInference",
}


def register_builtin(name: str, target: str) -> None:
    """Add a built-in module name (used by the package's own inference modules)."""
    BUILTIN[name] = target


def _parse_options(text: str, positional: str | None) -> dict[str, Any]:
    options: dict[str, Any] = {}
    for item in filter(None, text.split(",")):
        key, eq, value = item.partition("=")
        if not eq:
            if positional is None or positional in options:
                raise GhostbustersError(f"inference option {item!r}: write it as key=value")
            key, value = positional, key
        value = value.strip()
        for cast in (int, float):
            try:
                options[key.strip()] = cast(value)
                break
            except ValueError:
                continue
        else:
            options[key.strip()] = value
    return options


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


def resolve_inference(spec: str) -> tuple[type, dict[str, Any]]:
    """The class and the options that a spec names (see the module docstring)."""
    head, sep, rest = spec.partition(":")
    eps = {} if head in BUILTIN else {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}
    if head in BUILTIN or head in eps:
        cls = _import_target(BUILTIN[head]) if head in BUILTIN else eps[head].load()
        options = _parse_options(rest, getattr(cls, "positional", None))
    elif sep and (head.endswith(".py") or "." in head or "/" in head):
        # path/to/file.py:Class[:options] or package.module:Class[:options]
        cls_name, _, opts = rest.partition(":")
        cls = _import_target(f"{head}:{cls_name}")
        options = _parse_options(opts, getattr(cls, "positional", None))
    elif head.endswith(".py"):
        raise GhostbustersError(f"inference {spec!r}: name the class, as {head}:ClassName")
    else:
        known = ", ".join(sorted(set(BUILTIN) | set(eps)))
        raise GhostbustersError(
            f"unknown inference {spec!r}: use one of {known}, package.module:Class "
            "or path/to/file.py:Class"
        )
    if not (inspect.isclass(cls) and issubclass(cls, InferenceModule | GhostInference)):
        raise GhostbustersError(
            f"inference {spec!r}: {cls!r} is not an InferenceModule or GhostInference class"
        )
    return cls, options


def make_inference(spec: str, **defaults: Any) -> InferenceModule:
    """A new, uninitialised module from ``spec``.

    Parameters
    ----------
    spec : ``exact``, ``particle:300``, ``particle:n=300,resampling=stratified``,
        ``package.module:Class`` or ``path/to/file.py:Class``.
    defaults : options (e.g. from CLI flags) for classes whose constructor accepts them;
        options written in the spec win.
    """
    cls, options = resolve_inference(spec)
    try:
        accepted = inspect.signature(cls).parameters
    except (TypeError, ValueError):
        accepted = {}
    takes_any = any(p.kind is p.VAR_KEYWORD for p in accepted.values())
    kwargs = {k: v for k, v in defaults.items() if v is not None and (takes_any or k in accepted)}
    unknown = [k for k in options if not (takes_any or k in accepted)]
    if unknown:
        raise GhostbustersError(f"inference {spec!r}: no option {', '.join(unknown)}")
    kwargs.update(options)

    def build() -> Any:
        try:
            return cls(**kwargs)
        except GhostbustersError:
            raise
        except Exception as exc:
            raise GhostbustersError(
                f"inference {spec!r}: creating {cls.__name__} raised {type(exc).__name__}: {exc}"
            ) from None

    if issubclass(cls, GhostInference):
        return PerGhost(build)
    return build()
