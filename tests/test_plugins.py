"""The plug-in contract: every registered entry of every kind is checked, none by a list.

The contract tests are parametrized over the registries themselves (:data:`REGISTRIES`), so
a plug-in registered anywhere before collection -- by the package, an entry point, or a test
module such as this one (``throwaway-test`` below) -- is checked without editing a list, and
:func:`test_entries_registered_after_collection_are_checked_too` sweeps whatever was
registered later. Also: entries are registered by keyword (the description once passed as
the aliases made ``--agent e`` the clairvoyant), ghost models and sensors take their
parameters from their fields, and ``--debug`` shows why a plug-in failed to load.
"""

from __future__ import annotations

import dataclasses
import runpy
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from ghostbusters import budget
from ghostbusters.board import load_layout
from ghostbusters.cli import inference_need, main
from ghostbusters.commands.plugins import registries
from ghostbusters.display.window_base import BoardWindow
from ghostbusters.errors import GhostbustersError
from ghostbusters.game.agents import make_agent
from ghostbusters.game.check import check_inference
from ghostbusters.game.loop import Hunter, play_game
from ghostbusters.inference.spec import INFERENCE, make_inference
from ghostbusters.models.ghosts import GHOST_MODELS, GhostModel, make_ghost_model
from ghostbusters.models.sensors import Sensor, make_sensor
from ghostbusters.registry import Entry, Registry
from ghostbusters.world import World

REGISTRIES: dict[str, Registry] = {r.kind: r for r in registries()}  # every kind there is
BOARDS = ("oneHunt", "smallHunt", "room")
MEMORY_KINDS = (None, "exact", "particle", "joint", "exact-joint")


@GHOST_MODELS.add
@dataclass(frozen=True)
class Throwaway(GhostModel):
    """A plug-in registered by a test module: the contract tests check it unlisted."""

    q: float = 0.25
    name = "throwaway-test"

    def cell_probs(self, board):
        legal = (board.neighbours >= 0).astype(float)
        stay = np.zeros_like(legal)
        stay[:, 0] = 1.0
        return self.q * stay + (1 - self.q) * legal / legal.sum(axis=1, keepdims=True)


# The worked examples register themselves when their file runs: checked here like any entry.
EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "plugins"
for _example in sorted(EXAMPLES.glob("*.py")):
    runpy.run_path(str(_example))


# -- the contract of each kind --------------------------------------------------------------

def check_common(registry: Registry, entry: Entry) -> None:
    obj = registry.get(entry.name)
    assert isinstance(entry.help, str) and entry.help.strip(), f"{entry.name}: no help text"
    assert all(len(a) > 1 for a in entry.aliases), f"{entry.name}: one-letter alias"
    for alias in entry.aliases:
        assert registry.get(alias) is obj
    assert registry.resolve(entry.name).obj is obj
    if registry.base is not None:
        assert isinstance(obj, type) and issubclass(obj, registry.base)
    assert entry.memory in MEMORY_KINDS


def check_ghost_model(cls: type) -> None:
    model = cls()
    assert dataclasses.is_dataclass(model), "a ghost model is a dataclass: fields are parameters"
    again = make_ghost_model(model.spec())
    assert type(again) is cls and again == model and again.spec() == model.spec()
    for name in BOARDS:
        board = load_layout(name)
        probs = np.asarray(model.table(board).probs)
        assert probs.shape == (board.n, 5)
        assert np.all(probs >= 0) and np.allclose(probs.sum(axis=1), 1.0, atol=1e-12)
        assert np.all(probs[board.neighbours < 0] == 0), "a move into a wall has probability 0"
        if not model.uses_context:
            cells = np.arange(board.n)
            assert np.array_equal(model.move_probs(board, cells), probs)
    for f in dataclasses.fields(model):  # another value of a parameter: another table
        value = getattr(model, f.name)
        if isinstance(value, float):
            other = dataclasses.replace(model, **{f.name: value / 2 if value else 0.5})
            assert other.table_key("transition") != model.table_key("transition")


def check_sensor(cls: type) -> None:
    sensor = cls()
    assert dataclasses.is_dataclass(sensor), "a sensor is a dataclass: fields are parameters"
    again = make_sensor(sensor.spec())
    assert type(again) is cls and again == sensor
    for name in BOARDS:
        table = sensor.table(load_layout(name))
        assert np.all(table >= 0) and np.allclose(table.sum(axis=1), 1.0, atol=1e-12)
        if sensor.labels is not None:
            assert table.shape[1] == len(sensor.labels)


