"""Plug-ins: one registry of frozen entries per kind, and the one loader of every plug-in.

The map of this module
----------------------
- :class:`Entry` -- one registered plug-in, frozen: its ``name``, its ``target`` (the object,
  or ``"module:attr"`` imported when first asked for), ``aliases`` (a tuple), ``help`` and its
  capabilities: ``memory`` (the kind of state :func:`ghostbusters.budget.inference_bytes`
  sizes, for inference modules), ``sees_truth`` (agents shown the true ghosts), ``launch`` and
  ``snapshot`` (views: what ``ghostbusters play`` / ``snapshot`` run with the parsed
  arguments, objects or ``"module:attr"``) and ``arguments`` (views: the options they add).
- :class:`Registry` -- the entries of one kind (ghost models, sensors, agents, inference,
  particle proposals, resampling schemes, views), registered **by keyword** (``register(name, target,
  aliases=(...), help=...)``) where the plug-in is defined, or by another package through an
  entry-point group (``ghostbusters.ghosts``, ``.sensors``, ``.agents``, ``.inference``,
  ``.views``). The command line's choices, help, memory budget and dispatch read it; the tests
  iterate it.
- :meth:`Registry.resolve` and :class:`Plugin` -- the one loader: a registered name with its
  options (``particle:300``), ``package.module:Class[:options]`` or
  ``path/to/file.py:Class[:options]``, checked once (its base class, its options), and made
  with :meth:`Plugin.make`; :func:`build` is both at once. A class loaded by path or entry
  point keeps the capabilities its own file registered (``REGISTRY.add(cls, memory=...)``).
- :func:`load` -- ``"module:attr"`` or ``"path/to/file.py:attr"`` to the object, with one-line
  errors whose cause is kept (``--debug`` shows it); a file runs once per version (its
  resolved path, modification time and size), however often its specs are resolved.
- :class:`Spec` and :func:`parse_spec` -- the one spec syntax, ``name:key=value,...``, where
  a bare first value sets the kind's positional option (``particle:300``, ``clockwise:0.9``,
  ``sonar:3``); values are numbers when they read as numbers.
- :func:`format_spec` -- the inverse for numeric parameters (short but exact).
- :func:`parameters_of`, :func:`table_key` -- a dataclass plug-in's parameters are its fields,
  and the keys of the tables derived from it are made of them (ghost models, sensors).
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import importlib.util
import inspect
import sys
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ghostbusters.errors import GhostbustersError
from ghostbusters.files import os_error_message, path_kind
from ghostbusters.values import elide, spec_value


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
                raise GhostbustersError(f"{kind} {elide(self.text)!r}: "
                                        f"{elide(self.positional)!r} needs a name, as key=value")
            if key in options:
                raise GhostbustersError(f"{kind} {elide(self.text)!r}: {key} is given twice")
            options = {key: self.positional, **options}
        return options


def parse_spec(text: str, kind: str, rest: str | None = None) -> Spec:
    """Split ``name:key=value,...``; ``rest`` overrides the option text (for ``path:Class:opts``).

    Each value is read by :func:`ghostbusters.values.spec_value` (``nan``, ``inf`` and numbers
    no program reads are refused); a key given twice is refused."""
    name, _, tail = text.partition(":")
    options: dict[str, Any] = {}
    positional = None
    where = f"{kind} {elide(text)!r}"
    for k, item in enumerate(filter(None, (tail if rest is None else rest).split(","))):
        key, eq, value = item.partition("=")
        if not eq:
            if k or positional is not None:
                raise GhostbustersError(f"{kind} option {elide(item)!r}: write it as key=value")
            positional = spec_value(key, where)
            continue
        key = key.strip()
        if key in options:
            raise GhostbustersError(f"{where}: {elide(key)} is given twice")
        options[key] = spec_value(value, f"{where}: {elide(key)}")
    return Spec(text=text, name=name.strip(), options=options, positional=positional)


def format_spec(name: str, params: dict[str, Any]) -> str:
    """``name:key=value,...``, each number short but exact (:func:`parse_spec` reads it back)."""

    def exact(v: Any) -> str:
        if isinstance(v, bool) or not isinstance(v, int | float):
            return str(v)
        short = f"{v:g}"
        return short if float(short) == v else repr(float(v))

    return name + (":" + ",".join(f"{k}={exact(v)}" for k, v in params.items()) if params else "")


def parameters_of(obj: Any, kind: str) -> dict[str, Any]:
    """The parameters of a plug-in that is a dataclass (a ghost model, a sensor): its fields
    taken by its constructor, in order. Public attributes that are not fields are refused:
    its spec, records and cached tables would not know them (two instances differing only
    there would share one table)."""
    names = [f.name for f in dataclasses.fields(obj) if f.init] if dataclasses.is_dataclass(obj) \
        else []
    stray = [k for k in vars(obj) if not k.startswith("_") and k not in names]
    if stray:
        raise GhostbustersError(
            f"{kind} {getattr(obj, 'name', type(obj).__name__)}: {', '.join(stray)} must be "
            f"fields (declare `{stray[0]}: float = ...` in a @dataclass(frozen=True) class), "
            "or its spec, records and cached tables would not know them")
    return {k: getattr(obj, k) for k in names}


def table_key(obj: Any, what: str) -> tuple[Any, ...]:
    """The key of a table derived from ``obj`` in a board's tables: ``what``, its class and
    its parameters (``obj.params()``)."""
    cls = type(obj)
    return (what, cls.__module__, cls.__qualname__, obj.name, tuple(obj.params().items()))


@dataclass(frozen=True)
class Entry:
    """One registered plug-in (see the module docstring).

    Attributes
    ----------
    name : the name the command line and specs use.
    target : the object, ``"module:attr"`` (imported when first asked for), or an installed
        package's entry point.
    aliases : other names for it, a tuple (``("color",)``).
    help : one line on what it is (the command line shows it).
    memory : inference modules: the kind of state :func:`ghostbusters.budget.inference_bytes`
        sizes (``exact``, ``particle``, ``joint``, ``exact-joint``); ``None``: the exact
        filter's size, a floor.
    sees_truth : agents: shown the true ghost cells (an evaluation bound, never graded).
    launch, snapshot : views: ``f(args, view) -> exit code`` run by ``ghostbusters play``,
        and ``f(args, out, view) -> exit code`` by ``ghostbusters snapshot``, with the parsed
        arguments and the view class when a plug-in's (``None`` for the package's own);
        objects or ``"module:attr"``; ``None``: the view has none.
    arguments : views: ``f(parser, command)`` adds the view's own options to the parser of
        ``command`` (``"play"`` or ``"snapshot"``); ``play`` and ``snapshot`` build their
        parsers from every view's; an object or ``"module:attr"``.
    """

    name: str
    target: Any
    aliases: tuple[str, ...] = ()
    help: str = ""
    memory: str | None = None
    sees_truth: bool = False
    launch: Any = None
    snapshot: Any = None
    arguments: Any = None

    def __post_init__(self) -> None:
        # A string here once made every character of a description an alias (`--agent e`).
        if isinstance(self.aliases, str) or not all(isinstance(a, str) and a for a in self.aliases):
            raise TypeError(f"{self.name}: aliases must be a tuple of names, not "
                            f"{self.aliases!r}")
        object.__setattr__(self, "aliases", tuple(self.aliases))

    @classmethod
    def of(cls, obj: Any, name: str | None = None, **capabilities: Any) -> Entry:
        """An entry for ``obj`` from what it says of itself: ``name``, the first line of its
        docstring as help, ``sees_truth``."""
        doc = inspect.getdoc(obj) if callable(obj) else None
        capabilities.setdefault("help", (doc or "").strip().split("\n")[0].replace("``", ""))
        capabilities.setdefault("sees_truth", bool(getattr(obj, "sees_truth", False)))
        return cls(name or _name_of(obj), obj, **capabilities)

    def resolve(self, capability: str, kind: str) -> Any:
        """A capability that may be ``"module:attr"``, imported (``None`` if not given)."""
        value = getattr(self, capability)
        return load(value, kind) if isinstance(value, str) else value


def _name_of(obj: Any) -> str:
    name = getattr(obj, "name", None)
    return name if isinstance(name, str) and name else getattr(obj, "__name__", repr(obj))


def _same_target(a: Any, b: Any) -> bool:
    """``b`` is what ``a`` names (a module defining a plug-in registered lazily by path)."""
    if a is b:
        return True
    if isinstance(a, str) and not isinstance(b, str):
        return a == f"{getattr(b, '__module__', '')}:{getattr(b, '__qualname__', '')}"
    return False


def in_package(obj: Any) -> bool:
    """True for an object the package itself defines (it runs without the run-time guard)."""
    return str(getattr(obj, "__module__", "")).partition(".")[0] == "ghostbusters"


class Registry:
    """The entries of one kind of plug-in (see the module docstring).

    Parameters
    ----------
    kind : what the entries are, for messages (``"ghost model"``).
    group : the entry-point group other packages register under, or ``None``.
    base : the class every entry's object must subclass (``None``: anything).
    """

    def __init__(self, kind: str, group: str | None = None,
                 base: type | tuple[type, ...] | None = None) -> None:
        self.kind = kind
        self.group = group
        self.base = base
        self._entries: dict[str, Entry] = {}
        self._aliases: dict[str, str] = {}
        self._loaded: dict[str, Any] = {}
        self._plugins: dict[str, Any] | None = None

    def register(self, name: str, target: Any, *, aliases: tuple[str, ...] = (), help: str = "",
                 **capabilities: Any) -> Entry:
        """Add ``name``: an object, or ``"module:attr"`` to import when first asked for.

        Everything after the target is a keyword (see :class:`Entry`). Registering a name
        again replaces it, unless the new target is the object the old one names (the module
        that defines a plug-in, imported after its registration by path): that keeps the
        entry.
        """
        old = self._entries.get(name)
        if old is not None and _same_target(old.target, target):
            self._loaded[name] = target
            return old
        return self._put(Entry(name, target, aliases=aliases, help=help, **capabilities))

    def add(self, obj: Any = None, **capabilities: Any) -> Any:
        """Register an object under its ``name`` attribute (usable as a decorator, with or
        without keywords: ``@REGISTRY.add`` or ``@REGISTRY.add(memory="particle")``); help
        and ``sees_truth`` default to what the object says (:meth:`Entry.of`)."""

        def wrap(o: Any) -> Any:
            entry = Entry.of(o, **capabilities)
            old = self._entries.get(entry.name)
            if old is not None and _same_target(old.target, o):
                self._loaded[entry.name] = o
            else:
                self._put(entry)
            return o

        return wrap(obj) if obj is not None else wrap

    def _put(self, entry: Entry) -> Entry:
        for alias in entry.aliases:
            owner = self._aliases.get(alias, alias if alias in self._entries else entry.name)
            if owner != entry.name:
                raise ValueError(f"{self.kind} alias {alias!r} of {entry.name!r} is taken by "
                                 f"{owner!r}")
        self.unregister(entry.name)
        self._entries[entry.name] = entry
        if not isinstance(entry.target, str):
            self._loaded[entry.name] = entry.target
        self._aliases.update(dict.fromkeys(entry.aliases, entry.name))
        return entry

    def unregister(self, name: str) -> None:
        """Forget ``name`` and its aliases (a test's throwaway plug-in)."""
        self._entries.pop(name, None)
        self._loaded.pop(name, None)
        self._aliases = {a: n for a, n in self._aliases.items() if n != name}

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
        out = list(self._entries)
        if plugins:
            out += sorted(n for n in self._entry_points() if n not in self._entries)
        return out

    def entries(self) -> list[Entry]:
        """Every entry registered in this process (the package's, and any a module added)."""
        return list(self._entries.values())

    def builtin(self, name: str) -> bool:
        """True for a name the package itself registered, for an object it defines."""
        key = self.canonical(name)
        entry = self._entries.get(key)
        if entry is None:
            return False
        return isinstance(entry.target, str) or in_package(entry.target)

    def __contains__(self, name: object) -> bool:
        if not isinstance(name, str):
            return False
        name = self.canonical(name)
        return name in self._entries or name in self._entry_points()

    def lookup(self, name: str) -> tuple[Entry, Any]:
        """The entry registered as ``name`` and its object (imported on first use), or a
        one-line error."""
        key = self.canonical(name)
        entry = self._entries.get(key)
        if entry is not None:
            if key not in self._loaded:
                self._loaded[key] = load(entry.target, self.kind)
            return entry, self._loaded[key]
        plugins = self._entry_points()
        if key in plugins:
            try:
                obj = plugins[key].load()
            except (Exception, SystemExit) as exc:
                raise GhostbustersError(f"{self.kind} {elide(name)!r}: its entry point failed to load: "
                                        f"{type(exc).__name__}: {exc}") from exc
            return self.entry_for(obj, key), obj
        raise self.unknown(name)

    def get(self, name: str) -> Any:
        """The object registered as ``name`` (imported on first use), or a one-line error."""
        return self.lookup(name)[1]

    def entry(self, name: str) -> Entry:
        """The entry registered as ``name``, or a one-line error."""
        return self.lookup(name)[0]

    def entry_for(self, obj: Any, name: str | None = None) -> Entry:
        """The entry registered for ``obj`` (by the module that defines it, or by path), renamed
        ``name`` if given; else one made from what ``obj`` says of itself."""
        for key, entry in self._entries.items():
            if self._loaded.get(key) is obj or _same_target(entry.target, obj):
                return entry if name in (None, key) else replace(entry, name=name, aliases=())
        return Entry.of(obj, name)

    def unknown(self, name: str) -> GhostbustersError:
        return GhostbustersError(f"unknown {self.kind} {elide(name)!r}; choose from {self.choices()}")

    def choices(self) -> str:
        """The names as a comma-separated list (for messages and help)."""
        return ", ".join(self.names())

    def resolve(self, spec: str | Plugin, positional: str | None = None) -> Plugin:
        """``spec`` resolved once (see :class:`Plugin`): a registered name with options, or
        ``package.module:Class[:options]`` or ``path/to/file.py:Class[:options]``."""
        if isinstance(spec, Plugin):
            return spec
        if not isinstance(spec, str):
            raise GhostbustersError(f"{self.kind} {elide(spec)!r}: give a name or module:Class")
        head, sep, rest = spec.partition(":")
        head = head.strip()
        if head in self:
            entry, obj = self.lookup(head)
            parsed = parse_spec(spec, self.kind)
            builtin = self.builtin(head)
        elif sep and _is_path(head):
            attr, _, option_text = rest.partition(":")
            obj = load(f"{head}:{attr}", self.kind)
            entry = self.entry_for(obj)
            parsed = replace(parse_spec(spec, self.kind, rest=option_text), name=spec)
            builtin = False
        elif head.endswith(".py"):
            raise GhostbustersError(f"{self.kind} {elide(spec)!r}: name the class, as {head}:ClassName")
        else:
            raise GhostbustersError(f"unknown {self.kind} {elide(spec)!r}; choose from {self.choices()}, "
                                    "or name a class as package.module:Class or "
                                    "path/to/file.py:Class")
        if self.base is not None and not (inspect.isclass(obj) and issubclass(obj, self.base)):
            raise GhostbustersError(f"{self.kind} {elide(spec)!r}: {obj!r} is not "
                                    f"{_article(self.base)} class")
        key = positional or getattr(obj, "positional", None)
        takes = _keywords(obj)
        offer = f"it takes {', '.join(takes)}" if takes else "it takes no parameters"
        if parsed.positional is not None and key is None:
            raise GhostbustersError(f"{self.kind} {parsed.name!r} takes no bare value "
                                    f"({parsed.positional!r}): {offer}")
        options = parsed.bind(key, self.kind)
        unknown = [k for k in options if takes is not None and k not in takes]
        if unknown:
            raise GhostbustersError(f"{self.kind} {parsed.name!r} has no parameter "
                                    f"{', '.join(unknown)}: {offer}")
        return Plugin(spec, self.kind, entry, obj, options, builtin)


def _article(base: type | tuple[type, ...]) -> str:
    names = [b.__name__ for b in (base if isinstance(base, tuple) else (base,))]
    return " or ".join(f"{'an' if n[0] in 'AEIOU' else 'a'} {n}" for n in names)


def _is_path(head: str) -> bool:
    return head.endswith(".py") or "." in head or "/" in head


@dataclass(frozen=True)
class Plugin:
    """A spec resolved once by :meth:`Registry.resolve`.

    Attributes
    ----------
    text : the spec as written.
    kind : the registry's kind, for messages.
    entry : its :class:`Entry` (the capabilities).
    obj : the class (or function) it names.
    options : the options written in the spec, checked against what ``obj`` takes.
    builtin : True when named by the package's own registration (no run-time guard needed).
    """

    text: str
    kind: str
    entry: Entry
    obj: Any
    options: dict[str, Any] = field(default_factory=dict)
    builtin: bool = False

    @property
    def name(self) -> str:
        return _name_of(self.obj)

    def accepts(self, option: str) -> bool:
        takes = _keywords(self.obj)
        return takes is None or option in takes

    def make(self, **defaults: Any) -> Any:
        """``obj(**options)``: ``defaults`` (e.g. from command-line flags) where ``obj`` takes
        them and they are not ``None``, the spec's own options winning; one-line errors."""
        kwargs = {k: v for k, v in defaults.items() if v is not None and self.accepts(k)}
        kwargs.update(self.options)
        try:
            _signature(self.obj).bind(**kwargs)
        except TypeError as exc:
            raise GhostbustersError(
                f"{self.kind} {elide(self.text)!r}: bad options {', '.join(kwargs) or '(none)'} "
                f"({exc})") from exc
        except ValueError:  # no signature to check against: the call will say
            pass
        try:
            return self.obj(**kwargs)
        except GhostbustersError as exc:
            if exc.exit_code == GhostbustersError.exit_code:
                raise
            raise GhostbustersError(str(exc)) from exc  # the exit code is not a plug-in's to choose
        except (Exception, SystemExit) as exc:  # a plug-in's constructor: report, never a traceback
            raise GhostbustersError(f"{self.kind} {elide(self.text)!r}: creating {self.name} raised "
                                    f"{type(exc).__name__}: {exc}") from exc


def build(registry: Registry, spec: str, positional: str | None = None) -> Any:
    """Make the object a spec names: :meth:`Registry.resolve` then :meth:`Plugin.make`."""
    return registry.resolve(spec, positional).make()


def load(target: Any, kind: str) -> Any:
    """The object ``target`` names: ``"package.module:attr"``, ``"path/to/file.py:attr"`` (the
    file run as a new module), an entry point, or the object itself. A failure is one line
    (:class:`GhostbustersError`) whose ``__cause__`` is the error, for ``--debug``."""
    if not isinstance(target, str):
        return target
    module_name, _, attr = target.partition(":")
    if not attr:
        raise GhostbustersError(f"{kind} {elide(target)!r}: name the class, as {module_name}:ClassName")
    if module_name.endswith(".py"):
        module = _run_file(Path(module_name), target, kind)
    else:
        try:
            module = importlib.import_module(module_name)
        except (Exception, SystemExit) as exc:
            raise GhostbustersError(f"{kind} {elide(target)!r}: cannot import {module_name}: "
                                    f"{type(exc).__name__}: {exc}") from exc
    try:
        return getattr(module, attr)
    except AttributeError as exc:
        raise GhostbustersError(f"{kind} {elide(target)!r}: {module_name} has no {attr}") from exc


#: The modules run from files, by (resolved path, mtime, size): a file runs once, again only
#: when it changed (a spec resolved every game must not re-run it, nor make a new class).
_FILE_MODULES: dict[tuple[Path, int, int], Any] = {}


def _run_file(path: Path, target: str, kind: str) -> Any:
    """``path`` run as a new module, once per version of the file (a file edited between
    loads is read again)."""
    if path_kind(path, f"{kind} {elide(target)!r}:") != "file":  # a FIFO would block the import
        raise GhostbustersError(f"{kind} {elide(target)!r}: no file {elide(path)}")
    resolved = path.resolve()
    try:
        st = resolved.stat()
    except OSError as exc:
        raise GhostbustersError(f"{kind} {elide(target)!r}: cannot read {elide(path)}: "
                                f"{os_error_message(exc)}") from exc
    version = (resolved, st.st_mtime_ns, st.st_size)
    if version in _FILE_MODULES:
        return _FILE_MODULES[version]
    unique = f"ghostbusters_user_{abs(hash(resolved))}"
    spec = importlib.util.spec_from_file_location(unique, path)
    if spec is None or spec.loader is None:
        raise GhostbustersError(f"{kind} {elide(target)!r}: cannot load {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[unique] = module
    try:
        spec.loader.exec_module(module)
    except (Exception, SystemExit) as exc:  # the user's code: report, never a traceback
        sys.modules.pop(unique, None)
        raise GhostbustersError(
            f"{kind} {elide(target)!r}: loading {path} raised {type(exc).__name__}: {exc}") from exc
    _FILE_MODULES[version] = module
    return module


@functools.lru_cache(maxsize=256)
def _signature(obj: Callable[..., Any]) -> inspect.Signature:
    return inspect.signature(obj)


@functools.lru_cache(maxsize=256)
def _keywords(obj: Callable[..., Any]) -> tuple[str, ...] | None:
    """The keyword parameters ``obj(...)`` takes, or ``None`` if it takes any (or cannot say).

    Cached per class: agents and modules are built once per game."""
    try:
        params = _signature(obj).parameters.values()
    except (TypeError, ValueError):
        return None
    if any(p.kind is p.VAR_KEYWORD for p in params):
        return None
    return tuple(p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY))
