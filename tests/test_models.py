"""Ghost motion models: proper distributions, the clockwise tangent, samplers that match."""

from __future__ import annotations

import numpy as np
import pytest

from ghostbusters import kernels
from ghostbusters.board import load_layout, parse_layout
from ghostbusters.errors import GhostbustersError
from ghostbusters.models.ghosts import GHOST_MODELS, Clockwise, make_ghost_model

LAYOUTS = ["oneHunt", "smallHunt", "bigHunt", "ring", "maze", "room"]


@pytest.mark.parametrize("layout", LAYOUTS)
@pytest.mark.parametrize("name", sorted(GHOST_MODELS.names()))
def test_every_row_is_a_distribution_with_no_mass_on_walls(layout, name):
    board = load_layout(layout)
    table = make_ghost_model(name).table(board)
    assert np.allclose(table.probs.sum(axis=1), 1.0, atol=1e-12)
    assert (table.probs >= 0).all()
    assert (table.probs[board.neighbours < 0] == 0).all()
    # The predecessor form is the same chain: both give the same dense matrix.
    dense = table.matrix()
    assert np.allclose(dense.sum(axis=1), 1.0)
    b = np.random.default_rng(0).dirichlet(np.ones(board.n))
    assert np.allclose(table.elapse(b), b @ dense, atol=1e-14)


def test_clockwise_tangent_points_clockwise_on_screen():
    board = load_layout("ring")
    t = Clockwise().tangent(board)
    cx, cy = board.xy.mean(axis=0)
    top = int(np.argmax(board.xy[:, 1] - abs(board.xy[:, 0] - cx)))  # above the centre
    right = int(np.argmax(board.xy[:, 0] - abs(board.xy[:, 1] - cy)))  # right of it
    assert t[top, 0] > 0 and abs(t[top, 1]) < t[top, 0]  # east
    assert t[right, 1] < 0 and abs(t[right, 0]) < -t[right, 1]  # south


def test_clockwise_probabilities_on_the_top_corridor():
    board = load_layout("ring")
    model = Clockwise(p=0.8)
    probs = model.table(board).probs
    # A cell in the middle of the top corridor: East is the clockwise move.
    x = board.width // 2
    y = board.height - 2
    i = board.index(x, y)
    legal = (board.neighbours[i] >= 0).sum()
    expect = np.where(board.neighbours[i] >= 0, 0.2 / legal, 0.0)
    expect[3] += 0.8
    assert np.allclose(probs[i], expect, atol=1e-12)


def test_ghost_on_the_ring_circulates_clockwise():
    board = load_layout("ring")
    model = Clockwise(p=0.8)
    rng = np.random.default_rng(7)
    cells = np.array(board.ghost_starts * 25)  # 100 ghosts at once
    centre = board.xy.mean(axis=0)
    angle = np.arctan2(*(board.xy[cells] - centre).T[::-1])
    turned = np.zeros(cells.size)
    for _ in range(300):
        cells = model.sample(board, cells, rng)
        new = np.arctan2(*(board.xy[cells] - centre).T[::-1])
        turned += (new - angle + np.pi) % (2 * np.pi) - np.pi
        angle = new
    # Clockwise on screen (y up) is a decreasing angle: every ghost went round at least once.
    assert (turned < -2 * np.pi).all()


@pytest.mark.parametrize("name", ["clockwise", "random", "gosouth", "stationary"])
def test_sampler_draws_from_the_table(name):
    board = load_layout("smallHunt")
    model = make_ghost_model(name)
    table = model.table(board)
    rng = np.random.default_rng(3)
    cell = board.ghost_starts[2]
    draws = model.sample(board, np.full(200_000, cell), rng)
    freq = np.bincount(draws, minlength=board.n) / draws.size
    expect = np.zeros(board.n)
    np.add.at(expect, table.succ[cell], table.probs[cell])
    # Binomial standard error at 200,000 draws is below 0.0012 (0.00112 at p = 1/2); 0.006 is
    # 5.4 of them: a false failure has probability below 1e-7 per move, 5e-7 over the five
    # moves (normal approximation, union bound); cells no move reaches are exact zeros.
    assert np.abs(freq - expect).max() < 0.006


def test_dispersing_moves_away_from_the_other_ghost():
    board = parse_layout("%%%%%%%\n%P    %\n%G   G%\n%%%%%%%\n")
    model = make_ghost_model("dispersing")
    g = board.index(2, 1)  # one step right of the left ghost's start
    other = board.index(5, 1)
    probs = model.move_probs(board, np.array([g]), None, np.array([[other]]))[0]
    legal = board.neighbours[g] >= 0
    uniform = legal / legal.sum()
    # North and West both add one to the Manhattan distance: they share p = 0.5.
    expect = 0.5 * uniform
    expect[[1, 4]] += 0.25
    assert np.allclose(probs, expect)
    # With the other ghost captured (-1) it is a random walk.
    alone = model.move_probs(board, np.array([g]), None, np.array([[-1]]))[0]
    assert np.allclose(alone, uniform)
    assert model.uses_context


def test_gosouth_prefers_south():
    board = load_layout("room")
    probs = make_ghost_model("gosouth:p=0.6").table(board).probs
    has_south = board.neighbours[:, 2] >= 0
    assert (probs[has_south, 2] > 0.6).all()


