"""Exact inference: equal to brute-force enumeration; normalised; resets; captures; loading."""

from __future__ import annotations

import importlib.metadata
import itertools
from types import SimpleNamespace

import numpy as np
import pytest

from ghostbusters.board import load_layout, parse_layout
from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import Evidence
from ghostbusters.game.agents import make_agent
from ghostbusters.game.loop import Hunter, Listener, play_game
from ghostbusters.inference.base import PerGhost
from ghostbusters.inference.exact import ExactFilter, ExactInference, normalise_batch
from ghostbusters.inference.guard import Guarded
from ghostbusters.inference.spec import INFERENCE, make_inference
from ghostbusters.models.ghosts import make_ghost_model
from ghostbusters.models.sensors import Sonar
from ghostbusters.world import World

TINY = "%%%%%\n%P  %\n%  G%\n%%%%%\n"


def _transition_by_enumeration(board, model):
    """T[i, j] summed move by move from the model's definition."""
    probs = model.cell_probs(board)
    t = np.zeros((board.n, board.n))
    for i in range(board.n):
        for k in range(5):
            j = board.neighbours[i, k]
            if j >= 0:
                t[i, j] += probs[i, k]
    return t


def _sonar(d, r, width=7):
    total = sum(2.0 ** (width - abs(e)) for e in range(-width, width + 1))
    return sum(2.0 ** (width - abs(e)) for e in range(-width, width + 1) if max(0, d + e) == r) / total


def _brute_force(board, model, pacman_path, readings):
    """P(ghost cell at the last step | readings, not captured) over every ghost path."""
    t = _transition_by_enumeration(board, model)
    n = board.n
    post = np.zeros(n)
    for path in itertools.product(range(n), repeat=len(pacman_path)):
        w = 1.0 / n
        for step, (cell, pac, r) in enumerate(zip(path, pacman_path, readings)):
            if step > 0:
                # Not caught by Pacman's move (the ghost was not on his new cell), then moved.
                w *= (path[step - 1] != pac) * t[path[step - 1], cell]
            d = abs(board.cell(cell)[0] - board.cell(pac)[0]) + abs(board.cell(cell)[1] - board.cell(pac)[1])
            w *= (cell != pac) * _sonar(d, r)
            if w == 0:
                break
        post[path[-1]] += w
    return post / post.sum()


@pytest.mark.parametrize("ghost", ["clockwise", "random", "gosouth"])
def test_exact_equals_brute_force_enumeration(ghost):
    board = parse_layout(TINY)
    model = make_ghost_model(ghost)
    p = board.pacman_start
    east = board.neighbours[p, 3]
    south = board.neighbours[east, 2]
    pacman_path = [p, east, south, south, east]
    readings = [2, 1, 0, 3, 1]
    module = ExactInference()
    sensor = Sonar()
    module.initialize(World(board, (model,), sensor), np.random.default_rng(0))
    for step in range(len(pacman_path)):
        obs = Evidence.hunt(board, sensor, step, pacman_path[step], [readings[step]], [False])
        if step:
            module.elapse(obs)
        module.observe(obs)
        expect = _brute_force(board, model, pacman_path[: step + 1], readings[: step + 1])
        assert np.abs(module.beliefs[0] - expect).max() <= 1e-12


def test_ghosts_are_filtered_independently():
    board = load_layout("smallHunt")
    model = make_ghost_model("clockwise")
    sensor = Sonar()
    both = ExactInference()
    both.initialize(World(board, (model, model), sensor), np.random.default_rng(0))
    one = ExactInference()
    one.initialize(World(board, (model,), sensor), np.random.default_rng(0))
    for turn, (a, b) in enumerate([(5, 9), (4, 9), (6, 2)]):
        obs2 = Evidence.hunt(board, sensor, turn, board.pacman_start, [a, b], [False, False])
        obs1 = Evidence.hunt(board, sensor, turn, board.pacman_start, [a], [False])
        for m, o in ((both, obs2), (one, obs1)):
            if turn:
                m.elapse(o)
            m.observe(o)
    assert np.allclose(both.beliefs[0], one.beliefs[0], atol=1e-15)