def check_agent(cls: type, entry: Entry) -> None:
    assert entry.sees_truth == cls.sees_truth, "the entry and the class disagree on sees_truth"
    if entry.sees_truth:
        with pytest.raises(GhostbustersError, match="sees the true ghost cells"):
            make_agent(entry.name)
    world = World.from_spec("smallHunt", "clockwise", "sonar", max_moves=40)
    result = play_game(world, Hunter(make_inference("exact"),
                                     make_agent(entry.name, allow_truth=True)), seed=3)
    assert 1 <= result.moves <= 40


def check_inference_module(entry: Entry) -> None:
    report = check_inference(entry.name)
    assert report.ok, report.violations
    assert report.steps > 100


def check_scheme(scheme) -> None:
    rng = np.random.default_rng(0)
    weights = np.array([0.0, 3.0, 0.0, 1.0, 6.0])
    picked = scheme(weights, 1000, rng)
    assert picked.shape == (1000,) and np.issubdtype(picked.dtype, np.integer)
    assert set(np.unique(picked)) <= {1, 3, 4}, "a zero weight is never drawn"


def check_proposal(entry: Entry) -> None:
    """Both particle layouts, moved by the proposal, keep the inference contract."""
    for layout in ("particle:300", "joint:500"):
        report = check_inference(f"{layout},proposal={entry.name}")
        assert report.ok, report.violations


def check_view(cls: type, entry: Entry) -> None:
    assert issubclass(cls, BoardWindow) and cls.name == entry.name
    assert any(k.label for k in cls.KEYS), "a view's key table drives it and its help"
    assert callable(entry.resolve("launch", "view"))
    assert entry.snapshot is None or callable(entry.resolve("snapshot", "view"))


def check_entry(kind: str, entry: Entry) -> None:
    """Every check for ``entry`` of ``kind`` (an AssertionError names what fails)."""
    registry = REGISTRIES[kind]
    check_common(registry, entry)
    obj = registry.get(entry.name)
    if kind == "ghost model":
        check_ghost_model(obj)
    elif kind == "sensor":
        check_sensor(obj)
    elif kind == "agent":
        check_agent(obj, entry)
    elif kind == "inference":
        check_inference_module(entry)
    elif kind == "resampling scheme":
        check_scheme(obj)
    elif kind == "proposal":
        check_proposal(entry)
    elif kind == "view":
        check_view(obj, entry)
    else:  # a new registry needs its contract here
        raise AssertionError(f"no contract for {kind}")


def registered() -> list[tuple[str, str]]:
    return [(kind, e.name) for kind, r in REGISTRIES.items() for e in r.entries()]


COLLECTED = registered()


@pytest.mark.parametrize(("kind", "name"), COLLECTED, ids=[f"{k}:{n}" for k, n in COLLECTED])
def test_every_registered_entry_keeps_the_contract(kind, name):
    check_entry(kind, REGISTRIES[kind].entry(name))


def test_entries_registered_after_collection_are_checked_too():
    for kind, name in registered():
        if (kind, name) not in COLLECTED:
            check_entry(kind, REGISTRIES[kind].entry(name))


def test_a_plugin_registered_in_a_test_module_is_checked_without_a_list():
    assert ("ghost model", "throwaway-test") in COLLECTED  # registered above, never listed
    assert {("ghost model", "sticky"), ("sensor", "nearfar"), ("inference", "dense"),
            ("agent", "surest"), ("view", "entropy")} <= set(COLLECTED)  # the examples'

    @dataclass(frozen=True)
    class Leaky(GhostModel):  # rows that do not sum to 1: the contract must catch it
        name = "leaky-test"

        def cell_probs(self, board):
            return np.full((board.n, 5), 0.1) * (board.neighbours >= 0)

    GHOST_MODELS.register("leaky-test", Leaky, help="a broken plug-in")
    try:
        assert ("ghost model", "leaky-test") in registered()
        with pytest.raises(AssertionError):
            test_entries_registered_after_collection_are_checked_too()
    finally:
        GHOST_MODELS.unregister("leaky-test")
    assert "leaky-test" not in GHOST_MODELS
    test_entries_registered_after_collection_are_checked_too()


# -- registered by keyword ------------------------------------------------------------------

