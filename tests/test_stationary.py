"""Stationary distributions: convergence of elapse, and reducible / periodic chains reported."""

from __future__ import annotations

import numpy as np
import pytest

from ghostbusters import GhostbustersError, load_layout, make_ghost_model, parse_layout
from ghostbusters.analysis import stationary as st
from ghostbusters.cli import main
from ghostbusters.models.ghosts import GhostModel


class Swap(GhostModel):
    """Always moves to the other cell of a two-cell corridor (a chain of period 2)."""

    name = "swap-test"

    def cell_probs(self, board):
        probs = np.zeros((board.n, 5))
        east = board.neighbours[:, 3] >= 0
        probs[east, 3] = 1.0
        probs[~east, 4] = 1.0
        return probs


TWO_CELLS = "%%%%\n%GP%\n%%%%\n"
TWO_REGIONS = "%%%%%%%\n%G %PG%\n%  %  %\n%%%%%%%\n"


@pytest.mark.parametrize(("layout", "model"), [("oneHunt", "clockwise"), ("smallHunt", "random"),
                                               ("room", "gosouth:p=0.5"), ("ring", "clockwise")])
def test_elapse_without_readings_converges_to_it(layout, model):
    board = load_layout(layout)
    m = make_ghost_model(model)
    result = st.stationary_distribution(m, board)
    assert result.status == st.UNIQUE and result.unique and result.converged
    assert result.vector.sum() == pytest.approx(1.0, abs=1e-12)
    table = m.table(board)
    b = np.full(board.n, 1.0 / board.n)
    for _ in range(20000):
        b = table.elapse(b)
    np.testing.assert_allclose(b, result.vector, atol=1e-9)
    # It is stationary, and it is where a point mass goes too (uniqueness).
    np.testing.assert_allclose(table.elapse(result.vector), result.vector, atol=1e-13)
    point = np.zeros(board.n)
    point[board.n - 1] = 1.0
    for _ in range(20000):
        point = table.elapse(point)
    np.testing.assert_allclose(point, result.vector, atol=1e-9)


def test_stationary_ghost_is_reducible():
    board = load_layout("oneHunt")
    result = st.stationary_distribution(make_ghost_model("stationary"), board)
    assert result.status == st.REDUCIBLE and not result.unique
    assert len(result.classes) == board.n and "not unique" in result.message
    np.testing.assert_allclose(result.vector, 1.0 / board.n)


def test_two_separate_regions_are_reducible_each_unique():
    board = parse_layout(TWO_REGIONS)
    assert board.regions == 2
    model = make_ghost_model("random")
    result = st.stationary_distribution(model, board)
    assert result.status == st.REDUCIBLE and len(result.classes) == 2
    assert "2 separate regions" in result.message
    table = model.table(board)
    for region in result.regions:
        assert region.status == st.UNIQUE and region.closed == 1
        assert region.vector.sum() == pytest.approx(1.0)
        np.testing.assert_allclose(table.elapse(region.vector), region.vector, atol=1e-13)
        assert np.all(region.vector[board.region != region.region] == 0)
    # The uniform prior puts each region's share of the cells in it.
    for region in result.regions:
        share = region.cells.size / board.n
        assert result.vector[region.cells].sum() == pytest.approx(share)


def test_a_swapping_ghost_is_periodic():
    board = parse_layout(TWO_CELLS)
    model = Swap()
    result = st.stationary_distribution(model, board)
    assert result.status == st.PERIODIC and result.periods == (2,) and result.periodic
    assert "period 2" in result.message
    np.testing.assert_allclose(result.vector, [0.5, 0.5])
    # elapse from a point mass oscillates and never converges
    b = np.array([1.0, 0.0])
    table = model.table(board)
    seen = [b := table.elapse(b) for _ in range(5)]
    np.testing.assert_allclose(seen[-1], [0.0, 1.0])
    np.testing.assert_allclose(seen[-2], [1.0, 0.0])


def test_clockwise_with_p_1_has_transient_cells_and_a_periodic_orbit():
    board = load_layout("ring")
    result = st.stationary_distribution(make_ghost_model("clockwise:p=1"), board)
    assert result.status == st.PERIODIC and result.periods[0] > 1
    assert result.transient.any() and np.all(result.vector[result.transient] == 0)
    table = make_ghost_model("clockwise:p=1").table(board)
    np.testing.assert_allclose(table.elapse(result.vector), result.vector, atol=1e-12)