def test_impossible_evidence_resets_to_uniform_and_is_counted():
    board = load_layout("oneHunt")
    module = make_inference("exact")
    sensor = Sonar()
    module.initialize(World(board, (make_ghost_model("random"),), sensor),
                      np.random.default_rng(0))
    far = board.manhattan(board.pacman_start).max()
    # beyond any cell's reach
    module.observe(Evidence.hunt(board, sensor, 0, board.pacman_start, [far + 8], [False]))
    b = module.beliefs[0]
    assert module.resets == 1 and not np.isnan(b).any()
    assert b[board.pacman_start] == 0.0
    assert np.allclose(b[np.arange(board.n) != board.pacman_start], 1 / (board.n - 1))
    module.observe(Evidence.hunt(board, sensor, 0, board.pacman_start, [10_000], [False]))
    assert module.resets == 2 and module.stats() == {"resets": 2}


@pytest.mark.parametrize("games,ghosts", [(1, 1), (2, 4), (3, 4), (64, 4)])
def test_normalise_resets_empty_and_nan_rows_at_every_batch_size(games, ghosts):
    """A few rows are checked in Python and many by numpy's reduction: both reset a row with no
    mass or a NaN, count it in its game, leave the skipped rows alone and normalise the rest."""
    n = 6
    beliefs = np.random.default_rng(games).random((games, ghosts, n))
    expected = beliefs / beliefs.sum(axis=-1, keepdims=True)
    beliefs[-1, 0] = 0.0
    beliefs[0, -1, 2] = np.nan if (games, ghosts) != (1, 1) else 0.0
    skip = np.zeros((games, ghosts), dtype=bool)
    skip[-1, -1] = ghosts > 1
    beliefs[-1, -1] = 0.0 if ghosts > 1 else beliefs[-1, -1]
    reset_rows = []

    def reset(rows):
        reset_rows.append(rows.tolist())
        return np.full((len(rows), n), 1.0 / n)

    counts = normalise_batch(beliefs, reset, skip)
    dead = {(games - 1, 0), (0, ghosts - 1)}
    assert counts is not None and counts.sum() == len(dead)
    assert counts.tolist() == [sum(1 for g, _ in dead if g == b) for b in range(games)]
    for b, k in itertools.product(range(games), range(ghosts)):
        if (b, k) in dead:
            assert beliefs[b, k].tolist() == [1.0 / n] * n
        elif skip[b, k]:
            assert not beliefs[b, k].any()
        else:
            assert np.allclose(beliefs[b, k], expected[b, k], rtol=1e-15)
    clean = np.random.default_rng(0).random((games, ghosts, n))
    assert normalise_batch(clean, reset, None) is None
    assert np.allclose(clean.sum(axis=-1), 1.0, rtol=1e-15)


def test_capture_zeroes_the_row_and_the_rest_goes_on():
    board = load_layout("smallHunt")
    model = make_ghost_model("random")
    module = make_inference("exact")
    sensor = Sonar()
    module.initialize(World(board, (model, model), sensor), np.random.default_rng(0))
    module.observe(Evidence.hunt(board, sensor, 0, board.pacman_start, [3, 7], [False, False]))
    obs = Evidence.hunt(board, sensor, 1, board.pacman_start, [-1, 6], [True, False])
    module.elapse(obs)
    module.observe(obs)
    assert not module.beliefs[0].any()
    assert module.beliefs[1].sum() == pytest.approx(1.0)


class _CheckBeliefs(Listener):
    def __init__(self):
        self.turns = 0

    def on_turn(self, event):
        living = [g for g, r in enumerate(event.evidence.reading_list()) if r is not None]
        sums = event.beliefs.sum(axis=1)
        assert np.allclose(sums[living], 1.0, atol=1e-9)
        assert not event.beliefs[[g for g in range(len(sums)) if g not in living]].any()
        assert np.isfinite(event.beliefs).all() and (event.beliefs >= 0).all()
        assert (event.beliefs[:, event.evidence.pacman] == 0).all()
        self.turns += 1


def test_the_filter_on_zero_rows_changes_nothing_and_counts_no_reset():
    world = World.from_spec("smallHunt", "random", "sonar", num_ghosts=2)
    f = ExactFilter(world, 3)
    f.elapse([[world.n]] * 3, None, lambda games: np.zeros((len(games), world.n)))
    before = f.padded.copy()
    none = np.zeros(0, dtype=np.int64)
    assert f.elapse(np.zeros((0, 1), dtype=np.int64), None, lambda games: None, none) == 0
    assert f.observe(np.ones((0, 2, world.n)), None, lambda games: None, none) == 0
    assert f.padded.tobytes() == before.tobytes() and f.resets.tolist() == [0, 0, 0]
    empty = ExactFilter(world, 0)  # a batch of none
    assert empty.elapse(np.zeros((0, 1), dtype=np.int64), None, lambda games: None) == 0
    assert empty.observe(np.ones((0, 2, world.n)), None, lambda games: None) == 0


