"""A sweep file: a TOML grid of game settings, read, checked and expanded into cells.

The map of this module
----------------------
- :func:`load_sweep` -- read a sweep file (through :func:`ghostbusters.files.read_toml`) and
  check every key and value before anything runs: an unknown key, a wrong type, an empty or
  repeated axis value, a map, model, sensor, module or agent that does not load is one line
  naming ``file:line`` (:class:`~ghostbusters.errors.GhostbustersError`, exit 2).
- :class:`Sweep` -- the checked grid: its canonical spec (:attr:`Sweep.spec`, every default
  filled in) and that spec's hash (:attr:`Sweep.key`); :meth:`Sweep.cells` its cells.
- :class:`Cell` -- one combination of axis values and one block of seeds: ``spec`` (a plain
  dict) and ``key``, the SHA-256 of the spec's canonical JSON (:func:`spec_key`).
- :func:`map_digest` -- the SHA-256 of a map's text: a cell's spec holds its map's digest and
  the package's version, so an edited ``.lay`` file or another release is another cell (a
  worker that loads a different map or runs another version refuses the cell).

A sweep file::

    games = 20                         # games per cell
    seeds = { start = 0, count = 3 }   # blocks of seeds per combination of the axes

    [axes]                             # each a value or a list of values
    layout = ["smallHunt", "bigHunt"]
    inference = ["exact", { module = "particle", particles = [10, 100, 1000] }]
    agent = "greedy"
    ghosts = "clockwise"
    sensor = "sonar"
    num_ghosts = [1, 2]
    max_moves = 300

``mode = "bust"`` (the default: ``"hunt"``) makes the cells ``compare --bust``'s games: their
axes are :data:`BUST_AXES` (``probe``, ``bust_at`` and ``max_actions`` in place of ``agent``
and ``max_moves``); an axis that a mode of the file does not have is refused where it is
written. A sweep of hunts alone has the spec, the cells and the keys it had before bust mode.

Why a cell's results depend on its spec alone: the spec holds every setting of its games, the
digest of its map's text, the package's version and its seeds (block ``r`` of ``seeds``
plays ``start + r * games`` to ``start + (r + 1) * games - 1``), and each game draws from its
seed alone; no order, executor or worker count enters it. The same block of seeds in every
combination makes the cells paired, as ``compare`` is: the same ghosts' starts and moves for
each module and agent on a map.
"""

from __future__ import annotations

import hashlib
import inspect
import itertools
import json
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ghostbusters import __version__
from ghostbusters.board import load_layout
from ghostbusters.errors import GhostbustersError
from ghostbusters.experiments.bust_compare import MAX_ACTIONS
from ghostbusters.files import read_toml
from ghostbusters.game.agents import make_agent
from ghostbusters.game.bust_advisor import BustAdvisor
from ghostbusters.inference.spec import ModuleSpec
from ghostbusters.models.ghosts import make_ghost_model
from ghostbusters.models.sensors import make_sensor
from ghostbusters.values import elide, elide_path
from ghostbusters.world import World

#: The axes of a hunt cell, in the order the grid nests them (the last varies fastest).
AXES = ("layout", "ghosts", "sensor", "num_ghosts", "max_moves", "agent", "inference")
#: The modes a cell plays: ``run``'s hunts, or ``compare --bust``'s bust games.
MODES = ("hunt", "bust")
#: The axes of a bust cell (``compare --bust``'s settings: its probe rule, ``--bust-at`` and
#: the most actions a game takes), in grid order: the probe rules side by side last.
BUST_AXES = ("layout", "ghosts", "sensor", "num_ghosts", "max_actions", "inference", "bust_at",
             "probe")