@pytest.mark.parametrize("name", ["e", "p", "a"])
def test_one_letter_agents_are_refused(name, capsys):
    assert main(["run", "--agent", name]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"ghostbusters: error: unknown agent '{name}'; choose from greedy,")
    assert err.count("\n") == 1


def test_entries_take_everything_after_the_target_by_keyword():
    fresh = Registry("agent")
    with pytest.raises(TypeError):
        fresh.register("x", "m:X", "a description, not aliases")  # type: ignore[misc]
    with pytest.raises(TypeError, match="aliases must be a tuple"):
        fresh.register("x", "m:X", aliases="xy")  # type: ignore[arg-type]
    fresh.register("colour", "m:C", aliases=("color",))
    with pytest.raises(ValueError, match="taken by 'colour'"):
        fresh.register("hue", "m:H", aliases=("color",))
    assert fresh.canonical("color") == "colour" and fresh.names() == ["colour"]


def test_the_budget_reads_the_entrys_memory_kind(tmp_path):
    board = load_layout("smallHunt")
    assert inference_need("particle:5000", board.n, 4, {}) == \
        budget.inference_bytes("particle", board.n, 4, 5000)
    assert inference_need("joint", board.n, 4, {"particles": 777}) == \
        budget.inference_bytes("joint", board.n, 4, 777)
    # Named by its import path, a built-in module keeps its entry's capabilities.
    assert inference_need("ghostbusters.inference.particle:ParticleFilter:particles=5000",
                          board.n, 4, {}) == budget.inference_bytes("particle", board.n, 4, 5000)
    # A file that registers its class says how to size it.
    path = tmp_path / "mine.py"
    path.write_text("from ghostbusters.inference.particle import ParticleFilter\n"
                    "from ghostbusters.inference.spec import INFERENCE\n"
                    "@INFERENCE.add(memory='joint')\n"
                    "class Mine(ParticleFilter):\n    name = 'mine-test'\n")
    try:
        assert inference_need(f"{path}:Mine:particles=100", board.n, 4, {}) == \
            budget.inference_bytes("joint", board.n, 4, 100)
    finally:
        INFERENCE.unregister("mine-test")


# -- parameters from fields -----------------------------------------------------------------

@dataclass(frozen=True)
class Lazy(GhostModel):
    """The issue's 10-line plug-in: stays put with probability q."""

    q: float = 0.5
    name = "lazy-test"
    positional = "q"

    def cell_probs(self, board):
        legal = (board.neighbours >= 0).astype(float)
        stay = np.zeros_like(legal)
        stay[:, 0] = 1.0
        return self.q * stay + (1 - self.q) * legal / legal.sum(axis=1, keepdims=True)


def test_a_new_parameter_gets_its_own_table_and_stays_in_the_spec():
    board = load_layout("smallHunt")
    sure, unsure = Lazy(q=0.9), Lazy(q=0.1)
    assert sure.spec() == "lazy-test:q=0.9" and unsure.spec() == "lazy-test:q=0.1"
    assert sure.params() == {"q": 0.9}
    a, b = sure.table(board), unsure.table(board)
    assert a is not b
    assert a.probs[0, 0] == pytest.approx(0.9 + 0.1 / (board.neighbours[0] >= 0).sum())
    assert b.probs[0, 0] == pytest.approx(0.1 + 0.9 / (board.neighbours[0] >= 0).sum())
    assert Lazy(q=0.9).table(board) is a  # equal parameters share the board's one table


def test_a_parameter_kept_outside_the_fields_is_refused():
    class Handmade(GhostModel):  # the old way: an attribute the key would not know
        name = "handmade-test"

        def __init__(self, q=0.5):
            self.q = q

        def cell_probs(self, board):
            return Lazy(self.q).cell_probs(board)

    with pytest.raises(GhostbustersError, match="q must be fields"):
        Handmade(0.9).table(load_layout("oneHunt"))
    with pytest.raises(GhostbustersError, match="q must be fields"):
        Handmade(0.9).spec()