def test_beliefs_stay_normalised_over_a_long_game():
    board = load_layout("bigHunt")
    check = _CheckBeliefs()
    models = [make_ghost_model("clockwise")] * 4
    hunter = Hunter(make_inference("exact"), make_agent("random"))
    play_game(World(board, tuple(models), Sonar(), 1500), hunter, seed=5, listeners=[check])
    assert check.turns > 1000


def test_per_ghost_module_equals_the_vectorised_one():
    board = load_layout("smallHunt")
    models = [make_ghost_model("clockwise")] * 4
    results = []
    for spec in ("exact", "exact-ghost"):
        record = []

        class Keep(Listener):
            def on_turn(self, event, record=record):
                record.append(np.array(event.beliefs))

        hunter = Hunter(make_inference(spec), make_agent("greedy"))
        results.append(play_game(World(board, tuple(models), Sonar()), hunter, seed=2,
                                 listeners=[Keep()]))
        if spec == "exact-ghost":
            assert isinstance(hunter.inference, PerGhost)
        results.append(record)
    assert results[0] == results[2]
    assert all(np.allclose(a, b, atol=1e-12) for a, b in zip(results[1], results[3]))


STUDENT = '''
from ghostbusters.inference.exact import ExactGhostInference

class Mine(ExactGhostInference):
    name = "mine"
'''


def test_loading_by_name_module_path_file_and_entry_point(tmp_path, monkeypatch):
    assert type(make_inference("exact")) is ExactInference
    by_path = make_inference("ghostbusters.inference.exact:ExactInference")
    assert type(by_path.unwrapped) is ExactInference  # guarded: named by path
    path = tmp_path / "student.py"
    path.write_text(STUDENT)
    module = make_inference(f"{path}:Mine")
    # A module the package did not write runs behind the run-time guard.
    assert isinstance(module, Guarded) and isinstance(module.inner, PerGhost)
    assert module.name == "mine"

    fake = SimpleNamespace(name="thirdparty", load=lambda: ExactInference)
    monkeypatch.setattr(importlib.metadata, "entry_points",
                        lambda group: [fake] if group == INFERENCE.group else [])
    monkeypatch.setattr(INFERENCE, "_plugins", None)  # forget the entry points already read
    third = make_inference("thirdparty")
    assert isinstance(third, Guarded) and type(third.inner) is ExactInference


@pytest.mark.parametrize(
    "spec, message",
    [
        ("nosuch", "unknown inference 'nosuch'"),
        ("exact:particles=3", "exact. has no parameter particles: it takes no parameters"),
        ("ghostbusters.board:Board", "is not an InferenceModule"),
        ("ghostbusters.nothere:X", "cannot import"),
        ("ghostbusters.inference.exact:Nope", "has no Nope"),
        ("missing_file.py:X", "no file"),
    ],
)
def test_loading_errors(spec, message):
    with pytest.raises(GhostbustersError, match=message):
        make_inference(spec)


def test_a_student_file_that_raises_on_import(tmp_path):
    path = tmp_path / "broken.py"
    path.write_text("raise RuntimeError('oops')\n")
    with pytest.raises(GhostbustersError, match="raised RuntimeError: oops"):
        make_inference(f"{path}:Anything")


@pytest.mark.parametrize("source, message", [
    ("import sys\nsys.exit(3)\n", "raised SystemExit: 3"),
    ("class X(:\n", "raised SyntaxError"),
])
def test_a_student_file_that_exits_or_does_not_parse(tmp_path, source, message):
    path = tmp_path / "student.py"
    path.write_text(source)
    with pytest.raises(GhostbustersError, match=message):
        make_inference(f"{path}:X")


def test_a_file_spec_without_a_class_names_the_fix(tmp_path):
    path = tmp_path / "student.py"
    path.write_text("X = 1\n")
    for spec in (str(path), f"{path}:"):
        with pytest.raises(GhostbustersError, match=f"as {path}:ClassName"):
            make_inference(spec)
