"""One registry mechanism for every kind of plug-in: ghosts, sensors, agents, inference, resampling.

The map of this module
----------------------
- :class:`Registry` -- names to objects (classes or functions) of one kind, registered by the
  package (lazily, as ``"module:attr"`` targets, so nothing is imported before it is asked
  for) and extended by other packages through an entry-point group
  (``ghostbusters.ghosts``, ``ghostbusters.sensors``, ``ghostbusters.agents``,
  ``ghostbusters.inference``). Help texts and "choose from" lists are generated from it.
- :class:`Spec` and :func:`parse_spec` -- the one spec syntax, ``name:key=value,...``, where
  a bare first value sets the kind's positional option (``particle:300``, ``clockwise:0.9``,
  ``sonar:3``); values are numbers when they read as numbers.
- :func:`format_spec` -- the inverse for numeric parameters (short but exact).

An entry may have aliases (``color`` for ``colour``).
"""

from __future__ import annotations

import functools
import importlib
import inspect
from dataclasses import dataclass, field
from typing import Any

from ghostbusters.errors import GhostbustersError


@dataclass(frozen=True)
class Spec:
    """A parsed ``name:key=value,...`` spec.

    Attributes
    ----------
    text : the spec as written.
    name : the part before the first ``:``.
    options : the options, numbers where they read as numbers.
    positional : a value written without a key (``particle:300``), not yet given a key.
    """

    text: str
    name: str
    options: dict[str, Any] = field(default_factory=dict)
    positional: Any = None

    def bind(self, key: str | None, kind: str) -> dict[str, Any]:
        """The options with the positional value under ``key`` (the kind's positional option)."""
        options = dict(self.options)
        if self.positional is not None:
            if key is None:
                raise GhostbustersError(
                    f"{kind} {self.text!r}: {self.positional!r} needs a name, as key=value")
            if key in options:
                raise GhostbustersError(f"{kind} {self.text!r}: {key} is given twice")
            options = {key: self.positional, **options}
        return options


def _value(text: str) -> Any:
    text = text.strip()
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            continue
    return text


def parse_spec(text: str, kind: str, rest: str | None = None) -> Spec:
    """Split ``name:key=value,...``; ``rest`` overrides the option text (for ``path:Class:opts``)."""
    name, _, tail = text.partition(":")
    options: dict[str, Any] = {}
    positional = None
    for k, item in enumerate(filter(None, (tail if rest is None else rest).split(","))):
        key, eq, value = item.partition("=")
        if not eq:
            if k or positional is not None:
                raise GhostbustersError(f"{kind} option {item!r}: write it as key=value")
            positional = _value(key)
            continue
        options[key.strip()] = _value(value)
    return Spec(text=text, name=name.strip(), options=options, positional=positional)


def format_spec(name: str, params: dict[str, float]) -> str:
    """``name:key=value,...``, each value short but exact (:func:`parse_spec` reads it back)."""

    def exact(v: float) -> str:
        short = f"{v:g}"
        return short if float(short) == v else repr(float(v))

    return name + (":" + ",".join(f"{k}={exact(v)}" for k, v in params.items()) if params else "")


