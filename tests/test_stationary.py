"""Stationary distributions against a high-precision reference, on every structure.

The reference (:func:`reference_limit`) is written here, apart from the package: the classes
by Kosaraju's algorithm over Python dicts, periods by breadth-first levels and gcds, and each
closed class's stationary vector and the transient cells' absorption by state reduction in
exact rationals (``fractions.Fraction``, so exactly the limit of the float64 chain) on small
chains, or in 40-digit ``mpmath`` arithmetic on large ones (relative error ~1e-35 per step,
so far below the 1e-10 the package is held to), eliminating the state with fewest links first
-- an order unrelated to the package's nested dissection. The package must agree to 1e-10 in
total variation on: every shipped map x every shipped ghost model, generated mazes of 500,
1,883, 5,000 and 20,000 cells (the 1,883-cell maze under ``clockwise`` p = 0.8 and p = 0.9 is
the case the dense solve used to get wrong by TV 1.0), 20 disjoint copies of ``maze``,
periodic chains, and chains whose transient cells leak into two closed rooms with leaks down
to 1e-14 (the issue measured a float linear solve off by 7e-4 at 1e-14 on such chains).
Where the package cannot be exact (over the memory budget or its time limit) it must refuse
with a one-line reason.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import pytest

from ghostbusters import GhostbustersError, budget, load_layout, make_ghost_model, parse_layout
from ghostbusters.analysis import reduction
from ghostbusters.analysis import stationary as st
from ghostbusters.board import Board
from ghostbusters.cli import main
from ghostbusters.models.ghosts import GHOST_MODELS, GhostModel

mpmath = pytest.importorskip("mpmath")

SHIPPED_MAPS = ("bigHunt", "maze", "oneHunt", "openHunt", "ring", "room", "smallHunt")
TV = 1e-10


# -- the reference -----------------------------------------------------------------------------

def _rows(model: GhostModel, board: Board) -> dict[int, dict[int, float]]:
    """The chain as {cell: {next cell: probability}} (moves that stay put left out)."""
    t = model.table(board)
    rows: dict[int, dict[int, float]] = {i: {} for i in range(board.n)}
    for i, k in zip(*np.nonzero(t.probs > 0)):
        j = int(t.succ[i, k])
        if j != i:
            rows[int(i)][j] = rows[int(i)].get(j, 0.0) + float(t.probs[i, k])
    return rows


def _kosaraju(rows: dict) -> dict:
    """Each state's strongly connected component (a representative), iteratively."""
    seen, finish = set(), []
    for root in rows:
        if root in seen:
            continue
        seen.add(root)
        stack = [(root, iter(rows[root]))]
        while stack:
            v, it = stack[-1]
            w = next(it, None)
            if w is None:
                stack.pop()
                finish.append(v)
            elif w not in seen:
                seen.add(w)
                stack.append((w, iter(rows[w])))
    back: dict = {v: [] for v in rows}
    for v, r in rows.items():
        for w in r:
            back[w].append(v)
    comp: dict = {}
    for root in reversed(finish):
        if root in comp:
            continue
        comp[root] = root
        todo = [root]
        while todo:
            v = todo.pop()
            for w in back[v]:
                if w not in comp:
                    comp[w] = root
                    todo.append(w)
    return comp


