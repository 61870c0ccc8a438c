"""Boards: maps in the CS188 text format, cells as flat indices, neighbour tables, distances.

The map of this module
----------------------
- :class:`Board` -- the immutable board: ``n`` cells, ``index(x, y)`` / ``cell(i)``, the
  ``(n, 5)`` neighbour table, Manhattan and maze distances as vectors.
- :func:`parse_layout` -- text to :class:`Board`, with ``file:line:col`` errors.
- :func:`generate_open` -- an ``open:WxH`` room of any size, for large-scale runs.
- :func:`load_layout` -- a name (shipped map), a path, or ``open:WxH[:G]``.
- :func:`shipped_layouts` -- the names of the maps that ship with the package.
- :func:`bfs_distances` -- vectorised breadth-first search over a neighbour table.

Conventions
-----------
Coordinates are ``(x, y)`` with ``y = 0`` at the bottom row of the text, as in CS188; the
outside of the map is wall. The board's cells are the open cells connected to a ghost start
(the ghosts' state space); open cells that no ghost can reach (the CS188 "jail" strip) are
drawn but are not cells. Moves are indexed ``0..4`` = Stop, North, South, East, West, and
``neighbours[i, k]`` is the cell that move ``k`` leads to from cell ``i``, or ``-1`` for a wall.
"""

from __future__ import annotations

import codecs
from collections.abc import Iterator
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ghostbusters import budget
from ghostbusters.errors import GhostbustersError, LayoutError
from ghostbusters.files import path_kind, read_capped
from ghostbusters.tables import DerivedTables, freeze, frozen_rows
from ghostbusters.values import elide_path

MOVES: tuple[str, ...] = ("Stop", "North", "South", "East", "West")
#: ``(dx, dy)`` of each move, in :data:`MOVES` order.
DELTAS = np.array([(0, 0), (0, 1), (0, -1), (1, 0), (-1, 0)], dtype=np.int64)

WALL, PACMAN, GHOST = "%", "P", "G"
OPEN_CHARS = frozenset(" .o")
#: The largest map side accepted, in characters or generated cells.
MAX_SIDE = 2048
#: The largest map file read, in bytes.
MAX_BYTES = 8 * 1024 * 1024
LAYOUT_SUFFIX = ".lay"
BOM = "\ufeff"


def bfs_distances(neighbours: np.ndarray, sources: int | np.ndarray) -> np.ndarray:
    """Breadth-first distances from ``sources`` over a ``(m, 5)`` neighbour table.

    Parameters
    ----------
    neighbours : (m, 5) int array, ``-1`` where a move hits a wall.
    sources : one index or an array of indices (distance 0).

    Returns
    -------
    (m,) int32 array of distances, ``-1`` where unreachable.
    """
    m = neighbours.shape[0]
    dist = np.full(m, -1, dtype=np.int32)
    frontier = np.unique(np.atleast_1d(np.asarray(sources, dtype=np.int64)))
    dist[frontier] = 0
    # A layer's duplicates are dropped in O(k), without a sort: each cell keeps the one entry
    # whose write to ``slot`` stood (whichever it was; distances do not depend on the order).
    slot = np.empty(m, dtype=np.int64)
    step = 0
    while frontier.size:
        step += 1
        reached = neighbours[frontier, 1:].ravel()
        reached = reached[reached >= 0]
        reached = reached[dist[reached] < 0]
        order = np.arange(reached.size)
        slot[reached] = order
        reached = reached[slot[reached] == order]
        dist[reached] = step
        frontier = reached
    return dist


def all_pairs_distances(neighbours: np.ndarray) -> np.ndarray:
    """(m, m) int32 breadth-first distances between every pair of cells, ``-1`` if unreachable.

    All sources advance together: each layer is four column gathers of a boolean matrix.
    """
    m = neighbours.shape[0]
    dist = np.full((m, m), -1, dtype=np.int32)
    frontier = np.eye(m, dtype=bool)
    seen = frontier.copy()
    np.fill_diagonal(dist, 0)
    moves = [(np.flatnonzero(neighbours[:, k] >= 0), neighbours[:, k]) for k in range(1, 5)]
    step = 0
    while frontier.any():
        step += 1
        reached = np.zeros_like(frontier)
        for cells, nbr in moves:
            # A cell j is reached from source s if a neighbour of j was on s's frontier.
            reached[:, cells] |= frontier[:, nbr[cells]]
        reached &= ~seen
        seen |= reached
        dist[reached] = step
        frontier = reached
    return dist