#: Each mode's axes.
MODE_AXES = {"hunt": AXES, "bust": BUST_AXES}
#: Every axis a sweep file may give.
ALL_AXES = ("mode", *AXES, *(a for a in BUST_AXES if a not in AXES))
#: Axes a sweep file must give; the others default as ``ghostbusters run`` does.
REQUIRED_AXES = ("layout", "inference")
#: ... in a sweep of bust cells alone (its beliefs default to exact, as ``compare --bust``'s).
BUST_REQUIRED_AXES = ("layout",)
#: A bust cell's sensor unless the file says: the colour sensor ``compare --bust`` reads.
BUST_SENSOR = "colour"
#: The agent ``run`` plays by default.
DEFAULT_AGENT = "greedy"
#: The most games of one cell (as ``run --games``).
MAX_GAMES = 10**7
#: The largest seed (numpy's int64).
MAX_SEED = 2**63 - 1
TOP_KEYS = ("games", "seeds", "axes")
SEED_KEYS = ("start", "count")
#: The keys of an inference table: ``{ module = "particle", particles = [10, 100] }``.
MODULE_KEYS = ("module", "particles", "options")


def map_digest(text: str) -> str:
    """The SHA-256 (hex) of a map's text (its UTF-8 bytes)."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def spec_key(spec: dict[str, Any]) -> str:
    """The SHA-256 (hex) of ``spec``'s canonical JSON: sorted keys, no spaces, ASCII."""
    text = json.dumps(spec, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


@dataclass(frozen=True)
class Cell:
    """One cell: ``spec`` (the axis values, ``first_seed`` and ``games``: its seeds, ``map``:
    :func:`map_digest` of its layout, ``version``: the package's) and ``key``, :func:`spec_key`
    of it."""

    spec: dict[str, Any]
    key: str

    @property
    def seeds(self) -> range:
        return range(self.spec["first_seed"], self.spec["first_seed"] + self.spec["games"])

    @property
    def mode(self) -> str:
        return str(self.spec.get("mode", "hunt"))

    @property
    def axes(self) -> tuple[str, ...]:
        """The axes of this cell's mode (:data:`MODE_AXES`)."""
        return MODE_AXES[self.mode]


@dataclass(frozen=True)
class Sweep:
    """A checked sweep file: ``spec`` its canonical form, ``key`` :func:`spec_key` of it."""

    spec: dict[str, Any]
    source: str

    @property
    def key(self) -> str:
        return spec_key(self.spec)

    @property
    def games(self) -> int:
        return int(self.spec["games"])

    def grids(self) -> dict[str, dict[str, list[Any]]]:
        """Each mode's axes and their values (a sweep of hunts alone: ``spec["axes"]``)."""
        grids: dict[str, dict[str, list[Any]]] = self.spec.get("grids", {"hunt": self.spec["axes"]})
        return grids

    @property
    def modes(self) -> list[str]:
        return list(self.grids())

    def varying(self) -> list[str]:
        """The axes with more than one value (what tells the cells apart), in grid order
        (``mode`` first when the sweep plays both)."""
        grids = self.grids()
        out = ["mode"] if len(grids) > 1 else []
        return out + [a for a in ALL_AXES if a != "mode" and any(len(g.get(a, ())) > 1
                                                                  for g in grids.values())]

    def cells(self) -> list[Cell]:
        """Every cell, in grid order: per mode, its axes nested as :data:`MODE_AXES` says, the
        seed blocks last. A hunt cell's spec has no ``mode`` (it is a sweep's cell as before
        bust mode, under the same key); a bust cell's has ``mode = "bust"``."""
        games, maps = self.games, self.spec["maps"]
        start, count = self.spec["seeds"]["start"], self.spec["seeds"]["count"]
        out = []
        for mode, axes in self.grids().items():
            names = MODE_AXES[mode]
            for values in itertools.product(*(axes[a] for a in names), range(count)):
                spec: dict[str, Any] = {} if mode == "hunt" else {"mode": mode}
                spec.update(zip(names, values[:-1]))
                spec.update(first_seed=start + values[-1] * games, games=games,
                            map=maps[spec["layout"]], version=self.spec["version"])
                out.append(Cell(spec, spec_key(spec)))
        return out


def _advisor_defaults() -> dict[str, Any]:
    """The advisor's defaults (its probe rule and threshold), as :class:`BustAdvisor` states them."""
    params = inspect.signature(BustAdvisor).parameters
    return {"probe": params["probe"].default, "bust_at": float(params["bust_at"].default)}


def _world_defaults() -> dict[str, Any]:
    """The world's defaults, as :meth:`World.from_spec` (what ``run`` uses) states them."""
    params = inspect.signature(World.from_spec).parameters
    return {name: params[name].default for name in ("ghosts", "sensor", "num_ghosts", "max_moves")}


class _Where:
    """Where a key is written in the file: ``file:line`` of its first ``key =`` line."""

    def __init__(self, path: Path, text: str) -> None:
        self.path, self.lines = path, text.splitlines()

    def __call__(self, key: str | None) -> str:
        line = 1
        if key is not None:
            pattern = re.compile(rf"^\s*(\[\s*)?{re.escape(key)}\s*(=|\])")
            line = next((i + 1 for i, text in enumerate(self.lines) if pattern.match(text)), 1)
        return f"{elide_path(self.path)}:{line}"

    def error(self, key: str | None, message: str) -> GhostbustersError:
        return GhostbustersError(f"{self(key)}: {message}")


def _whole(value: Any, low: int, high: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and low <= value <= high


def _check(where: _Where, key: str, value: Any, load: Callable[[Any], object]) -> None:
    try:
        load(value)
    except GhostbustersError as exc:
        raise where.error(key, f"{key} {elide(value)!r}: {exc}") from None


def _inference_values(where: _Where, raw: Any) -> list[str]:
    """The module specs of the ``inference`` axis: strings, and tables expanded to one spec
    per particle count (``particle:10``, ``particle:100``, with ``options`` after them)."""
    out: list[str] = []
    for item in raw:
        if isinstance(item, str):
            out.append(item)
            continue
        if not isinstance(item, dict):
            raise where.error("inference", "an inference value is a module spec (a string) or "
                              "a table { module = \"particle\", particles = [10, 100] }")
        unknown = sorted(set(item) - set(MODULE_KEYS))
        if unknown:
            raise where.error("inference", f"unknown key {unknown[0]!r} in an inference table "
                              f"(keys: {', '.join(MODULE_KEYS)})")
        module, counts, options = item.get("module"), item.get("particles"), item.get("options", "")
        if not isinstance(module, str) or not module or ":" in module:
            raise where.error("inference", "an inference table needs module = a module name "
                              "(such as \"particle\")")
        counts = counts if isinstance(counts, list) else [counts]
        if not counts or not all(_whole(n, 1, MAX_SEED) for n in counts):
            raise where.error("inference", f"{module}: particles must be a whole number >= 1 "
                              "or a list of them")
        if not isinstance(options, str):
            raise where.error("inference", f"{module}: options must be a string such as "
                              "\"resampling=stratified\"")
        out += [f"{module}:{n}" + (f",{options}" if options else "") for n in counts]
    return out


def _ghost_models(text: str) -> None:
    """Load each model of ``a;b;...`` (one for every ghost, or one each)."""
    parts = [s.strip() for s in text.split(";") if s.strip()]
    if not parts:
        raise GhostbustersError("no ghost model given")
    for part in parts:
        make_ghost_model(part)


def _mode(mode: str) -> None:
    if mode not in MODES:
        raise GhostbustersError(f"a mode is one of {', '.join(MODES)}")


def _colours(sensor: str) -> None:
    if not make_sensor(sensor).labels:
        raise GhostbustersError("bust mode reads colours, and this sensor has none (try "
                                f"{BUST_SENSOR!r})")


def _axis(where: _Where, name: str, raw: Any) -> list[Any]:
    values = raw if isinstance(raw, list) else [raw]
    if not values:
        raise where.error(name, f"axis {name} is empty; give a value or a list of values")
    if name == "inference":
        values = _inference_values(where, values)
    elif name in ("num_ghosts", "max_moves", "max_actions"):
        for v in values:
            if not _whole(v, 1, MAX_SEED):
                raise where.error(name, f"{name} must be a whole number >= 1 (got {elide(v)!r})")
    elif name == "bust_at":
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise where.error(name, f"bust_at must be a number in (0, 1] or a list of them "
                                  f"(got {elide(v)!r})")
        values = [float(v) for v in values]
    else:
        for v in values:
            if not isinstance(v, str) or not v.strip():
                raise where.error(name, f"{name} must be a non-empty string or a list of them "
                                  f"(got {elide(v)!r})")
    repeated = [v for k, v in enumerate(values) if v in values[:k]]
    if repeated:
        raise where.error(name, f"{name} {elide(repeated[0])!r} is given twice (two cells would "
                          "be one)")
    loaders: dict[str, Callable[[Any], object]] = {
        "layout": load_layout,
        "ghosts": _ghost_models,
        "sensor": make_sensor,
        "inference": ModuleSpec.parse,
        "agent": lambda v: make_agent(v, allow_truth=True),
        "mode": _mode,
        "probe": lambda v: BustAdvisor(v),
        "bust_at": lambda v: BustAdvisor(bust_at=v),
    }
    if name in loaders:
        for v in values:
            _check(where, name, v, loaders[name])
    return values


def load_sweep(path: str | Path) -> Sweep:
    """The checked :class:`Sweep` of the sweep file ``path`` (see the module docstring)."""
    path = Path(path)
    data, text = read_toml(path, "sweep file")
    where = _Where(path, text)
    for key in data:
        if key not in TOP_KEYS:
            raise where.error(key, f"unknown key {key!r} (keys: {', '.join(TOP_KEYS)})")
    games = data.get("games")
    if not _whole(games, 1, MAX_GAMES):
        raise where.error("games" if "games" in data else None,
                          f"games (per cell) must be a whole number from 1 to {MAX_GAMES:,}")
    seeds = data.get("seeds", {"start": 0, "count": 1})
    if not isinstance(seeds, dict):
        raise where.error("seeds", "seeds must be a table: seeds = { start = 0, count = 3 }")
    for key in seeds:
        if key not in SEED_KEYS:
            raise where.error("seeds", f"unknown key {key!r} in seeds (keys: start, count)")
    start, count = seeds.get("start", 0), seeds.get("count", 1)
    if not _whole(start, 0, MAX_SEED) or not _whole(count, 1, MAX_SEED):
        raise where.error("seeds", "seeds: start must be a whole number >= 0 and count >= 1")
    if start + count * games - 1 > MAX_SEED:
        raise where.error("seeds", f"seeds: the last seed would pass {MAX_SEED:,}")
    raw_axes = data.get("axes")
    if not isinstance(raw_axes, dict):
        raise where.error(None, "no [axes] table (it needs at least layout and inference)")
    for key in raw_axes:
        if key not in ALL_AXES:
            raise where.error(key, f"unknown axis {key!r} (axes: {', '.join(ALL_AXES)})")
    modes = _axis(where, "mode", raw_axes["mode"]) if "mode" in raw_axes else ["hunt"]
    for key in raw_axes:  # an axis a mode of the file does not have would play nothing
        for mode in modes:
            if key != "mode" and key not in MODE_AXES[mode]:
                raise where.error(key, f"axis {key!r} is not an axis of {mode} cells ("
                                  f"{mode} axes: {', '.join(MODE_AXES[mode])})")
    for key in REQUIRED_AXES if "hunt" in modes else BUST_REQUIRED_AXES:
        if key not in raw_axes:
            raise where.error("axes", f"[axes] needs {key}")
    given = {name: _axis(where, name, raw_axes[name]) for name in ALL_AXES
             if name in raw_axes and name != "mode"}
    defaults = {**_world_defaults(), **_advisor_defaults(), "agent": DEFAULT_AGENT,
                "inference": "exact", "max_actions": MAX_ACTIONS}
    grids = {}
    for mode in modes:
        mode_defaults = {**defaults, "sensor": BUST_SENSOR} if mode == "bust" else defaults
        grids[mode] = {name: given[name] if name in given else [mode_defaults[name]]
                       for name in MODE_AXES[mode]}
    if "bust" in modes:
        for sensor in grids["bust"]["sensor"]:
            _check(where, "sensor", sensor, _colours)
    layouts = list(given["layout"])
    # Loaded a second time (checked above): cheap, and the digest is of what a worker loads.
    maps = {name: map_digest(load_layout(name).text) for name in layouts}
    spec: dict[str, Any] = {"games": games, "seeds": {"start": start, "count": count}}
    if modes == ["hunt"]:  # a sweep of hunts: its spec (and key) as before bust mode
        spec["axes"] = grids["hunt"]
    else:
        spec.update(axes={"mode": modes}, grids=grids)
    spec.update(maps=maps, version=__version__)
    return Sweep(spec, elide_path(path))