def _reduce(rows: dict, keep: set, num, mass: dict | None = None):
    """State reduction of every state not in ``keep``, fewest links first, in the number type
    ``num`` (Fraction or mpmath.mpf): returns the order and each state's scaled column (for
    back substitution), and pushes ``mass`` on to the kept states."""
    out = {i: {j: num(p) for j, p in r.items()} for i, r in rows.items()}
    for j in [j for r in rows.values() for j in r]:
        out.setdefault(j, {})  # the kept states no row leaves
    into: dict = {i: {} for i in out}
    for i, r in out.items():
        for j, p in r.items():
            into[j][i] = p
    alive = set(out) - keep
    order, cols = [], []
    heap = [(len(out[i]) + len(into[i]), i) for i in alive]
    heapq.heapify(heap)
    while heap:
        d, s = heapq.heappop(heap)
        if s not in alive or d != len(out[s]) + len(into[s]):
            continue
        alive.discard(s)
        row, col = out.pop(s), into.pop(s)
        for j in row:
            del into[j][s]
        for i in col:
            del out[i][s]
        total = sum(row.values(), num(0))
        if total == 0:
            raise AssertionError("reference: a state cannot be left")
        scaled = {i: p / total for i, p in col.items()}
        for i, c in scaled.items():
            for j, p in row.items():
                if j != i:
                    v = out[i].get(j, num(0)) + c * p
                    out[i][j] = v
                    into[j][i] = v
        if mass is not None:
            share = mass.pop(s, num(0)) / total
            for j, p in row.items():
                mass[j] = mass.get(j, num(0)) + share * p
        for k in set(row) | set(col):
            if k in alive:
                heapq.heappush(heap, (len(out[k]) + len(into[k]), k))
        order.append(s)
        cols.append(scaled)
    return order, cols


def reference_limit(model: GhostModel, board: Board, exact: bool = False):
    """The limit from the uniform prior (numpy array), the periods of the closed classes
    (by lowest cell), and the transient cells, computed as the module docstring says."""
    if exact:
        num = Fraction
    else:
        mpmath.mp.dps = 40
        num = mpmath.mpf
    rows = _rows(model, board)
    n = board.n
    comp = _kosaraju(rows)
    closed_reps = {comp[v] for v in rows} - {comp[v] for v, r in rows.items()
                                             for w in r if comp[w] != comp[v]}
    members: dict = {}
    for v in sorted(rows):
        if comp[v] in closed_reps:
            members.setdefault(comp[v], []).append(v)
    classes = sorted(members.values())
    vector = {}
    absorbed = {k: num(0) for k in range(len(classes))}
    transient = [v for v in rows if comp[v] not in closed_reps]
    if transient:
        cls_of = {v: k for k, c in enumerate(classes) for v in c}
        sink_rows = {}
        for v in transient:
            r = {}
            for w, p in rows[v].items():
                key = ("sink", cls_of[w]) if w in cls_of else w
                r[key] = r.get(key, 0.0) + p
            sink_rows[v] = r
        mass = {v: num(1) for v in transient}
        keep = {("sink", k) for k in range(len(classes))}
        _reduce(sink_rows, keep, num, mass)
        for k in range(len(classes)):
            absorbed[k] = mass.get(("sink", k), num(0))
    periods = []
    for k, c in enumerate(classes):
        cset = set(c)
        sub = {v: {w: p for w, p in rows[v].items() if w in cset} for v in c}
        last = c[-1]
        order, cols = _reduce(sub, {last}, num)
        pi = {last: num(1)}
        for s, col in zip(reversed(order), reversed(cols)):
            pi[s] = sum((pi[i] * x for i, x in col.items()), num(0))
        total = sum(pi.values(), num(0))
        weight = (len(c) + absorbed[k]) / n
        for v in c:
            vector[v] = pi[v] / total * weight
        periods.append(_period(rows, c, model.table(board)))
    return (np.array([float(vector.get(v, 0)) for v in range(n)]), tuple(periods),
            np.array([v in set(transient) for v in range(n)]))


def _period(rows: dict, cells: list, table) -> int:
    """gcd of level differences over a class's edges (a move that stays put counts: 1)."""
    if any(table.probs[v][(table.succ[v] == v)].sum() > 0 for v in cells):
        return 1
    level = {cells[0]: 0}
    todo = [cells[0]]
    for v in todo:
        for w in rows[v]:
            if w not in level:
                level[w] = level[v] + 1
                todo.append(w)
    g = 0
    for v in cells:
        for w in rows[v]:
            g = math.gcd(g, abs(level[v] + 1 - level[w]))
    return g


