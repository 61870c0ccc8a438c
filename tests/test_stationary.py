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