#: Boards up to this many cells keep all maze distances in one matrix.
ALL_PAIRS_LIMIT = 1024
#: Boards up to this many cells keep every pair's Manhattan distance in one matrix for
#: batches of games (int32: 16 MiB at most).
MANHATTAN_TABLE_CELLS = 2048
#: Boards from this many cells keep only the tables a command reads: a row it reads once (a
#: reading's distances) is not cached, and a few cells' numbers are computed, not gathered
#: from a table over every cell. Smaller boards keep everything (cheaper to look up).
LARGE_BOARD = 65_536
#: Cells of a distance row computed at once.
ROW_BLOCK = 1 << 16
#: The memory each kind of cached per-source distance vector (Manhattan, maze) may take.
DISTANCE_CACHE_BYTES = 64 * 1024 * 1024


@dataclass(frozen=True, eq=False)
class Board:
    """An immutable board: the ghosts' state space as ``n`` flat cell indices.

    Attributes
    ----------
    name : where the board came from (a layout name, a path or ``open:WxH``).
    text : the map text, as parsed (kept for game records).
    walls : (width, height) bool, indexed ``[x, y]``; True for a wall.
    xy : (n, 2) int, the ``(x, y)`` of each cell, ordered by ``y`` then ``x``.
    neighbours : (n, 5) int, the cell each move leads to, ``-1`` for a wall.
    pacman_start : Pacman's starting cell.
    ghost_starts : the ghosts' starting cells, in reading order of the map.
    region : (n,) int, the connected component of each cell (``0..regions-1``).
    index_grid : (width, height) int, the cell at each ``[x, y]``, ``-1`` where none.

    Every array is frozen (:func:`~ghostbusters.tables.freeze`: it cannot be made writeable
    again); tables derived from the board (transition, sensor and distance tables) are built
    once in :attr:`tables`.
    """

    name: str
    text: str
    walls: np.ndarray
    xy: np.ndarray
    neighbours: np.ndarray
    pacman_start: int
    ghost_starts: tuple[int, ...]
    region: np.ndarray
    index_grid: np.ndarray = field(repr=False)
    tables: DerivedTables = field(default_factory=DerivedTables, repr=False, compare=False)
    _distance_rows: dict[str, dict[int, np.ndarray]] = field(default_factory=dict, repr=False, compare=False)

    def __reduce__(self) -> tuple[Any, ...]:
        # Rebuilt from its text in another process, so its arrays are frozen there too.
        return (parse_layout, (self.text, self.name, self.name))

    @property
    def n(self) -> int:
        """The number of cells."""
        return int(self.xy.shape[0])

    @property
    def width(self) -> int:
        return int(self.walls.shape[0])

    @property
    def height(self) -> int:
        return int(self.walls.shape[1])

    @property
    def regions(self) -> int:
        """The number of connected regions of cells."""
        return int(self.region.max()) + 1

    def index(self, x: int, y: int) -> int:
        """The flat index of cell ``(x, y)``; ``ValueError`` if it is not a cell."""
        if 0 <= x < self.width and 0 <= y < self.height and self.index_grid[x, y] >= 0:
            return int(self.index_grid[x, y])
        raise ValueError(f"({x}, {y}) is not a cell of {self.name}")

    def cell(self, i: int) -> tuple[int, int]:
        """The ``(x, y)`` of cell ``i``."""
        x, y = self.xy[i]
        return int(x), int(y)

    def legal_moves(self, i: int) -> list[int]:
        """The moves (indices into :data:`MOVES`) that do not hit a wall, Stop included."""
        return [k for k in range(5) if self.neighbours[i, k] >= 0]

    def manhattan(self, i: int, keep: bool = True) -> np.ndarray:
        """(n,) int32: Manhattan distance from cell ``i`` to every cell (cached per cell;
        ``keep=False``: a row used once, such as a reading's -- on a board of
        :data:`LARGE_BOARD` cells or more only the latest such row is kept)."""
        store = self._rows("manhattan")
        row = store.get(i)
        if row is not None:
            return row
        once = self._rows("manhattan-once")
        if not keep and self.n >= LARGE_BOARD:
            row = once.get(i)
            if row is None:  # a new reading's cell: the last one's row goes
                once.clear()
                row = once[int(i)] = freeze(self._manhattan_row(i))
            return row
        return self._keep(store, i, once.pop(i) if i in once else self._manhattan_row(i))

    def _manhattan_row(self, i: int) -> np.ndarray:
        """Cell ``i``'s row, frozen: in int32 blocks written straight into frozen memory."""
        xs, ys = self.columns()
        x, y = np.int32(self.xy[i, 0]), np.int32(self.xy[i, 1])

        def blocks() -> Iterator[np.ndarray]:
            for a in range(0, self.n, ROW_BLOCK):
                row = xs[a:a + ROW_BLOCK] - x
                np.abs(row, out=row)
                dy = ys[a:a + ROW_BLOCK] - y
                np.abs(dy, out=dy)
                row += dy
                yield row

        return frozen_rows((self.n,), np.int32, blocks())

    def manhattan_table(self) -> np.ndarray:
        """(n, n) int32: every pair's Manhattan distance, built once (boards of up to
        :data:`MANHATTAN_TABLE_CELLS` cells; the rows of :meth:`manhattan`)."""
        if self.n > MANHATTAN_TABLE_CELLS:
            raise ValueError(f"{self.n} cells: no Manhattan table beyond {MANHATTAN_TABLE_CELLS}")
        return self.tables.get(("board", "manhattan-all"), lambda: freeze(np.abs(
            self.xy[:, None, :] - self.xy[None, :, :]).sum(axis=-1).astype(np.int32)))

    def columns(self) -> tuple[np.ndarray, np.ndarray]:
        """(n,) x and (n,) y of the cells as separate int32 arrays (built once: gathers and
        distance rows over them are cheaper than over ``xy``)."""
        return self.tables.get(("board", "xy-int32"), lambda: (
            np.ascontiguousarray(self.xy[:, 0], dtype=np.int32),
            np.ascontiguousarray(self.xy[:, 1], dtype=np.int32)))

    def manhattan_to(self, i: int, cells: np.ndarray) -> np.ndarray:
        """The Manhattan distances from cell ``i`` to ``cells`` (on a large board without a
        row over the board)."""
        if self.n < LARGE_BOARD:
            dist: np.ndarray = self.manhattan(i)[cells]
            return dist
        far: np.ndarray = np.abs(self.xy[cells] - self.xy[i]).sum(axis=-1)
        return far

    def maze(self, i: int) -> np.ndarray:
        """(n,) int32: maze (shortest-path) distance from cell ``i``, ``-1`` if unreachable.

        Computed by breadth-first search and cached per source cell; on a board whose cells
        fill a rectangle (an ``open:WxH`` room) every shortest path is a Manhattan one, so it
        is :meth:`manhattan` (the same numbers, without a search).
        """
        if self.n <= ALL_PAIRS_LIMIT:
            dist: np.ndarray = self.all_pairs()[int(i)]
            return dist
        if self.fills_rectangle:
            return self.manhattan(i)
        store = self._rows("maze")
        row = store.get(i)
        if row is None:
            row = self._keep(store, i, bfs_distances(self.neighbours, int(i)))
        return row

    @property
    def fills_rectangle(self) -> bool:
        """True when the cells are every square of their bounding box (no inner walls)."""
        def fills() -> bool:
            x, y = self.xy[:, 0], self.xy[:, 1]  # cells run by y then x: y's ends are its range
            width = int(x.max()) - int(x.min()) + 1
            return self.n == width * (int(y[-1]) - int(y[0]) + 1)

        return self.tables.get(("board", "fills-rectangle"), fills)

    def _rows(self, kind: str) -> dict[int, np.ndarray]:
        """The cache of per-source distance vectors of one kind."""
        return self._distance_rows.setdefault(kind, {})

    def _keep(self, store: dict[int, np.ndarray], i: int, row: np.ndarray) -> np.ndarray:
        """Cache ``row`` under source ``i``, dropping the oldest rows beyond the byte budget.

        The budget bounds memory on big boards (a row of ``open:1000x1000`` is 4 MB, and a game
        visits a new source cell almost every turn); small boards keep every row.
        """
        if len(store) >= max(16, DISTANCE_CACHE_BYTES // max(row.nbytes, 1)):
            del store[next(iter(store))]  # dicts keep insertion order: the oldest goes
        row = freeze(row)
        store[int(i)] = row
        return row

    def all_pairs(self) -> np.ndarray:
        """(n, n) int32 maze distances between every pair of cells (-1: unreachable), built
        once; for boards of up to :data:`ALL_PAIRS_LIMIT` cells."""
        return self.tables.get(("board", "maze-all"), lambda: all_pairs_distances(self.neighbours))


    def maze_between(self, sources: np.ndarray, cells: np.ndarray) -> np.ndarray:
        """(..., k, m) int32: the maze distances from each of ``sources`` (..., k) to each of
        ``cells`` (..., m), for every leading index (a batch of games) alike
        (``maze_rows(sources)[:, cells]``; on a large room without a row over the board)."""
        sources, cells = np.asarray(sources), np.asarray(cells)
        if self.n <= ALL_PAIRS_LIMIT:
            dist: np.ndarray = self.all_pairs()[sources[..., :, None], cells[..., None, :]]
            return dist
        if self.fills_rectangle:
            d = np.abs(self.xy[sources][..., :, None, :] - self.xy[cells][..., None, :, :])
            room: np.ndarray = d.sum(axis=-1).astype(np.int32)
            return room
        if sources.ndim == 1 and cells.ndim == 1:
            return self.maze_rows(sources)[:, cells]
        rows = self.maze_rows(sources.reshape(-1)).reshape(sources.shape + (self.n,))
        return np.take_along_axis(rows, np.broadcast_to(
            cells[..., None, :], sources.shape + cells.shape[-1:]), axis=-1)

    def maze_rows(self, cells: np.ndarray) -> np.ndarray:
        """(k, n) int: :meth:`maze` for several source cells at once.

        Boards of up to :data:`ALL_PAIRS_LIMIT` cells compute every pair once, in one
        breadth-first sweep from all sources; larger boards search from each source lazily.
        """
        if self.n <= ALL_PAIRS_LIMIT:
            rows: np.ndarray = self.all_pairs()[cells]
            return rows
        return np.stack([self.maze(c) for c in np.asarray(cells).tolist()])

    def ascii(self, marks: dict[int, str] | None = None) -> str:
        """The map as text, with ``marks`` (cell -> character) drawn over it."""
        rows = [list(r.replace(PACMAN, " ").replace(GHOST, " ")) for r in self.text.splitlines()]
        for i, ch in (marks or {}).items():
            x, y = self.cell(i)
            rows[self.height - 1 - y][x] = ch
        return "\n".join("".join(r) for r in rows)


def _build(name: str, rows: list[str], source: str, line_of: list[int],
           one_region: bool = False) -> Board:
    """Make a :class:`Board` from rectangular rows of known characters.

    ``one_region``: the caller knows every open square is connected (a generated room), so
    the breadth-first searches for the ghosts' component and its regions are skipped.
    """
    height = len(rows)
    # One fixed-width string per row, viewed as characters: no Python list per square.
    chars = np.array(rows, dtype=f"<U{len(rows[0])}").view("<U1").reshape(height, -1)
    chars = chars[::-1].T  # [x, y], y = 0 at bottom
    walls = chars == WALL
    pacmen = np.argwhere(chars == PACMAN)
    ghosts = np.argwhere(chars == GHOST)

    def where(x: int, y: int) -> tuple[int, int]:
        row = height - 1 - y
        return line_of[row], x + 1

    if len(pacmen) == 0:
        raise LayoutError(source, 1, 1, "no Pacman start ('P') in the map")
    if len(pacmen) > 1:
        # Report the second one, in reading order (top row first).
        order = sorted(pacmen.tolist(), key=lambda p: (-p[1], p[0]))
        raise LayoutError(source, *where(*order[1]), "a second Pacman start ('P'); a map has one")
    if len(ghosts) == 0:
        raise LayoutError(source, 1, 1, "no ghost start ('G') in the map")

    # Every open position of the grid, then the ghosts' component(s) of it.
    all_index = np.full(walls.shape, -1, dtype=np.int64)
    # argwhere over [y, x] lists the open squares by y then x, the cells' order (no sort).
    open_xy = np.ascontiguousarray(np.argwhere(~walls.T)[:, ::-1])
    all_index[open_xy[:, 0], open_xy[:, 1]] = np.arange(len(open_xy))
    all_nbrs = _neighbour_table(open_xy, all_index)

    ghost_xy: list[list[int]] = sorted(ghosts.tolist(), key=lambda p: (-p[1], p[0]))
    for gx, gy in ghost_xy:
        if (all_nbrs[all_index[gx, gy], 1:] < 0).all():
            raise LayoutError(
                source, *where(gx, gy), "this ghost start is walled in: no open cell next to it"
            )
    px, py = pacmen[0]
    if one_region:
        xy, index_grid, neighbours = open_xy, all_index, all_nbrs
        region = np.zeros(len(xy), dtype=np.int64)
    else:
        ghost_ids = np.array([all_index[gx, gy] for gx, gy in ghost_xy])
        reach = bfs_distances(all_nbrs, ghost_ids) >= 0
        if not reach[all_index[px, py]]:
            raise LayoutError(
                source, *where(px, py), "Pacman's start is not connected to any ghost start"
            )
        xy = open_xy[reach]
        index_grid = np.full(walls.shape, -1, dtype=np.int64)
        index_grid[xy[:, 0], xy[:, 1]] = np.arange(len(xy))
        neighbours = _neighbour_table(xy, index_grid)
        region = _label_regions(neighbours)
    return Board(
        name=name,
        text="\n".join(rows),
        walls=freeze(walls),
        xy=freeze(xy),
        neighbours=freeze(neighbours),
        pacman_start=int(index_grid[px, py]),
        ghost_starts=tuple(int(index_grid[gx, gy]) for gx, gy in ghost_xy),
        region=freeze(region),
        index_grid=freeze(index_grid),
    )


def _neighbour_table(xy: np.ndarray, index_grid: np.ndarray) -> np.ndarray:
    """(n, 5) the cell each move leads to from each cell of ``xy``, -1 for a wall (frozen).

    Gathers from the index grid with a border of -1 around it (laid out ``[y, x]``, the
    cells' own order, so the gathers run along memory): a move is a fixed step in it. Made
    a block of cells at a time straight into frozen memory: no (n, 5) temporaries, no copy.
    """
    width, height = index_grid.shape
    padded = np.full((height + 2, width + 2), -1, dtype=index_grid.dtype)
    padded[1:-1, 1:-1] = index_grid.T
    flat = padded.ravel()
    steps = DELTAS[:, 1] * (width + 2) + DELTAS[:, 0]

    def blocks() -> Iterator[np.ndarray]:
        for a in range(0, len(xy), NEIGHBOUR_BLOCK):
            part = xy[a:a + NEIGHBOUR_BLOCK]
            at = (part[:, 1] + 1) * (width + 2) + (part[:, 0] + 1)
            yield flat.take(at[:, None] + steps)

    return frozen_rows((len(xy), 5), index_grid.dtype.type, blocks())


#: Cells whose neighbours :func:`_neighbour_table` gathers at once.
NEIGHBOUR_BLOCK = 1 << 16


def _label_regions(neighbours: np.ndarray) -> np.ndarray:
    region = np.full(neighbours.shape[0], -1, dtype=np.int64)
    label = 0
    while (unlabelled := np.flatnonzero(region < 0)).size:
        region[bfs_distances(neighbours, unlabelled[0]) >= 0] = label
        label += 1
    return region


def parse_layout(text: str, source: str = "<string>", name: str | None = None) -> Board:
    """Parse a map in the CS188 ``.lay`` format.

    ``%`` is a wall, ``P`` Pacman's start, ``G`` a ghost start; space, ``.`` and ``o`` are
    open. Line ends may be LF, CRLF or CR; a leading byte-order mark is ignored; blank lines
    before and after the map are ignored. Trailing whitespace is stripped from every line (as
    CS188's loader does): the map is as wide as its longest row without it, every row must
    reach that width (trailing spaces count), and is padded back with open cells. A tab is an
    error (a cell is one character), a trailing one too.

    Raises
    ------
    LayoutError
        With ``source:line:col`` for every problem found in the text.
    """
    if text.startswith(BOM):
        text = text[1:]
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise LayoutError(source, 1, 1, "the map is empty")
    first = 0
    while not lines[first].strip():
        first += 1
    raw = lines[first:]
    line_of = [first + k + 1 for k in range(len(raw))]
    # Trailing whitespace is dropped, as CS188's loader does (editors add and strip it); the
    # map is as wide as its longest row without it, and a row that reaches that width is
    # padded back with open cells. A row shorter than that is ragged.
    width = max(len(r.rstrip()) for r in raw)
    if len(raw) > MAX_SIDE or width > MAX_SIDE:
        raise LayoutError(
            source, 1, 1, f"the map is larger than {MAX_SIDE}x{MAX_SIDE} characters"
        )
    budget.require(budget.board_bytes(width, len(raw)),
                   f"{source}: a {width}x{len(raw)} map's tables")
    rows = []
    for k, line in enumerate(raw):
        row = line.rstrip()
        for col, ch in enumerate(row):
            if ch == "\t":
                raise LayoutError(source, line_of[k], col + 1,
                                  "a tab: maps use one character per cell, so write open "
                                  "cells as spaces")
            if ch not in OPEN_CHARS and ch not in (WALL, PACMAN, GHOST):
                raise LayoutError(
                    source, line_of[k], col + 1,
                    f"unknown character {ch!r} (use '%' wall, 'P' Pacman, 'G' ghost, ' ' open)",
                )
        trailing = line.find("\t", len(row))  # stripped whitespace holds no tab either
        if trailing >= 0:
            raise LayoutError(source, line_of[k], trailing + 1,
                              "a tab: maps use one character per cell, so write open "
                              "cells as spaces")
        if len(line) < width:
            raise LayoutError(
                source, line_of[k], len(line) + 1,
                f"ragged row: {len(line)} characters where the map is {width} wide",
            )
        rows.append(row.ljust(width))
    return _build(name or source, rows, source, line_of)


def generate_open(width: int, height: int, ghosts: int = 1) -> Board:
    """An open room of ``width`` x ``height`` cells with a wall around it.

    Pacman starts at the bottom-left cell; the ghosts start spread along the top row.
    """
    spec = f"open:{width}x{height}" + (f":{ghosts}" if ghosts != 1 else "")
    if not (1 <= width <= MAX_SIDE - 2 and 1 <= height <= MAX_SIDE - 2) or width * height < 2:
        raise GhostbustersError(
            f"{spec}: width and height must be 1..{MAX_SIDE - 2} with at least 2 cells"
        )
    if not 1 <= ghosts <= width * height - 1:
        raise GhostbustersError(f"{spec}: between 1 and {width * height - 1} ghosts fit")
    # The map as bytes, one row of the array per text row (no Python loop over squares).
    grid = np.full((height + 2, width + 2), ord(" "), dtype=np.uint8)
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = ord(WALL)
    grid[height, 1] = ord(PACMAN)
    # The free squares in reading order are the interior's, less Pacman's (the first square of
    # the bottom row, number ``pacman`` in reading order): square k of them is at position
    # k (before Pacman's) or k + 1 (after it).
    free, pacman = width * height - 1, (height - 1) * width
    # Top row first, evenly spaced along the reading order of the free cells.
    # One ghost: the top row's last cell (in a one-row room Pacman's row is the top row).
    last_of_top = width - 1 if width - 1 < pacman else width - 2
    picks = (np.round(np.linspace(0, free - 1, ghosts + 2)[1:-1]) if ghosts > 1
             else np.array([last_of_top]))
    if np.unique(picks).size < ghosts:  # a crowded room: spacing 1 or more, ends included
        picks = np.round(np.linspace(0, free - 1, ghosts))
    position = picks.astype(np.int64)
    position += position >= pacman
    grid[1 + position // width, 1 + position % width] = ord(GHOST)
    text = grid.tobytes().decode("ascii")
    side = width + 2
    rows = [text[r * side:(r + 1) * side] for r in range(height + 2)]
    return _build(spec, rows, spec, list(range(1, len(rows) + 1)), one_region=True)


def _layouts_dir() -> Path:
    """The shipped maps: packaged inside the wheel, or the source tree's ``layouts/``."""
    packaged = resources.files("ghostbusters") / "layouts"
    if packaged.is_dir():
        return Path(str(packaged))
    return Path(__file__).resolve().parent.parent / "layouts"


def shipped_layouts() -> dict[str, Path]:
    """Shipped map names -> their files, sorted by name."""
    folder = _layouts_dir()
    if not folder.is_dir():
        return {}
    return {p.stem: p for p in sorted(folder.glob(f"*{LAYOUT_SUFFIX}"))}


def read_layout_file(path: Path, name: str | None = None) -> Board:
    """Read and parse a map file: UTF-8 (with or without a byte-order mark) or UTF-16/UTF-32
    with a byte-order mark; unreadable, binary or oversized files (at most :data:`MAX_BYTES` are
    read, whatever the file) are errors."""
    source = str(path)
    data = read_capped(path, MAX_BYTES, what="map")
    wide = ("utf-32" if data.startswith((codecs.BOM_UTF32_LE, codecs.BOM_UTF32_BE)) else
            "utf-16" if data.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)) else None)
    if wide:
        try:
            text = data.decode(wide)
        except UnicodeDecodeError as exc:
            raise LayoutError(source, 1, 1, f"a {wide.upper()} file that does not decode: "
                                            f"{exc.reason} at byte {exc.start}") from None
        return parse_layout(text, source=source, name=name or path.stem)
    if b"\0" in data:
        at = data.index(b"\0")
        line = data[:at].count(b"\n") + 1
        col = at - (data.rfind(b"\n", 0, at) + 1) + 1
        raise LayoutError(source, line, col, "this is not a text file (it holds NUL bytes; "
                                             "UTF-16 and UTF-32 need a byte-order mark)")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise LayoutError(source, line, col, "this is not a UTF-8 text file") from None
    return parse_layout(text, source=source, name=name or path.stem)