def tv(a: np.ndarray, b: np.ndarray) -> float:
    return 0.5 * float(np.abs(a - b).sum())


# -- boards and plug-in models -------------------------------------------------------------------

def maze_text(cells: int, seed: int) -> str:
    """A maze of exactly ``cells`` open squares: a random depth-first spanning tree over a
    grid of rooms (odd coordinates; the passages between them open), then loops (walls
    between two rooms opened at random) until the count is right."""
    rng = np.random.default_rng(seed)
    rooms = (cells + 1) // 2 - max(1, cells // 40)
    w = math.isqrt(rooms - 1) + 1
    h = -(-rooms // w)
    inside = np.zeros((h, w), dtype=bool)
    inside.flat[:rooms] = True
    wall = np.ones((2 * h + 1, 2 * w + 1), dtype=bool)
    wall[1::2, 1::2] = ~inside
    seen = np.zeros((h, w), dtype=bool)
    seen[0, 0] = True
    stack = [(0, 0)]
    while stack:
        y, x = stack[-1]
        options = [(y + dy, x + dx) for dy, dx in ((0, 1), (1, 0), (0, -1), (-1, 0))
                   if 0 <= y + dy < h and 0 <= x + dx < w and inside[y + dy, x + dx]
                   and not seen[y + dy, x + dx]]
        if not options:
            stack.pop()
            continue
        ny, nx = options[rng.integers(len(options))]
        wall[y + ny + 1, x + nx + 1] = False
        seen[ny, nx] = True
        stack.append((ny, nx))
    between = [(y, x) for y in range(1, 2 * h) for x in range(1, 2 * w)
               if wall[y, x] and (y + x) % 2 == 1
               and ((y % 2 == 1 and not wall[y, x - 1] and not wall[y, x + 1])
                    or (x % 2 == 1 and not wall[y - 1, x] and not wall[y + 1, x]))]
    need = cells - int((~wall).sum())
    assert 0 <= need <= len(between)
    for k in rng.permutation(len(between))[:need]:
        wall[between[k]] = False
    rows = [["%" if c else " " for c in row] for row in wall]
    rows[1][1], rows[1][3] = "P", "G"  # two rooms
    return "\n".join("".join(r) for r in rows) + "\n"


class Swap(GhostModel):
    """Always moves to the other cell of a two-cell corridor (a chain of period 2)."""

    name = "swap-test"

    def cell_probs(self, board):
        probs = np.zeros((board.n, 5))
        east = board.neighbours[:, 3] >= 0
        probs[east, 3] = 1.0
        probs[~east, 4] = 1.0
        return probs


@dataclass(frozen=True)
class Leak(GhostModel):
    """Three rooms side by side in one open board: the outer two closed (a random walk that
    never leaves), the middle one transient -- a random walk that leaks ``west`` out of its
    west column and ``east`` out of its east one. Where its mass ends depends on the
    ratio of the leaks, not on how small they are."""

    name = "leak-test"
    west: float = 0.0
    east: float = 0.0
    width: int = 3

    def cell_probs(self, board):
        x = board.xy[:, 0] - board.xy[:, 0].min()
        room = x // self.width
        legal = board.neighbours >= 0
        nxt = np.where(legal, board.neighbours, np.arange(board.n)[:, None])
        stay = legal & (room[nxt] == room[:, None])
        probs = stay / stay.sum(axis=1, keepdims=True)
        for edge, move, leak in ((0, 4, self.west), (self.width - 1, 3, self.east)):
            at = (room == 1) & (x % self.width == edge)
            probs[at] *= 1.0 - leak
            probs[at, move] = leak
        return probs


def _cell_only_models() -> list[str]:
    return sorted(name for name in GHOST_MODELS.names()
                  if not GHOST_MODELS.get(name).uses_context)


# -- every shipped map x every shipped model -----------------------------------------------------

@pytest.mark.parametrize("layout", SHIPPED_MAPS)
def test_every_shipped_map_and_model_matches_the_reference(layout):
    board = load_layout(layout)
    models = _cell_only_models() + ["clockwise:p=0.9", "clockwise:p=1", "gosouth:p=1"]
    for spec in models:
        model = make_ghost_model(spec)
        result = st.stationary_distribution(model, board)
        ref, periods, transient = reference_limit(model, board)
        assert tv(result.vector, ref) < TV, (layout, spec)
        assert result.periods == periods, (layout, spec)
        np.testing.assert_array_equal(result.transient, transient)
        assert result.converged and result.method.startswith("exact")
    for name in GHOST_MODELS.names():
        if GHOST_MODELS.get(name).uses_context:
            with pytest.raises(GhostbustersError, match="depends on the other ghosts"):
                st.stationary_distribution(make_ghost_model(name), board)


# -- generated mazes -----------------------------------------------------------------------------

@pytest.mark.parametrize("cells", [500, 1883, 5000])
def test_generated_mazes_match_the_reference(cells):
    board = parse_layout(maze_text(cells, seed=cells))
    assert board.n == cells and board.regions == 1
    for spec in ("clockwise", "clockwise:p=0.9", "random"):
        model = make_ghost_model(spec)
        result = st.stationary_distribution(model, board)
        ref, periods, _ = reference_limit(model, board)
        assert result.unique and periods == (1,)
        assert tv(result.vector, ref) < TV, (cells, spec, tv(result.vector, ref))


def test_the_1883_cell_maze_is_nearly_reducible_where_a_dense_solve_fails():
    # Why structure, not a solve: the chain's answer moves by O(1) under a plain solve.
    board = parse_layout(maze_text(1883, seed=1883))
    model = make_ghost_model("clockwise:p=0.9")
    t = model.table(board).matrix()
    a = t.T - np.eye(board.n)
    a[-1, :] = 1.0
    rhs = np.zeros(board.n)
    rhs[-1] = 1.0
    solved = np.clip(np.linalg.solve(a, rhs), 0, None)
    ref, _, _ = reference_limit(model, board)
    assert tv(solved / solved.sum(), ref) > 0.1
    assert tv(st.stationary_distribution(model, board).vector, ref) < TV


def test_a_20000_cell_maze_matches_the_reference():
    # One model only, to keep it quick (~5 s, most of it the 40-digit reference).
    board = parse_layout(maze_text(20000, seed=20000))
    model = make_ghost_model("clockwise:p=0.9")
    result = st.stationary_distribution(model, board)
    ref, _, _ = reference_limit(model, board)
    assert result.unique and tv(result.vector, ref) < TV


# -- disjoint copies, periodic chains, transient cells -------------------------------------------

def test_disjoint_copies_are_solved_class_by_class():
    one = load_layout("maze")
    lines = one.text.rstrip("\n").split("\n")
    blank = [line.replace("P", " ") for line in lines]  # a copy's cells count if a ghost is in it
    rows = ["".join(line if k == 0 else blank[r] for k in range(20)) for r, line in enumerate(lines)]
    board = parse_layout("\n".join(rows) + "\n")
    assert board.regions == 20 and board.n == 20 * one.n == 2460
    for spec in ("clockwise", "clockwise:p=0.9"):
        model = make_ghost_model(spec)
        result = st.stationary_distribution(model, board)
        ref, _, _ = reference_limit(model, one)
        assert result.status == st.REDUCIBLE and len(result.classes) == 20
        for region in result.regions:
            assert region.status == st.UNIQUE
            assert tv(region.vector[region.cells], ref) < TV
            assert result.vector[region.cells].sum() == pytest.approx(1 / 20, abs=1e-14)


def test_a_swapping_ghost_is_periodic():
    board = parse_layout("%%%%\n%GP%\n%%%%\n")
    model = Swap()
    result = st.stationary_distribution(model, board)
    assert result.status == st.PERIODIC and result.periods == (2,) and result.periodic
    assert "period 2" in result.message
    np.testing.assert_array_equal(result.vector, [0.5, 0.5])
    b = np.array([1.0, 0.0])
    table = model.table(board)
    seen = [b := table.elapse(b) for _ in range(5)]
    np.testing.assert_array_equal(seen[-1], [0.0, 1.0])
    np.testing.assert_array_equal(seen[-2], [1.0, 0.0])


@pytest.mark.parametrize("layout", ["ring", "bigHunt", "room"])
def test_clockwise_p1_orbits_are_periodic_with_exact_transient_absorption(layout):
    board = load_layout(layout)
    model = make_ghost_model("clockwise:p=1")
    result = st.stationary_distribution(model, board)
    ref, periods, transient = reference_limit(model, board, exact=True)
    assert result.periods == periods and any(p > 1 for p in periods)
    np.testing.assert_array_equal(result.transient, transient)
    assert np.all(result.vector[result.transient] == 0)
    assert tv(result.vector, ref) < TV


@pytest.mark.parametrize("leak", [1e-6, 1e-10, 1e-12, 1e-14])
def test_leaks_down_to_1e_14_are_absorbed_exactly(leak):
    board = parse_layout("%%%%%%%%%%%\n%G       P%\n%         %\n%         %\n%%%%%%%%%%%\n")
    model = Leak(west=leak, east=3 * leak)
    result = st.stationary_distribution(model, board)
    ref, _, transient = reference_limit(model, board, exact=True)
    assert transient.sum() == 9 and len(result.classes) == 2
    assert tv(result.vector, ref) < TV
    # As the leaks go to 0 the middle room's 9 cells split 1 : 3 (the leaks' ratio).
    west = result.vector[board.xy[:, 0] <= 3].sum()
    assert west == pytest.approx((9 + 9 / 4) / 27, abs=10 * leak + 1e-13)


def test_state_reduction_off_the_grid_falls_back_to_one_front():
    """A chain whose edges are not between neighbouring squares (here: a random dense
    chain placed on a line) cannot be cut along grid lines; it is one dense front, and
    exact against rationals."""
    rng = np.random.default_rng(7)
    m = 30
    t = rng.random((m, m)) * (rng.random((m, m)) < 0.3)
    t[np.arange(m), (np.arange(m) + 1) % m] += 0.1
    t /= t.sum(axis=1, keepdims=True)
    np.fill_diagonal(t, 0.0)
    src, dst = np.nonzero(t)
    xy = np.stack([np.arange(m), np.zeros(m, dtype=int)], axis=1)
    p = reduction.plan(np.arange(m - 1), np.zeros(m - 1, dtype=np.int64), xy, src, dst, m)
    assert p.parent.size == 1
    pi = reduction.stationary_vectors(p, src, dst, t[src, dst], np.array([m - 1]))
    rows = {i: {int(j): float(t[i, j]) for j in np.flatnonzero(t[i])} for i in range(m)}
    order, cols = _reduce(rows, {m - 1}, Fraction)
    exact = {m - 1: Fraction(1)}
    for s, col in zip(reversed(order), reversed(cols)):
        exact[s] = sum((exact[i] * x for i, x in col.items()), Fraction(0))
    total = sum(exact.values())
    ref = np.array([float(exact[i] / total) for i in range(m)])
    assert tv(pi / pi.sum(), ref) < 1e-15
    assert tv(st.gth_stationary(t + np.diag(1 - t.sum(axis=1))), ref) < 1e-15


# -- classes -------------------------------------------------------------------------------------

def test_strong_components_match_reachability():
    rng = np.random.default_rng(0)
    for trial in range(40):
        n = 12 if trial < 20 else 300
        e = 20 if trial < 20 else 450
        src = rng.integers(0, n, e)
        dst = rng.integers(0, n, e)
        if trial % 3 == 0:  # many two-way edges too, as on a board
            src, dst = np.concatenate([src, dst[: e // 2]]), np.concatenate([dst, src[: e // 2]])
        comp = st.strong_components(n, src, dst)
        rows = {i: set() for i in range(n)}
        for a, b in zip(src.tolist(), dst.tolist()):
            rows[a].add(b)
        ref = _kosaraju(rows)
        same_ref = np.array([[ref[i] == ref[j] for j in range(n)] for i in range(n)])
        np.testing.assert_array_equal(comp[:, None] == comp[None, :], same_ref)


def test_stationary_ghost_every_cell_its_own_class():
    board = load_layout("oneHunt")
    result = st.stationary_distribution(make_ghost_model("stationary"), board)
    assert result.status == st.REDUCIBLE and not result.unique
    assert len(result.classes) == board.n and "not unique" in result.message
    np.testing.assert_allclose(result.vector, 1.0 / board.n, rtol=1e-15)


def test_two_separate_regions_are_reducible_each_unique():
    board = parse_layout("%%%%%%%\n%G %PG%\n%  %  %\n%%%%%%%\n")
    model = make_ghost_model("random")
    result = st.stationary_distribution(model, board)
    assert result.status == st.REDUCIBLE and len(result.classes) == 2
    assert "2 separate regions" in result.message
    for region in result.regions:
        assert region.status == st.UNIQUE and region.closed == 1
        assert np.all(region.vector[board.region != region.region] == 0)
        assert result.vector[region.cells].sum() == pytest.approx(region.cells.size / board.n)


def test_elapse_without_readings_converges_to_it():
    board, model = load_layout("smallHunt"), make_ghost_model("random")
    result = st.stationary_distribution(model, board)
    b = np.zeros(board.n)
    b[board.n - 1] = 1.0
    table = model.table(board)
    for _ in range(5000):
        b = table.elapse(b)
    np.testing.assert_allclose(b, result.vector, atol=1e-12)


# -- refusals and the command --------------------------------------------------------------------

def test_over_the_budget_or_the_time_limit_it_refuses_with_the_estimate(monkeypatch):
    board, model = load_layout("open:60x60"), make_ghost_model("clockwise")
    budget.set_budget(1024**2)
    try:
        with pytest.raises(GhostbustersError, match="memory"):
            st.stationary_distribution(model, board)
    finally:
        budget.set_budget(None)
    monkeypatch.setattr(st, "MAX_SECONDS", 1e-6)
    with pytest.raises(GhostbustersError, match="would take about .* refused"):
        st.stationary_distribution(model, board)
    assert main(["stationary", "-l", "open:60x60"]) == 2


def test_stationary_command_names_the_right_cells(tmp_path, capsys):
    path = tmp_path / "maze1883.lay"
    path.write_text(maze_text(1883, seed=1883))
    board = parse_layout(path.read_text())
    for spec in ("clockwise", "clockwise:p=0.9"):
        ref, _, _ = reference_limit(make_ghost_model(spec), board)
        ranked = np.sort(ref)[::-1]
        assert main(["stationary", "-l", str(path), "-g", spec, "--top", "5"]) == 0
        out = capsys.readouterr().out
        assert "unique" in out
        table = out[out.index("rank"):].splitlines()[2:]
        assert len(table) == 5
        for r, line in enumerate(table):
            x, y = (int(v) for v in line.split()[1].strip("()").split(","))
            # the cell printed at rank r has the r-th largest probability (ties either way)
            assert abs(ref[board.index(x, y)] - ranked[r]) < 1e-12, (spec, r, line)
            assert float(line.split()[2]) == pytest.approx(ranked[r], abs=5e-5)
    assert main(["stationary", "-l", "oneHunt", "-g", "dispersing"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