def test_a_sensor_parameter_is_a_field_in_its_spec_key_and_record():
    one, two = make_sensor("sonar:1"), make_sensor("sonar:width=2")
    assert isinstance(one, Sensor) and one.width == 1 and one.spec() == "sonar:width=1"
    assert one._key("sensor") != two._key("sensor")
    assert [f.name for f in dataclasses.fields(one)] == ["width"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        one.width = 3  # type: ignore[misc]


# -- loading --------------------------------------------------------------------------------

BROKEN = "def helper():\n    raise RuntimeError('oops in the plug-in')\n\nhelper()\n"


@pytest.mark.parametrize("flag", ["--ghosts", "--sensor", "--agent", "--inference"])
def test_debug_shows_why_a_plugin_failed_to_load(tmp_path, capsys, flag):
    path = tmp_path / "broken.py"
    path.write_text(BROKEN)
    argv = ["run", flag, f"{path}:Anything", "--layout", "oneHunt"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1
    assert "raised RuntimeError: oops in the plug-in" in err
    assert main(["--debug", *argv]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and "in helper" in err and str(path) in err
    assert err.rstrip().splitlines()[-1].startswith("ghostbusters: error: ")


def test_agents_and_models_load_by_path_and_module(tmp_path):
    assert type(make_agent("ghostbusters.game.agents:StopAgent")).__name__ == "StopAgent"
    assert make_ghost_model("ghostbusters.models.ghosts:Clockwise:p=0.7").spec() == \
        "clockwise:p=0.7"
    with pytest.raises(GhostbustersError, match="is not a GhostModel class"):
        make_ghost_model("ghostbusters.models.sensors:Sonar")
    with pytest.raises(GhostbustersError, match="is not an Agent class"):
        make_agent("ghostbusters.models.sensors:Sonar")
    path = tmp_path / "seer.py"  # a path-loaded agent that sees the truth is refused too
    path.write_text("from ghostbusters.game.agents import StopAgent\n"
                    "class Seer(StopAgent):\n    name = 'seer'\n    sees_truth = True\n")
    with pytest.raises(GhostbustersError, match="sees the true ghost cells"):
        make_agent(f"{path}:Seer")
    assert make_agent(f"{path}:Seer", allow_truth=True).sees_truth


# -- views ----------------------------------------------------------------------------------

def test_the_plugins_command_lists_every_entry_with_its_help(capsys):
    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    for registry in registries():
        assert registry.kind in out
        for entry in registry.entries():
            assert entry.name in out and entry.help in out
    assert "memory: exact-joint" in out and "sees the true ghosts" in out


def test_the_agent_help_names_the_agents_that_see_the_truth(capsys):
    with pytest.raises(SystemExit):
        main(["run", "-h"])
    assert "clairvoyant see(s) the true ghosts" in " ".join(capsys.readouterr().out.split())


@pytest.mark.parametrize(("argv", "message"), [
    (["play", "--view", "nosuch"], "unknown view 'nosuch'"),
    (["play", "--view", "replay"], "the replay view needs --replay GAME.json"),
    (["play", "--view", "bust", "--stationary"], "--view bust cannot be combined with "
                                                 "--stationary"),
    (["snapshot", "--view", "compare", "out.png"], "view 'compare' cannot be shown by "
                                                   "'ghostbusters snapshot'"),
])
def test_views_dispatch_through_the_registry(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


@pytest.mark.parametrize("flags", [["--mode", "bust", "--probe", "2,2"], ["--stationary"]])
def test_naming_a_view_is_the_same_as_the_flag_that_implies_it(flags, tmp_path, capsys):
    view = {"--mode": "bust", "--stationary": "stationary"}[flags[0]]
    named = ["--view", view, *flags[2:]]
    assert main(["snapshot", *flags, str(tmp_path / "a.png")]) == 0
    assert main(["snapshot", *named, str(tmp_path / "b.png")]) == 0
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    out = capsys.readouterr().out.splitlines()
    assert out[0].replace("a.png", "b.png") == out[1]


def test_an_entry_point_keeps_the_capabilities_its_class_was_registered_with(monkeypatch):
    import importlib.metadata
    from types import SimpleNamespace

    from ghostbusters.inference.particle import ParticleFilter

    fake = SimpleNamespace(name="particles-ep", load=lambda: ParticleFilter)
    monkeypatch.setattr(importlib.metadata, "entry_points",
                        lambda group: [fake] if group == INFERENCE.group else [])
    monkeypatch.setattr(INFERENCE, "_plugins", None)  # forget the entry points already read
    entry = INFERENCE.entry("particles-ep")
    assert (entry.name, entry.memory) == ("particles-ep", "particle")
    assert not INFERENCE.builtin("particles-ep")  # named by a package: behind the guard
    assert "particles-ep" in INFERENCE.names() and "particles-ep" not in INFERENCE._entries