class Registry:
    """Names of one kind of plug-in (see the module docstring).

    Parameters
    ----------
    kind : what the entries are, for messages (``"ghost model"``).
    group : the entry-point group other packages register under, or ``None``.
    """

    def __init__(self, kind: str, group: str | None = None) -> None:
        self.kind = kind
        self.group = group
        self._targets: dict[str, Any] = {}
        self._aliases: dict[str, str] = {}
        self._plugins: dict[str, Any] | None = None

    def register(self, name: str, target: Any, aliases: tuple[str, ...] = ()) -> None:
        """Add ``name``: an object, or ``"module:attr"`` to import when first asked for."""
        self._targets[name] = target
        for alias in aliases:
            self._aliases[alias] = name

    def add(self, obj: Any = None, *, aliases: tuple[str, ...] = ()) -> Any:
        """Register a class by its ``name`` attribute (usable as a decorator)."""

        def wrap(o: Any) -> Any:
            self.register(o.name, o, aliases)
            return o

        return wrap(obj) if obj is not None else wrap

    def _entry_points(self) -> dict[str, Any]:
        if self._plugins is None:
            if not self.group:
                self._plugins = {}
                return self._plugins
            # Imported here: reading the installed packages' metadata costs time at start-up.
            from importlib.metadata import entry_points

            self._plugins = {ep.name: ep for ep in entry_points(group=self.group)}
        return self._plugins

    def canonical(self, name: str) -> str:
        return self._aliases.get(name, name)

    def names(self, plugins: bool = True) -> list[str]:
        """The registered names (the package's first, then plug-ins not shadowing them)."""
        out = list(self._targets)
        if plugins:
            out += sorted(n for n in self._entry_points() if n not in self._targets)
        return out

    def builtin(self, name: str) -> bool:
        """True for a name the package itself registered."""
        return self.canonical(name) in self._targets

    def __contains__(self, name: str) -> bool:
        name = self.canonical(name)
        return name in self._targets or name in self._entry_points()

    def get(self, name: str) -> Any:
        """The object registered as ``name`` (imported on first use), or a one-line error."""
        key = self.canonical(name)
        if key in self._targets:
            target = self._targets[key]
            if isinstance(target, str):
                target = self._targets[key] = _import(target, self.kind)
            return target
        plugins = self._entry_points()
        if key in plugins:
            try:
                return plugins[key].load()
            except (Exception, SystemExit) as exc:
                raise GhostbustersError(f"{self.kind} {name!r}: its entry point failed to load: "
                                        f"{type(exc).__name__}: {exc}") from None
        raise self.unknown(name)

    def unknown(self, name: str) -> GhostbustersError:
        return GhostbustersError(f"unknown {self.kind} {name!r}; choose from {self.choices()}")

    def choices(self) -> str:
        """The names as a comma-separated list (for messages and help)."""
        return ", ".join(self.names())


def _import(target: str, kind: str) -> Any:
    module_name, _, attr = target.partition(":")
    try:
        return getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as exc:
        raise GhostbustersError(f"{kind} {target!r} cannot be loaded: {exc}") from None


def build(registry: Registry, spec: str | Spec, base: type | None = None,
          positional: str | None = None) -> Any:
    """Make the object a spec names: ``registry.get(name)(**options)``, with one-line errors.

    ``base`` is the class every entry must subclass (a plug-in's entry point may name anything);
    ``positional`` the option a bare value sets, by default the class's ``positional``.
    """
    parsed = spec if isinstance(spec, Spec) else parse_spec(spec, registry.kind)
    cls = registry.get(parsed.name)
    if base is not None and not (isinstance(cls, type) and issubclass(cls, base)):
        raise GhostbustersError(f"{registry.kind} {parsed.text!r}: {cls!r} is not a "
                                f"{base.__name__} class")
    takes = _keywords(cls)
    key = positional or getattr(cls, "positional", None)
    if parsed.positional is not None and key is None:
        offer = f"it takes {', '.join(takes)}" if takes else "it takes no parameters"
        raise GhostbustersError(f"{registry.kind} {parsed.name!r} takes no bare value "
                                f"({parsed.positional!r}): {offer}")
    options = parsed.bind(key, registry.kind)
    unknown = [k for k in options if takes is not None and k not in takes]
    if unknown:
        offer = f"it takes {', '.join(takes)}" if takes else "it takes no parameters"
        raise GhostbustersError(f"{registry.kind} {parsed.name!r} has no parameter "
                                f"{', '.join(unknown)}: {offer}")
    try:
        return cls(**options)
    except GhostbustersError:
        raise
    except TypeError as exc:
        raise GhostbustersError(
            f"{registry.kind} {parsed.name!r}: bad options {', '.join(options) or '(none)'} "
            f"({exc})") from None


@functools.lru_cache(maxsize=256)
def _keywords(cls: Any) -> tuple[str, ...] | None:
    """The keyword parameters ``cls(...)`` takes, or ``None`` if it takes any (or cannot say).

    Cached per class: agents and modules are built once per game."""
    try:
        params = inspect.signature(cls).parameters.values()
    except (TypeError, ValueError):
        return None
    if any(p.kind is p.VAR_KEYWORD for p in params):
        return None
    return tuple(p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY))