def load_layout(spec: str) -> Board:
    """A board from a shipped map name, a file path, or ``open:WxH[:G]``.

    Raises
    ------
    GhostbustersError
        If nothing matches ``spec`` or the map is bad.
    """
    if spec.startswith("open:"):
        parts = spec[5:].split(":")
        try:
            w, h = (int(v) for v in parts[0].lower().split("x"))
            g = int(parts[1]) if len(parts) > 1 else 1
            if len(parts) > 2:
                raise ValueError
        except ValueError:
            raise GhostbustersError(
                f"bad generated layout {elide_path(spec)!r}: use open:WIDTHxHEIGHT or "
                "open:WxH:GHOSTS"
            ) from None
        if 1 <= w <= MAX_SIDE and 1 <= h <= MAX_SIDE:
            budget.require(budget.board_bytes(w + 2, h + 2), f"{spec}: the board's tables")
        return generate_open(w, h, g)
    path = Path(spec)
    found = path_kind(spec, "--layout")  # one line for a name too long, never a traceback
    if found == "file":
        return read_layout_file(path)
    shipped = shipped_layouts()
    key = spec[: -len(LAYOUT_SUFFIX)] if spec.endswith(LAYOUT_SUFFIX) else spec
    if key in shipped:
        return read_layout_file(shipped[key], name=key)
    if found is not None:
        raise GhostbustersError(f"{elide_path(spec)}: not a file (it is a {found})")
    names = ", ".join(shipped) or "none found"
    raise GhostbustersError(
        f"no layout {elide_path(spec)!r}: not a file, and not a shipped map ({names}), "
        "nor open:WxH"
    )