def test_specs_and_errors():
    assert make_ghost_model("clockwise:p=0.9").p == 0.9
    assert make_ghost_model("clockwise:0.7").p == 0.7
    assert make_ghost_model("clockwise").spec() == "clockwise:p=0.8"
    with pytest.raises(GhostbustersError, match="unknown ghost model"):
        make_ghost_model("zigzag")
    with pytest.raises(GhostbustersError, match=r"p must be a number in \[0, 1\], got 1.5"):
        make_ghost_model("clockwise:p=1.5")
    with pytest.raises(GhostbustersError, match="p must be a number in .* got 'x'"):
        make_ghost_model("clockwise:p=x")
    with pytest.raises(GhostbustersError, match="has no parameter p: it takes no parameters"):
        make_ghost_model("random:p=0.5")


@pytest.mark.parametrize("spec", ["clockwise:p=0.8", "clockwise:p=0.123456789", "gosouth:p=1",
                                  "dispersing:p=0.30000000000000004", "random"])
def test_a_spec_reads_back_as_the_same_model(spec):
    model = make_ghost_model(spec)
    again = make_ghost_model(model.spec())
    assert type(again) is type(model) and again.params() == model.params()


def test_nearby_parameters_do_not_share_cached_tables():
    board = load_layout("oneHunt")
    a, b = make_ghost_model("clockwise:p=0.8"), make_ghost_model("clockwise:p=0.8000001")
    assert a.spec() != b.spec()
    assert not np.array_equal(a.table(board).probs, b.table(board).probs)


@pytest.mark.parametrize("layout,ghost", [
    ("open:120x90", "clockwise:p=0.9"), ("open:100x70", "gosouth"), ("open:80x80", "stationary"),
    ("open:2000x3", "random"),
])
def test_numpy_stencil_equals_the_gather_bit_for_bit(monkeypatch, layout, ghost):
    # Without numba a room steps by slices of the beliefs, not gathers: the same numbers as
    # the einsum over the predecessor tables, which it never builds.
    monkeypatch.setattr(kernels, "ENABLED", False)
    board = load_layout(layout)
    table = make_ghost_model(ghost).table(board)
    padded = np.zeros((2, board.n + 1))
    padded[:, :-1] = np.random.default_rng(0).random((2, board.n)) ** 4
    padded[:, 3] = 0.0
    padded[:, :-1] /= padded[:, :-1].sum(axis=1, keepdims=True)
    for _ in range(3):
        got = table.elapse_padded(padded)
        assert "pred" not in table.__dict__ and "pred_probs" not in table.__dict__
        want = np.einsum("gjk,jk->gj", padded.take(table.pred, axis=1), table.pred_probs)
        del table.__dict__["pred"], table.__dict__["pred_probs"]
        np.testing.assert_array_equal(got, want)
        padded[:, :-1] = got
    assert table._stencil is not None and table._raster is not None
    # The raster's runs are the general ones, made from pred and pred_probs.
    for got, want in zip(table._stencil, kernels.stencil_runs(table.pred, table.pred_probs)):
        np.testing.assert_array_equal(got, want)


def test_a_little_work_does_not_load_the_kernels(monkeypatch):
    # A snapshot of a few turns runs the numpy paths (the same numbers) rather than pay for
    # loading numba; once loaded, or for enough work, the kernels stay on.
    monkeypatch.setattr(kernels, "ENABLED", True)
    monkeypatch.setattr(kernels, "_loaded", False)
    with kernels.only_if_worth(kernels.LOAD_WORTH - 1):
        assert not kernels.worth(10**9)
    assert kernels.ENABLED
    with kernels.only_if_worth(kernels.LOAD_WORTH):
        assert kernels.worth(10**9)
    monkeypatch.setattr(kernels, "_loaded", True)
    with kernels.only_if_worth(0):
        assert kernels.worth(10**9)


@pytest.mark.parametrize("layout", ["smallHunt", "bigHunt", "maze", "ring", "open:5x1",
                                    "open:37x23", "open:300x200"])
@pytest.mark.parametrize("p", [0.0, 0.3, 0.8, 1.0])
def test_clockwise_table_is_the_formula_bit_for_bit(layout, p):
    """The clockwise rows, read from the table of every legal/best combination block by
    block, are exactly the class docstring's formula computed on the whole (n, 5) board."""
    from ghostbusters.board import DELTAS
    from ghostbusters.models.ghosts import _best_share, _legal, _uniform

    board = load_layout(layout)
    model = make_ghost_model(f"clockwise:p={p}")
    legal = _legal(board)
    moving = legal.copy()
    moving[:, 0] = False
    stuck = ~moving.any(axis=1)
    moving[stuck, 0] = True
    formula = (p * _best_share(model.tangent(board) @ DELTAS.T.astype(np.float64), moving)
               + (1 - p) * _uniform(legal))
    table = model.table(board).probs
    assert table.tobytes() == formula.tobytes()
    assert np.array_equal(model.cell_probs(board), formula)


def test_a_large_board_with_inner_walls_is_no_raster_and_steps_by_the_gather(monkeypatch):
    # Cells of a board with walls inside are not at fixed offsets from their neighbours:
    # no raster, no stencil; the numpy step gathers, with the einsum's numbers.
    monkeypatch.setattr(kernels, "ENABLED", False)
    rows = ["%" * 102] + ["%" + " " * 100 + "%"] * 60 + ["%" * 102]
    rows[30] = "%" + " " * 40 + "%" * 20 + " " * 40 + "%"
    rows[1] = "%P" + " " * 98 + "G%"
    board = parse_layout("\n".join(rows), "walls.lay")
    table = make_ghost_model("clockwise").table(board)
    assert board.n > 4096 and table._raster is None and table._stencil is None
    padded = np.zeros((1, board.n + 1))
    padded[0, :-1] = np.random.default_rng(1).random(board.n)
    want = np.einsum("gjk,jk->gj", padded.take(table.pred, axis=1), table.pred_probs)
    np.testing.assert_array_equal(table.elapse_padded(padded), want)