def test_strong_components_match_reachability():
    rng = np.random.default_rng(0)
    for _ in range(20):
        n = 12
        src = rng.integers(0, n, 20)
        dst = rng.integers(0, n, 20)
        comp = st.strong_components(n, src, dst)
        reach = np.eye(n, dtype=bool)
        reach[src, dst] = True
        for _ in range(n):
            reach = reach | ((reach.astype(int) @ reach.astype(int)) > 0)
        same = reach & reach.T
        np.testing.assert_array_equal(comp[:, None] == comp[None, :], same)


def test_large_board_path_agrees_with_the_exact_solve(monkeypatch):
    board = load_layout("oneHunt")
    model = make_ghost_model("clockwise")
    exact = st.stationary_distribution(model, board)
    monkeypatch.setattr(st, "DENSE_LIMIT", 0)
    iterated = st.stationary_distribution(model, board)
    assert iterated.converged
    np.testing.assert_allclose(iterated.vector, exact.vector, atol=1e-9)


def test_context_models_are_refused():
    with pytest.raises(GhostbustersError, match="depends on the other ghosts"):
        st.stationary_distribution(make_ghost_model("dispersing"), load_layout("oneHunt"))


def test_stationary_command(capsys):
    assert main(["stationary", "-l", "oneHunt", "-g", "clockwise", "--top", "3"]) == 0
    out = capsys.readouterr().out
    assert "unique" in out and "rank" in out and "0" in out
    assert main(["stationary", "-l", "oneHunt", "-g", "stationary"]) == 0
    assert "not unique: reducible" in capsys.readouterr().out
    assert main(["stationary", "-l", "oneHunt", "-g", "dispersing"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1


def _high_precision_stationary(t: np.ndarray, digits: int = 50) -> np.ndarray:
    """``pi T = pi, sum(pi) = 1`` solved in ``digits``-digit arithmetic (mpmath), by sparse
    Gaussian elimination with partial pivoting on the float64 matrix's exact entries."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = digits
    n = t.shape[0]
    rows = []
    for i in range(n - 1):
        row = {int(j): mpmath.mpf(float(t[j, i])) for j in np.flatnonzero(t[:, i])}
        row[i] = row.get(i, mpmath.mpf(0)) - 1
        rows.append(row)
    rows.append({j: mpmath.mpf(1) for j in range(n)})
    rhs = [mpmath.mpf(0)] * (n - 1) + [mpmath.mpf(1)]
    alive, order = list(range(n)), []
    for col in range(n):
        pivot = max((r for r in alive if col in rows[r]), key=lambda r: abs(rows[r][col]))
        alive.remove(pivot)
        order.append((col, pivot))
        top = rows[pivot]
        for r in alive:
            if col in rows[r]:
                f = rows[r].pop(col) / top[col]
                for j, v in top.items():
                    if j != col:
                        rows[r][j] = rows[r].get(j, 0) - f * v
                rhs[r] -= f * rhs[pivot]
    x = [mpmath.mpf(0)] * n
    for col, pivot in reversed(order):
        row = rows[pivot]
        x[col] = (rhs[pivot] - sum(v * x[j] for j, v in row.items() if j != col)) / row[col]
    return np.array([float(v) for v in x])


def test_nearly_reducible_chain_matches_a_high_precision_solve():
    # clockwise:p=0.9 on maze: second eigenvalue 1 - 5e-15. A plain linear solve is off by
    # 6e-3 here while its residual looks perfect; state reduction is not.
    board, model = load_layout("maze"), make_ghost_model("clockwise:p=0.9")
    t = np.asarray(model.table(board).matrix())
    reference = _high_precision_stationary(t)
    result = st.stationary_distribution(model, board)
    assert result.unique
    assert np.abs(result.vector - reference).max() < 1e-10
    assert np.abs(st.gth_stationary(t) - reference).max() < 1e-12
    assert np.abs(st._solve_stationary(t) - reference).max() > 1e-4  # why GTH is needed


def test_state_reduction_agrees_with_a_high_precision_solve_on_a_random_chain():
    rng = np.random.default_rng(7)
    t = rng.random((30, 30)) * (rng.random((30, 30)) < 0.3)
    t[np.arange(30), (np.arange(30) + 1) % 30] += 0.1  # a cycle through all: irreducible
    t /= t.sum(axis=1, keepdims=True)
    assert np.abs(st.gth_stationary(t) - _high_precision_stationary(t)).max() < 1e-14
