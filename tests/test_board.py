"""Boards: parsing, coordinates, neighbour tables, distances, generated rooms, bad maps."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from ghostbusters.board import (
    ALL_PAIRS_LIMIT,
    MAX_SIDE,
    all_pairs_distances,
    bfs_distances,
    generate_open,
    load_layout,
    parse_layout,
    read_layout_file,
    shipped_layouts,
)
from ghostbusters.errors import GhostbustersError, LayoutError

TINY = """\
%%%%%
%P  %
% %G%
%%%%%
% % %
%%%%%
"""


def test_shipped_layouts_present_with_expected_ghosts():
    names = shipped_layouts()
    for name in ("oneHunt", "smallHunt", "openHunt", "bigHunt", "room", "ring", "maze"):
        assert name in names
    expected = {"oneHunt": 1, "smallHunt": 4, "openHunt": 4, "bigHunt": 4}
    for name, ghosts in expected.items():
        assert len(load_layout(name).ghost_starts) == ghosts


def test_cs188_geometry_and_jail_excluded():
    b = load_layout("smallHunt")
    assert (b.width, b.height) == (20, 8)
    # Open cells of the hunt area only: the jail strip (row 6 of the text) is not a cell.
    rows = b.text.splitlines()
    hunt_open = sum(c != "%" for r in rows[1:5] for c in r)
    assert b.n == hunt_open
    jail_y = b.height - 1 - 6
    assert all(b.index_grid[x, jail_y] == -1 for x in range(b.width))


def test_coordinates_y_up_and_round_trip():
    b = parse_layout(TINY)
    # 'P' is on text row 1 -> y = height - 2; x = 1.
    assert b.cell(b.pacman_start) == (1, b.height - 2)
    assert b.cell(b.ghost_starts[0]) == (3, b.height - 3)
    for i in range(b.n):
        assert b.index(*b.cell(i)) == i
    with pytest.raises(ValueError):
        b.index(0, 0)


def test_neighbours_match_walls():
    b = load_layout("bigHunt")
    deltas = [(0, 0), (0, 1), (0, -1), (1, 0), (-1, 0)]
    for i in range(b.n):
        x, y = b.cell(i)
        for k, (dx, dy) in enumerate(deltas):
            tx, ty = x + dx, y + dy
            expect = b.index_grid[tx, ty] if not b.walls[tx, ty] else -1
            assert b.neighbours[i, k] == expect


def _python_bfs(board, src):
    dist = {src: 0}
    queue = deque([src])
    while queue:
        c = queue.popleft()
        for nb in board.neighbours[c, 1:]:
            if nb >= 0 and nb not in dist:
                dist[int(nb)] = dist[c] + 1
                queue.append(int(nb))
    return dist


@pytest.mark.parametrize("name", ["smallHunt", "maze"])
def test_maze_distances_equal_plain_bfs(name):
    b = load_layout(name)
    table = all_pairs_distances(b.neighbours)
    for src in range(0, b.n, 7):
        ref = _python_bfs(b, src)
        got = bfs_distances(b.neighbours, src)
        assert {i: int(d) for i, d in enumerate(got) if d >= 0} == ref
        assert (table[src] == got).all()
        assert (b.maze(src) == got).all()


def test_manhattan_vector():
    b = load_layout("openHunt")
    i = b.ghost_starts[0]
    x, y = b.cell(i)
    expect = [abs(x - b.cell(j)[0]) + abs(y - b.cell(j)[1]) for j in range(b.n)]
    assert b.manhattan(i).tolist() == expect


def test_distance_caches_stay_within_their_budget(monkeypatch):
    from ghostbusters import board as board_module

    # More cells than ALL_PAIRS_LIMIT, and an inner wall (so not a rectangle of cells): maze
    # rows are searched and cached lazily.
    rows = ["%" * 42] + ["%" + " " * 40 + "%"] * 40 + ["%" * 42]
    rows[1] = "%P" + " " * 38 + "G%"
    rows[20] = "%" + "%" * 30 + " " * 10 + "%"
    b = parse_layout("\n".join(rows))
    assert not b.fills_rectangle and b.n > board_module.ALL_PAIRS_LIMIT
    row_bytes = 4 * b.n
    monkeypatch.setattr(board_module, "DISTANCE_CACHE_BYTES", 20 * row_bytes)
    for i in range(0, b.n, 7):
        assert b.manhattan(i)[i] == 0 and b.maze(i)[i] == 0
    for kind in ("manhattan", "maze"):
        kept = b._distance_rows[kind]
        assert 16 <= len(kept) <= 20
    # An evicted row is recomputed, equal to the first.
    assert b.manhattan(0).tolist() == np.abs(b.xy - b.xy[0]).sum(axis=1).tolist()


def test_maze_distances_of_a_room_are_manhattan_ones():
    # A board whose cells fill a rectangle skips the search: the same numbers as the search.
    b = load_layout("open:50x30")
    assert b.fills_rectangle and b.n > ALL_PAIRS_LIMIT
    for src in (0, 777, b.n - 1):
        assert b.maze(src).dtype == np.int32
        assert (b.maze(src) == bfs_distances(b.neighbours, src)).all()
    assert (b.maze_rows(np.array([3, 5])) == np.stack([bfs_distances(b.neighbours, 3),
                                                        bfs_distances(b.neighbours, 5)])).all()


def test_generated_open_room():
    b = load_layout("open:7x5:3")
    assert b.n == 35 and len(b.ghost_starts) == 3
    assert b.cell(b.pacman_start) == (1, 1)
    assert len(set(b.ghost_starts)) == 3 and b.pacman_start not in b.ghost_starts
    big = generate_open(1000, 1000)
    assert big.n == 1_000_000


@pytest.mark.parametrize(
    "spec, message",
    [("open:0x5", "width and height"), ("open:axb", "open:WIDTHxHEIGHT"),
     ("open:3x3:20", "ghosts fit"), (f"open:{MAX_SIDE}x3", "width and height")],
)
def test_generated_bad_specs(spec, message):
    with pytest.raises(GhostbustersError, match=message):
        load_layout(spec)


@pytest.mark.parametrize(
    "text, where, message",
    [
        ("%%%%\n%PX%\n%G %\n%%%%\n", "m.lay:2:3", "unknown character 'X'"),
        ("%%%%\n%PG%\n%  \n%%%%\n", "m.lay:3:4", "ragged row"),
        ("%%%%\n%  %\n%G %\n%%%%\n", "m.lay:1:1", "no Pacman"),
        ("%%%%%\n%P P%\n%G  %\n%%%%%\n", "m.lay:2:4", "second Pacman"),
        ("%%%%\n%P %\n%  %\n%%%%\n", "m.lay:1:1", "no ghost"),
        ("%%%%%\n%P %%\n%%%G%\n%%%%%\n", "m.lay:3:4", "walled in"),
        ("%%%%%%\n%P%G %\n%%%%%%\n", "m.lay:2:2", "not connected"),
        ("\n\n", "m.lay:1:1", "empty"),
    ],
)
def test_bad_maps_report_file_line_col(tmp_path, text, where, message):
    path = tmp_path / "m.lay"
    path.write_text(text)
    with pytest.raises(LayoutError) as err:
        read_layout_file(path)
    assert str(err.value).startswith(str(tmp_path / where))
    assert message in str(err.value)


def test_binary_and_non_utf8_and_oversize(tmp_path):
    binary = tmp_path / "bin.lay"
    binary.write_bytes(b"%%%\n%P\x00%\n")
    with pytest.raises(LayoutError, match=r"bin\.lay:2:3: this is not a text file"):
        read_layout_file(binary)
    latin = tmp_path / "latin.lay"
    latin.write_bytes(b"%%%%\n%P\xe9G%\n%%%%\n")
    with pytest.raises(LayoutError, match=r"latin\.lay:2:3: this is not a UTF-8"):
        read_layout_file(latin)
    wide = tmp_path / "wide.lay"
    wide.write_text("%" * (MAX_SIDE + 1) + "\n")
    with pytest.raises(LayoutError, match="larger than"):
        read_layout_file(wide)


def test_unknown_layout_name():
    with pytest.raises(GhostbustersError, match="no layout 'nowhere'"):
        load_layout("nowhere")


def test_cs188_open_chars_and_crlf():
    b = parse_layout("%%%%%\r\n%P.o%\r\n%G  %\r\n%%%%%\r\n")
    assert b.n == 6


def test_board_is_read_only():
    b = load_layout("oneHunt")
    with pytest.raises(ValueError):
        b.index_grid[0, 0] = 3
    with pytest.raises(ValueError):
        b.maze(0)[0] = 5
    assert np.all(b.manhattan(0) >= 0)


def test_frozen_rows_are_frozen_and_written_once():
    import tracemalloc

    from ghostbusters.tables import freeze, frozen_rows, is_frozen

    blocks = [np.full((1000, 5), float(i)) for i in range(8)]
    tracemalloc.start()
    table = frozen_rows((8000, 5), np.float64, iter(blocks))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 1.5 * table.nbytes  # no whole unfrozen copy beside it
    assert (table == np.concatenate(blocks)).all() and table.flags.c_contiguous
    assert is_frozen(table) and freeze(table) is table
    with pytest.raises(ValueError):
        table.flags.writeable = True
    assert not is_frozen(np.zeros(3)) and is_frozen(freeze(np.zeros(3)))
    with pytest.raises(ValueError):
        frozen_rows((9000, 5), np.float64, iter(blocks))


def test_a_large_boards_reading_rows_keep_only_the_latest():
    from ghostbusters.board import LARGE_BOARD

    big = load_layout("open:300x300")
    assert big.n >= LARGE_BOARD
    first = big.manhattan(5, keep=False)
    assert big.manhattan(5, keep=False) is first  # the same reading cell again: kept
    assert (first == np.abs(big.xy - big.xy[5]).sum(axis=1)).all() and first.dtype == np.int32
    big.manhattan(7, keep=False)
    assert list(big._distance_rows["manhattan-once"]) == [7]
    assert 5 not in big._distance_rows.get("manhattan", {})
    with pytest.raises(ValueError):
        first.flags.writeable = True
    small = load_layout("smallHunt")  # a small board caches every row
    assert small.manhattan(3, keep=False) is small.manhattan(3)


def test_the_manhattan_table_is_the_manhattan_rows_built_once():
    from ghostbusters.board import MANHATTAN_TABLE_CELLS
    from ghostbusters.tables import is_frozen

    board = load_layout("bigHunt")
    table = board.manhattan_table()
    assert table.dtype == np.int32 and is_frozen(table) and table is board.manhattan_table()
    for cell in (0, 17, board.n - 1):
        np.testing.assert_array_equal(table[cell], board.manhattan(cell))
    with pytest.raises(ValueError, match="no Manhattan table"):
        load_layout(f"open:{MANHATTAN_TABLE_CELLS // 2 + 1}x2").manhattan_table()
