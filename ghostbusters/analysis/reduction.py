"""State reduction (Grassmann-Taksar-Heyman) of a sparse chain on grid cells, by nested dissection.

The map of this module
----------------------
- :func:`plan` / :class:`Plan` -- the elimination order (fronts, batched by depth) and what
  it will cost in memory and time, before any work is done (so a caller can refuse).
- :func:`stationary_vectors` -- the stationary vectors of many closed classes at once.
- :func:`absorbed_mass` -- where mass started on transient states ends up (which sink).
- :func:`eliminate` -- the dense kernel both use: GTH elimination of the first ``m`` states
  of a batch of matrices, blocked so that most of the work is matrix products.
- :func:`dense_stationary` -- one dense irreducible matrix's stationary vector (the kernel
  on one front).

Why this is exact
-----------------
State reduction censors a chain to one state fewer at a time: the eliminated state ``s``'s
flow is passed on to the states kept, ``A[i, s] / out_s`` times ``A[s, j]``, where ``out_s``
is the sum of ``s``'s flow to the other states still there (never ``1 - A[s, s]``). Every
step adds and multiplies non-negative numbers and divides by such a sum; nothing is
subtracted, so every entry is accurate to a small multiple of the rounding error whatever
the order of the states and however nearly reducible the chain (a linear solve of
``pi (P - I) = 0`` loses as many digits as ``1 - lambda_2`` has). Blocking keeps that: a
block's flow is folded into the rest by one product of two non-negative matrices. Absorption
is the same elimination with the closed classes as sinks: each transient state's mass
leaves along its row at the time it went, to the states still there, until all of it is in
the sinks; the result does not depend on how small a leak is, only on the ratios of flows.

Why it is fast
--------------
A ghost moves only to a neighbouring square, so a line of cells across a region splits it
into two parts that touch only through the line (a separator). Nested dissection eliminates
each part recursively and the separators last: the flow between parts is a dense matrix
over a separator and the lines around it (a front), and no state is ever joined to one far
away. On a ``k x k`` room that is ``O(k^3) = O(n^1.5)`` operations and ``O(n log n)`` memory
(dense: ``O(n^3)`` and ``O(n^2)``); on a maze, whose separators are sparser, less. The
fronts of one depth are eliminated together, in batches of similar size: Python steps
through the states of a batch's largest front, each step one array operation over all its
fronts, and most of the arithmetic is in matrix products (recursive blocking). Parts whose
cells are not a grid's (an edge between squares that are not neighbours) are one dense front.
Measured on two cores: ``open:1000x1000`` in 27 s and 1.6 GB (54,815 fronts, the largest
1,501 states; about 60 s with the cores shared), a maze of 100,000 cells in 2 s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ghostbusters.analysis.classes import unique
from ghostbusters.errors import GhostbustersError

#: A part of at most this many cells is not split further (eliminated as one dense front).
LEAF_CELLS = 48
#: States eliminated one at a time (below this, the recursion of :func:`eliminate` stops).
BLOCK = 8
#: Products of stacked matrices of at least this many multiply-adds each go one by one.
PRODUCT_LOOP = 20_000
#: A batch of fronts of one depth holds at most about this many bytes of matrices.
BATCH_BYTES = 48 * 1024**2
#: A batch's fronts differ in size by at most this factor (padding wastes the rest).
BATCH_SPREAD = 1.3
#: Bytes per state of the arrays beside the fronts (the moves, in several forms, and the
#: plan's tables; measured about 400 on open:1000x1000, whose whole solve peaked at 1.2 GB
#: beside the board).
BYTES_PER_LABEL = 600
#: Floating-point operations per second a plan's time estimate assumes (a fraction of what
#: two shared cores do; the estimate is for refusing hours of work, not a promise).
FLOPS = 1e9
#: Seconds per eliminated state of a batch in the estimate (the Python step of the loop).
STEP_SECONDS = 3e-5


@dataclass(frozen=True, eq=False)
class _Batch:
    """Fronts of one depth eliminated together. ``labels`` (N, F): each front's states, -1
    for padding; the first ``m`` columns are eliminated here, the rest are kept (states of
    ancestors' separators, a class's last state, or sinks)."""

    nodes: np.ndarray
    labels: np.ndarray
    m: int


@dataclass(frozen=True, eq=False)
class Plan:
    """An elimination order: fronts batched by depth (deepest first) and their cost.

    ``bytes`` is the memory at the peak, about (the columns a stationary solve keeps, the
    largest batch's matrices three times over); ``flops`` the arithmetic, about.
    """

    batches: tuple[_Batch, ...]
    parent: np.ndarray
    depth: np.ndarray
    node_of: np.ndarray
    node_batch: np.ndarray
    node_local: np.ndarray
    keys: np.ndarray
    pos: np.ndarray
    labels: int
    bytes: float
    flops: float

    @property
    def seconds(self) -> float:
        """The time the elimination takes, roughly."""
        return self.flops / FLOPS + STEP_SECONDS * sum(b.m for b in self.batches)

    def position(self, nodes: np.ndarray, labels: np.ndarray) -> np.ndarray:
        """Each label's place in the front of the matching node (both must be there)."""
        return self.pos[np.searchsorted(self.keys, nodes * self.labels + labels)]


def _dissect(cells: np.ndarray, group: np.ndarray, xy: np.ndarray, leaf: int
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Recursive bisection of each group's cells by the middle line of their bounding box
    (across its longer side).

    Returns ``node`` (per cell, the part whose separator or leaf holds it) and per part its
    ``parent`` (-1 at a group's root) and ``depth``. Every part of one depth is split at
    once: the loop is over depths (about twice log2 of a side), not cells.
    """
    groups = int(group.max()) + 1 if group.size else 0
    node = np.full(cells.size, -1, dtype=np.int64)
    parents = [np.full(groups, -1, dtype=np.int64)]
    depths = [np.zeros(groups, dtype=np.int64)]
    active = np.arange(cells.size)
    cur = group.astype(np.int64)
    total, d = groups, 0
    while active.size:
        ids, inv = np.unique(cur, return_inverse=True)
        count = np.bincount(inv)
        x, y = xy[cells[active], 0].astype(np.int64), xy[cells[active], 1].astype(np.int64)
        lo = np.full((2, ids.size), np.iinfo(np.int64).max)
        hi = np.full((2, ids.size), np.iinfo(np.int64).min)
        for k, c in enumerate((x, y)):
            np.minimum.at(lo[k], inv, c)
            np.maximum.at(hi[k], inv, c)
        along_x = (hi[0] - lo[0]) >= (hi[1] - lo[1])
        coord = np.where(along_x[inv], x, y)
        mid = np.where(along_x, (lo[0] + hi[0]) // 2, (lo[1] + hi[1]) // 2)[inv]
        done = (count[inv] <= leaf) | (coord == mid)
        node[active[done]] = cur[done]
        rest = ~done
        if not rest.any():
            break
        key = inv[rest] * 2 + (coord[rest] > mid[rest])
        kids, kinv = np.unique(key, return_inverse=True)
        parents.append(ids[kids // 2])
        depths.append(np.full(kids.size, d + 1, dtype=np.int64))
        active = active[rest]
        cur = total + kinv
        total += kids.size
        d += 1
    return node, np.concatenate(parents), np.concatenate(depths)


def _deeper(node_of: np.ndarray, depth: np.ndarray, a: np.ndarray, b: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per edge ``a - b``: the part of the end eliminated first, the other end's part (-1:
    never eliminated), and the other end."""
    na, nb = node_of[a], node_of[b]
    da = np.where(na >= 0, depth[np.maximum(na, 0)], -1)
    db = np.where(nb >= 0, depth[np.maximum(nb, 0)], -1)
    swap = db > da
    return np.where(swap, nb, na), np.where(swap, na, nb), np.where(swap, a, b)


def _memberships(node_of: np.ndarray, parent: np.ndarray, depth: np.ndarray,
                 a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The kept states of every front, as (part, label) pairs: for each edge, its later end
    belongs to the front of every part from the earlier end's part up to (not including)
    the later end's. None if an edge joins two parts neither of which is above the other
    (the cells are not a grid's, or an edge is not between neighbouring squares)."""
    low, high, other = _deeper(node_of, depth, a, b)
    keep = low != high
    x, high, other = low[keep], high[keep], other[keep]
    high_depth = np.where(high >= 0, depth[np.maximum(high, 0)], -1)
    out_node, out_label = [], []
    while x.size:
        going = x != high
        x, high, other, high_depth = x[going], high[going], other[going], high_depth[going]
        if not x.size:
            break
        # many edges lead from one part to one state: climb with each pair once
        _, first = np.unique(x * node_of.size + other, return_index=True)
        x, high, other, high_depth = x[first], high[first], other[first], high_depth[first]
        if np.any(depth[x] <= high_depth):
            return None  # at the later end's depth without meeting it
        out_node.append(x)
        out_label.append(other)
        x = parent[x]
        up = x >= 0  # past a root: only edges to states never eliminated get there
        x, high, other, high_depth = x[up], high[up], other[up], high_depth[up]
    if not out_node:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    return np.concatenate(out_node), np.concatenate(out_label)


def plan(cells: np.ndarray, group: np.ndarray, xy: np.ndarray, src: np.ndarray,
         dst: np.ndarray, labels: int) -> Plan:
    """The elimination of ``cells`` (labels, each in the tree of its ``group``, 0..G-1),
    given the chain's edges ``src -> dst`` among labels ``0..labels-1``; labels not in
    ``cells`` are never eliminated. ``xy`` (labels of cells) are the cells' squares.
    """
    cells = np.asarray(cells, dtype=np.int64)
    node_of = np.full(labels, -1, dtype=np.int64)
    node, parent, depth = _dissect(cells, group, xy, LEAF_CELLS)
    node_of[cells] = node
    member = _memberships(node_of, parent, depth, src, dst)
    if member is None:  # not a grid's cells: one dense front per group
        groups = int(group.max()) + 1 if group.size else 0
        node, parent = group.astype(np.int64), np.full(groups, -1, dtype=np.int64)
        depth = np.zeros(groups, dtype=np.int64)
        node_of[cells] = node
        member = _memberships(node_of, parent, depth, src, dst)
        assert member is not None  # one front per group holds every edge inside the group
    nodes = parent.size
    pair = unique(member[0] * labels + member[1])
    kept_node, kept_label = pair // labels, pair % labels
    s_count = np.bincount(node, minlength=nodes)
    b_count = np.bincount(kept_node, minlength=nodes)
    order = np.argsort(node, kind="stable")
    s_start = np.concatenate([[0], np.cumsum(s_count)])
    b_start = np.concatenate([[0], np.cumsum(b_count)])
    s_labels = cells[order]
    s_rank = np.arange(cells.size) - s_start[node[order]]
    b_rank = np.arange(kept_node.size) - b_start[kept_node]

    batches: list[_Batch] = []
    node_batch = np.full(nodes, -1, dtype=np.int64)
    node_local = np.full(nodes, -1, dtype=np.int64)
    node_m = np.zeros(nodes, dtype=np.int64)
    stored = peak = flops = 0.0
    size = s_count + b_count
    for d in range(int(depth.max()) if nodes else -1, -1, -1):
        at = np.flatnonzero(depth == d)
        at = at[np.argsort(-size[at], kind="stable")]
        start = 0
        while start < at.size:
            m, b = int(s_count[at[start]]), int(b_count[at[start]])
            stop = start + 1
            while stop < at.size:
                nxt = at[stop]
                m2, b2 = max(m, int(s_count[nxt])), max(b, int(b_count[nxt]))
                if ((stop - start + 1) * (m2 + b2) ** 2 * 8 > BATCH_BYTES
                        or size[nxt] * BATCH_SPREAD < size[at[start]]):
                    break
                m, b = m2, b2
                stop += 1
            members = at[start:stop]
            f = m + b
            node_batch[members] = len(batches)
            node_local[members] = np.arange(members.size)
            node_m[members] = m
            lab = np.full((members.size, f), -1, dtype=np.int64)
            batches.append(_Batch(nodes=members, labels=lab, m=m))
            stored += 8.0 * members.size * f * m
            peak = max(peak, 24.0 * members.size * f * f)
            flops += 2.0 * members.size * m * f * f
            start = stop
    # Each state's place in its fronts: the separator's (or leaf's) first, the kept after.
    s_node = node[order]
    s_pos = s_rank
    b_pos = node_m[kept_node] + b_rank
    for nds, lab_, p_ in ((s_node, s_labels, s_pos), (kept_node, kept_label, b_pos)):
        for bi in np.unique(node_batch[nds]):
            sel = node_batch[nds] == bi
            batches[bi].labels[node_local[nds[sel]], p_[sel]] = lab_[sel]
    keys = np.concatenate([s_node * labels + s_labels, kept_node * labels + kept_label])
    pos = np.concatenate([s_pos, b_pos])
    sort = np.argsort(keys, kind="stable")
    return Plan(batches=tuple(batches), parent=parent, depth=depth, node_of=node_of,
                node_batch=node_batch, node_local=node_local, keys=keys[sort], pos=pos[sort],
                labels=labels, bytes=stored + peak + BYTES_PER_LABEL * labels, flops=flops)


def eliminate(a: np.ndarray, m: int) -> np.ndarray:
    """GTH-eliminate states ``0..m-1`` of each ``(F, F)`` matrix of ``a`` (N, F, F), in place.

    After it ``a[:, m:, m:]`` is the flow among the states kept (the censored chain, off the
    diagonal); below the diagonal column ``s < m`` holds ``A[i, s] / out_s``, right of it row
    ``s`` holds ``A[s, j]``, each as they were when ``s`` went. Returns the (N, m) outflows
    ``out_s`` (0 only for padding: a state with no flow in or out). Diagonals are not read.

    Recursive, as a blocked LU factorisation: the first half of the states goes, the second
    half's rows and columns take its flow (two matrix products), the second half goes; the
    states kept take the flow of all ``m`` in one product at the end.
    """
    outs = np.zeros((a.shape[0], m))
    _eliminate(a, 0, m, outs)
    if m < a.shape[1]:
        _add_product(a[:, m:, m:], a[:, m:, :m], a[:, :m, m:])
    return outs


def _add_product(out: np.ndarray, x: np.ndarray, y: np.ndarray) -> None:
    """``out += x @ y`` for stacks of matrices: one BLAS product per matrix when they are
    large (numpy's stacked product is several times slower there), one stacked otherwise."""
    if x.shape[1] * x.shape[2] * y.shape[2] < PRODUCT_LOOP:
        out += np.matmul(x, y)
        return
    for o, xi, yi in zip(out, x, y):
        o += xi @ yi


def _eliminate(a: np.ndarray, lo: int, hi: int, outs: np.ndarray) -> None:
    """States ``lo..hi-1`` go, given their rows and columns up to date; rows and columns
    from ``hi`` on get their flow only where they meet those rows and columns."""
    if hi - lo <= BLOCK:
        for s in range(lo, hi):
            row = a[:, s, s + 1:]
            out = row.sum(axis=1)
            outs[:, s] = out
            col = a[:, s + 1:, s]
            col /= np.where(out > 0, out, 1.0)[:, None]
            k = hi - s - 1
            if k:
                a[:, s + 1:hi, s + 1:] += col[:, :k, None] * row[:, None, :]
                a[:, hi:, s + 1:hi] += col[:, k:, None] * row[:, None, :k]
        return
    mid = (lo + hi) // 2
    _eliminate(a, lo, mid, outs)
    _add_product(a[:, mid:hi, mid:], a[:, mid:hi, lo:mid], a[:, lo:mid, mid:])
    _add_product(a[:, hi:, mid:hi], a[:, hi:, lo:mid], a[:, lo:mid, mid:hi])
    _eliminate(a, mid, hi, outs)


def _back_substitute(cols: np.ndarray, pi: np.ndarray, m: int) -> None:
    """``pi_s = sum_{i > s} pi_i A[i, s] / out_s`` for ``s = m-1 .. 0`` (the states kept,
    ``pi[:, m:]``, given), with the columns :func:`eliminate` left; in place."""
    for lo in range(((m - 1) // BLOCK) * BLOCK, -1, -BLOCK):
        hi = min(m, lo + BLOCK)
        pi[:, lo:hi] = np.einsum("nf,nfk->nk", pi[:, hi:], cols[:, hi:, lo:hi])
        for s in range(hi - 1, lo - 1, -1):
            pi[:, s] += np.einsum("nf,nf->n", pi[:, s + 1:hi], cols[:, s + 1:hi, s])


def _push(a: np.ndarray, outs: np.ndarray, z: np.ndarray, m: int) -> None:
    """Mass ``z`` on the eliminated states passed on, state by state, to the states kept:
    each state's mass leaves along its row as it was when the state went; in place."""
    f = a.shape[1]
    for lo in range(0, m, BLOCK):
        hi = min(m, lo + BLOCK)
        for s in range(lo, hi):
            z[:, s] /= np.where(outs[:, s] > 0, outs[:, s], 1.0)
            if s + 1 < hi:
                z[:, s + 1:hi] += z[:, s, None] * a[:, s, s + 1:hi]
        if hi < f:
            z[:, hi:] += np.einsum("nk,nkf->nf", z[:, lo:hi], a[:, lo:hi, hi:])


def _run(p: Plan, src: np.ndarray, dst: np.ndarray, prob: np.ndarray,
         mass: np.ndarray | None, keep_columns: bool) -> list[np.ndarray]:
    """Eliminate every batch, deepest first: assemble its fronts (the edges whose earlier
    end is there, and the children's censored flows), eliminate, push ``mass`` on (in
    place) and keep the columns, as asked, and send each front's flow to its parent."""
    low, _, _ = _deeper(p.node_of, p.depth, src, dst)
    use = low >= 0
    low, src, dst, prob = low[use], src[use], dst[use], prob[use]
    edge_batch = p.node_batch[low]
    order = np.argsort(edge_batch, kind="stable")
    bounds = np.searchsorted(edge_batch[order], np.arange(len(p.batches) + 1))
    pending: dict[int, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}
    kept: list[np.ndarray] = []
    for bi, batch in enumerate(p.batches):
        n, f = batch.labels.shape
        m = batch.m
        e = order[bounds[bi]:bounds[bi + 1]]
        nodes = low[e]
        flat = (p.node_local[nodes] * f + p.position(nodes, src[e])) * f + p.position(nodes, dst[e])
        # One slot past the end of each front takes the padding of the children's flows.
        full = np.zeros((n, f + 1, f + 1))
        full[:, :f, :f] = np.bincount(flat, weights=prob[e], minlength=n * f * f).reshape(n, f, f)
        for local, where, flow in pending.pop(bi, []):
            _extend_add(full, local, where, flow)
        a = full[:, :f, :f]
        outs = eliminate(a, m)
        real = batch.labels[:, :m] >= 0
        if np.any(real & ~(outs > 0)):
            raise GhostbustersError("state reduction met a state that cannot be left: the "
                                    "states given are not one irreducible class")
        if mass is not None:
            z = np.zeros((n, f))
            z[:, :m] = np.where(real, mass[np.maximum(batch.labels[:, :m], 0)], 0.0)
            _push(a, outs, z, m)
            lab = batch.labels[:, m:]
            ok = lab >= 0
            mass += np.bincount(lab[ok], weights=z[:, m:][ok], minlength=mass.size)
        if keep_columns:
            kept.append(np.ascontiguousarray(a[:, :, :m]))
        _send_up(p, batch, a, pending)
    return kept


def _extend_add(full: np.ndarray, local: np.ndarray, where: np.ndarray, flow: np.ndarray
                ) -> None:
    """Add each child's flow (k, b, b) into its parent's front at ``local`` (k,), rows and
    columns ``where`` (k, b). A parent's two children go in separate passes, so that no
    fancy-indexed addition meets the same entry twice."""
    todo = np.arange(local.size)
    while todo.size:
        _, first = np.unique(local[todo], return_index=True)
        now = todo[first]
        w = where[now]
        full[local[now][:, None, None], w[:, :, None], w[:, None, :]] += flow[now]
        todo = np.setdiff1d(todo, now, assume_unique=True)


def _send_up(p: Plan, batch: _Batch, a: np.ndarray,
             pending: dict[int, list[tuple[np.ndarray, np.ndarray, np.ndarray]]]) -> None:
    """Each front's censored flow among its kept states, with where it goes in its parent's
    front (padding: to the slot past the end), for its parent's batch (a root's is
    dropped: its kept states are never eliminated)."""
    m = batch.m
    lab = batch.labels[:, m:]
    parents = p.parent[batch.nodes]
    target = p.node_batch[np.maximum(parents, 0)]
    for tb in np.unique(target[parents >= 0]):
        sel = np.flatnonzero((parents >= 0) & (target == tb))
        f_t = p.batches[tb].labels.shape[1]
        mine = lab[sel]
        ok = mine >= 0
        where = np.full(mine.shape, f_t, dtype=np.int64)
        i, r = np.nonzero(ok)
        where[i, r] = p.position(parents[sel][i], mine[i, r])
        pending.setdefault(int(tb), []).append(
            (p.node_local[parents[sel]], where, np.ascontiguousarray(a[sel, m:, m:])))


def stationary_vectors(p: Plan, src: np.ndarray, dst: np.ndarray, prob: np.ndarray,
                       last: np.ndarray) -> np.ndarray:
    """(labels,) each class's stationary vector, scaled so that its kept state (``last``,
    one per class, never eliminated) has 1; zero on labels in no class."""
    cols = _run(p, src, dst, prob, None, True)
    pi = np.zeros(p.labels)
    pi[last] = 1.0
    for batch, c in zip(reversed(p.batches), reversed(cols)):
        n, f = batch.labels.shape
        m = batch.m
        front = np.zeros((n, f))
        lab = batch.labels
        ok = lab[:, m:] >= 0
        front[:, m:][ok] = pi[lab[:, m:][ok]]
        _back_substitute(c, front, m)
        ok = lab[:, :m] >= 0
        pi[lab[:, :m][ok]] = front[:, :m][ok]
    return pi


def absorbed_mass(p: Plan, src: np.ndarray, dst: np.ndarray, prob: np.ndarray,
                  mass: np.ndarray) -> np.ndarray:
    """(labels,) the mass that ends on each label never eliminated (a sink), from ``mass``
    on the eliminated ones (edges out of sinks must not be given)."""
    mass = np.array(mass, dtype=np.float64)
    _run(p, src, dst, prob, mass, False)
    mass[p.node_of >= 0] = 0.0
    return mass


def dense_stationary(p: np.ndarray) -> np.ndarray:
    """The stationary vector of one irreducible stochastic matrix ``p`` by dense GTH: the
    kernel on one front (states eliminated first to last, the last kept)."""
    a = np.array(p, dtype=np.float64)[None]
    m = a.shape[1]
    a[0, np.arange(m), np.arange(m)] = 0.0
    outs = eliminate(a, m - 1)
    if not np.all(outs > 0):
        raise GhostbustersError("the chain is not irreducible: a state cannot be left")
    pi = np.zeros((1, m))
    pi[0, -1] = 1.0
    _back_substitute(a[:, :, :m - 1], pi, m - 1)
    return pi[0] / pi[0].sum()
