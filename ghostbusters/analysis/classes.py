"""The communicating classes of a sparse chain and their periods, in time linear in its edges.

The map of this module
----------------------
- :func:`strong_components` -- a component label per state of a directed graph.
- :func:`closed_components` -- which components no edge leaves (the closed classes).
- :func:`periods` -- the period of each closed class, from breadth-first levels.
- :func:`unique` -- ``np.unique`` by a sort (fast on large integer keys).

How, without a loop over the states
-----------------------------------
A ghost's moves go between neighbouring squares, and most models give every legal move some
probability, so most edges come in pairs ``u -> v``, ``v -> u``. States joined by such pairs
reach each other, so they are in one component: those are found first, as the connected
components of the paired edges (hooking each tree's root to the smallest root it touches
and halving paths until nothing changes, a few dozen vectorised rounds). What is left is a
graph of those components joined by one-way edges, usually tiny; from it the states with no
way in or no way out are peeled off round by round (each is a component of its own), and
the rest (cycles, as under ``clockwise:p=1``) are coloured: each takes the largest label
that reaches it, and a label's component is the states of its colour that reach it back.
"""

from __future__ import annotations

import numpy as np


def unique(values: np.ndarray) -> np.ndarray:
    """``np.unique(values)`` by a sort: numpy's hashing ``unique`` takes seconds on a few
    million large integers (keys such as ``src * n + dst``) that a sort orders in 50 ms."""
    s = np.sort(values)
    return s[np.concatenate([[True], s[1:] != s[:-1]])] if s.size else s


def _csr(n: int, src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row starts and targets of the edges grouped by source."""
    order = np.argsort(src, kind="stable")
    return np.concatenate([[0], np.cumsum(np.bincount(src, minlength=n))]), dst[order]


def _gather(start: np.ndarray, target: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """The targets of every edge out of ``nodes``."""
    lo, hi = start[nodes], start[nodes + 1]
    count = hi - lo
    if not count.sum():
        return np.zeros(0, dtype=target.dtype)
    offset = np.repeat(lo - np.concatenate([[0], np.cumsum(count)[:-1]]), count)
    return target[np.arange(count.sum()) + offset]


def connected_components(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) the smallest node of each node's component of the undirected graph ``a - b``."""
    root = np.arange(n)
    while True:
        ra, rb = root[a], root[b]
        differ = ra != rb
        if not differ.any():
            return root
        lo, hi = np.minimum(ra[differ], rb[differ]), np.maximum(ra[differ], rb[differ])
        np.minimum.at(root, hi, lo)
        while True:  # every node straight to its root
            up = root[root]
            if np.array_equal(up, root):
                break
            root = up


def _peel(k: int, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """(k,) True for the nodes on no cycle's way through: repeatedly, those with no edge in
    or none out among the nodes left (Kahn's rounds, from both ends, on the frontier)."""
    gone = np.zeros(k, dtype=bool)
    for a, b in ((src, dst), (dst, src)):  # no way in, then no way out
        start, target = _csr(k, a, b)
        live = ~gone
        keep = live[a] & live[b]
        indeg = np.bincount(b[keep], minlength=k)
        frontier = np.flatnonzero(live & (indeg == 0))
        while frontier.size:
            gone[frontier] = True
            nxt = _gather(start, target, frontier)
            nxt = nxt[~gone[nxt]]
            np.subtract.at(indeg, nxt, 1)
            frontier = unique(nxt[indeg[nxt] == 0])
    return gone


def _colour(k: int, src: np.ndarray, dst: np.ndarray, comp: np.ndarray,
            remaining: np.ndarray) -> None:
    """Components of the nodes ``remaining`` by colouring (labels written into ``comp``)."""
    index = np.arange(k)
    while remaining.any():
        keep = remaining[src] & remaining[dst]
        s, d = src[keep], dst[keep]
        colour = np.where(remaining, index, -1)
        while True:
            new = colour.copy()
            np.maximum.at(new, d, colour[s])
            if np.array_equal(new, colour):
                break
            colour = new
        found = remaining & (colour == index)
        same = colour[s] == colour[d]
        s, d = s[same], d[same]
        while True:
            grow = found[d] & ~found[s]
            if not grow.any():
                break
            found[s[grow]] = True
        comp[found] = colour[found]
        remaining &= ~found


def strong_components(n: int, src: np.ndarray, dst: np.ndarray,
                      paired: np.ndarray | None = None) -> np.ndarray:
    """(n,) a component label per node of the directed graph ``src -> dst`` (labels are node
    indices; two nodes share one exactly when each reaches the other).

    ``paired`` (optional, per edge): True where the reverse edge is there too, when the
    caller knows it without a search (a board's moves: the reverse of a move is a move).
    """
    src = np.asarray(src, dtype=np.int64)
    dst = np.asarray(dst, dtype=np.int64)
    off = src != dst
    src, dst = src[off], dst[off]
    if paired is None:
        key = unique(src * n + dst)
        src, dst = key // n, key % n
        paired = np.isin(dst * n + src, key, assume_unique=True)
    else:
        paired = np.asarray(paired, dtype=bool)[off]
    root = connected_components(n, src[paired], dst[paired])
    # The graph of those components and the one-way edges between them.
    roots, comp_of = np.unique(root, return_inverse=True)
    k = roots.size
    cs, cd = comp_of[src[~paired]], comp_of[dst[~paired]]
    between = cs != cd
    ckey = unique(cs[between] * k + cd[between])
    cs, cd = ckey // k, ckey % k
    label = np.arange(k)
    if cs.size:
        remaining = ~_peel(k, cs, cd)
        _colour(k, cs, cd, label, remaining)
    return roots[label][comp_of]


def closed_components(comp: np.ndarray, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """(n,) True on the states of a closed component (no edge leaves it)."""
    leaving = comp[src] != comp[dst]
    is_open = np.zeros(comp.size, dtype=bool)
    is_open[comp[src[leaving]]] = True
    return ~is_open[comp]


def periods(label: np.ndarray, src: np.ndarray, dst: np.ndarray, classes: int) -> np.ndarray:
    """(classes,) the period of each closed class: the gcd of ``level(u) + 1 - level(v)``
    over its edges, with levels the breadth-first distances from one of its states.

    ``label`` (n,) is each state's class (0..classes-1) or -1. A class with a move that
    stays put has period 1 and needs no search; the others are searched all at once.
    """
    n = label.size
    inside = (label[src] >= 0) & (label[src] == label[dst])
    src, dst = src[inside], dst[inside]
    result = np.zeros(classes, dtype=np.int64)
    loop = src == dst
    result[label[src[loop]]] = 1
    todo = result == 0
    if not todo.any():
        return result
    first = np.full(classes, n, dtype=np.int64)
    np.minimum.at(first, label[label >= 0], np.flatnonzero(label >= 0))
    level = np.full(n, -1, dtype=np.int64)
    frontier = first[todo]
    level[frontier] = 0
    start, target = _csr(n, src, dst)
    step = 0
    while frontier.size:
        step += 1
        nxt = unique(_gather(start, target, frontier))
        nxt = nxt[level[nxt] < 0]
        level[nxt] = step
        frontier = nxt
    use = todo[label[src]]
    diff = np.abs(level[src[use]] + 1 - level[dst[use]])
    cls = label[src[use]]
    order = np.argsort(cls, kind="stable")
    cls, diff = cls[order], diff[order]
    starts = np.flatnonzero(np.concatenate([[True], cls[1:] != cls[:-1]]))
    result[cls[starts]] = np.gcd.reduceat(diff, starts)
    return result
