"""Whole-game inference for a recorded game: forward-backward smoothing and Viterbi.

The map of this module
----------------------
- :func:`likelihood_matrix` -- ``(T, n)``: one ghost's likelihood of every turn's evidence.
- :func:`forward_backward` -- one ghost: filtered and smoothed beliefs for every turn.
- :func:`viterbi` -- one ghost: the single most likely path given every reading.
- :func:`smooth_game`, :func:`explain_game` -- the same for every ghost of a game, each ghost
  on its own readings (ghosts are independent under cell-only models, as in ``exact``).
- :class:`Smoothed`, :class:`Explanation` -- their results.

The model, exactly what the ``exact`` filter conditions on
-----------------------------------------------------------
The input is the game's :class:`~ghostbusters.evidence.Evidence`, one per turn. A ghost alive
at turns ``0..L-1`` and, when ``L < T``, captured at turn ``L`` (Pacman on ``p_L``) has::

    P(x_0..x_{L-1}, evidence) = U(x_0) e_0(x_0)
                                * prod_{t=1}^{L-1} [x_{t-1} allowed before t] T(x_{t-1}, x_t) e_t(x_t)
                                * c(x_{L-1})
    e_t(x) = the evidence's likelihood at turn t (the sensor, 0 on ruled-out cells)
    c(x)   = [x = p_L] + [x != p_L] T(x, p_L)          (captured before or by its own move)

``U`` is the uniform prior and ``T`` the model's :class:`~ghostbusters.models.ghosts.Transition`
(for a context-dependent model, its one-ghost approximation, as in ``exact``). "Allowed before
t" is the evidence's ``ruled_out_before`` (in the hunt: the ghost was not on Pacman's new cell
before it moved). The forward pass is the exact filter's kernel
(:func:`~ghostbusters.inference.exact.forward_step`, normalised per step);
the backward pass ``b_{t-1} = [. != p_t] T (e_t b_t)`` is rescaled to a maximum of 1 per step,
so long games never underflow. A captured ghost's rows from turn ``L`` on are zero; ``c`` makes
its last rows use the capture too (pass ``capture=False`` to leave it out).

Impossible evidence: as in ``exact``, a step whose evidence has probability 0 resets the belief
to the evidence's reset belief (counted in ``resets``). Smoothing and Viterbi
treat a reset as a restart: the evidence before and after it is not linked.

Viterbi works in log space; each step keeps, for every cell, its best predecessor. Ties
(log-probabilities within :data:`TIE_TOL`) go to the lowest cell index, both for the
predecessors and for the final cell, so the path is deterministic.

Every per-turn step is a handful of numpy operations over all cells (gathers through the
table's ``pred`` / ``succ`` form); the only Python loop is over turns.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ghostbusters.board import Board
from ghostbusters.evidence import Evidence
from ghostbusters.inference.exact import forward_step
from ghostbusters.models.ghosts import GhostModel, Transition
from ghostbusters.world import World

#: Log-probabilities closer than this are a tie in :func:`viterbi`.
TIE_TOL = 1e-9


@dataclass(frozen=True)
class Smoothed:
    """One ghost's beliefs over a whole game.

    Attributes
    ----------
    filtered : (T, n) ``P(x_t | readings up to t)``, as the exact filter has them.
    smoothed : (T, n) ``P(x_t | every reading of the game)``.
    alive : the number of turns with a reading (rows from ``alive`` on are zero).
    resets : the number of steps with impossible evidence.
    """

    filtered: np.ndarray
    smoothed: np.ndarray
    alive: int
    resets: int


@dataclass(frozen=True)
class Explanation:
    """One ghost's most likely path.

    Attributes
    ----------
    path : (T,) the cell at each turn, ``-1`` from its capture on.
    log_prob : ``log P(path, evidence)`` (summed over the segments between resets).
    alive : the number of turns with a reading.
    resets : the number of restarts after impossible evidence.
    """

    path: np.ndarray
    log_prob: float
    alive: int
    resets: int


@dataclass(frozen=True)
class GameSmoothing:
    """Every ghost's beliefs: ``filtered`` and ``smoothed`` are ``(T, G, n)``."""

    filtered: np.ndarray
    smoothed: np.ndarray
    resets: tuple[int, ...]


@dataclass(frozen=True)
class GameExplanation:
    """Every ghost's most likely path: ``paths`` is ``(T, G)``, ``-1`` once captured."""

    paths: np.ndarray
    log_probs: tuple[float, ...]
    resets: tuple[int, ...]


def alive_turns(evidences: Sequence[Evidence], g: int) -> int:
    """The number of leading turns in which ghost ``g`` is not captured."""
    for t, ev in enumerate(evidences):
        if ev.captured[g]:
            return t
    return len(evidences)


def likelihood_matrix(evidences: Sequence[Evidence], g: int) -> np.ndarray:
    """(T, n) ``e_t(x)``: ghost ``g``'s likelihood of each turn's evidence (a zero row once
    it is captured)."""
    return np.stack([ev.likelihood(g) for ev in evidences])


def _capture_factor(table: Transition, cell: int) -> np.ndarray:
    """(n,) ``c(x)``: the probability that a ghost on ``x`` is caught with Pacman on ``cell``."""
    c = (table.probs * (table.succ == cell)).sum(axis=1)
    c[cell] = 1.0
    return c


def _forward(table: Transition, like: np.ndarray, evidences: Sequence[Evidence]
             ) -> tuple[np.ndarray, np.ndarray, int]:
    """The exact filter over ``like``'s turns: (filtered (L, n), restart (L,) bool, resets)."""
    steps, n = like.shape
    out = np.empty((steps, n))
    restart = np.zeros(steps, dtype=bool)
    resets = 0
    buf = np.zeros(n + 1)  # index n pads the predecessor table
    b = like[0] / n
    for t in range(steps):
        if t:
            buf[:n] = out[t - 1]
            b = forward_step(table, buf, evidences[t].ruled_out_before)
            s = b.sum()
            if s > 0:
                b /= s
            else:
                b, resets, restart[t] = evidences[t].uniform().copy(), resets + 1, True
            b *= like[t]
        s = b.sum()
        if s > 0:
            b /= s
        else:
            b, resets, restart[t] = evidences[t].uniform().copy(), resets + 1, True
        out[t] = b
    return out, restart, resets


def _capture_cell(evidences: Sequence[Evidence], alive: int) -> int | None:
    """Pacman's cell at the turn of a capture (``None``: no capture, or no Pacman)."""
    return evidences[alive].pacman if alive < len(evidences) else None


def forward_backward(model: GhostModel, evidences: Sequence[Evidence], g: int = 0,
                     capture: bool = True) -> Smoothed:
    """Filtered and smoothed beliefs of ghost ``g`` over a game.

    Parameters
    ----------
    model : the ghost's motion model.
    evidences : the game's evidence, one per turn.
    capture : also condition on the capture (see the module docstring).

    Returns
    -------
    :class:`Smoothed`; rows from the capture on are zero.
    """
    steps, n = len(evidences), evidences[0].board.n
    alive = alive_turns(evidences, g)
    filtered = np.zeros((steps, n))
    smoothed = np.zeros((steps, n))
    if alive == 0:
        return Smoothed(filtered, smoothed, 0, 0)
    table = model.table(evidences[0].board)
    like = likelihood_matrix(evidences[:alive], g)
    fwd, restart, resets = _forward(table, like, evidences)
    filtered[:alive] = fwd

    ones = np.ones(n)
    b = ones
    caught_at = _capture_cell(evidences, alive) if capture else None
    if caught_at is not None:
        b = _capture_factor(table, caught_at)
    succ, probs = table.succ, table.probs
    for t in range(alive - 1, -1, -1):
        if t < alive - 1:
            if restart[t + 1]:
                b = ones
            else:
                v = like[t + 1] * b
                b = (v[succ] * probs).sum(axis=1)
                for c in evidences[t + 1].ruled_out_before:
                    b[c] = 0.0
                m = b.max()
                b = b / m if m > 0 else ones
        s = fwd[t] * b
        z = s.sum()
        smoothed[t] = s / z if z > 0 else fwd[t]
    return Smoothed(filtered, smoothed, alive, resets)


def _log(a: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return np.log(a)


def _lowest_best(score: np.ndarray) -> int:
    """The lowest index whose score ties the maximum."""
    return int(np.flatnonzero(score >= score.max() - TIE_TOL)[0])


def _log_pred(board: Board, model: GhostModel, table: Transition) -> np.ndarray:
    """(n, 5) ``log pred_probs``, built once per board and model."""
    return board.tables.get(model.table_key("smoothing-log-pred"),
                            lambda: _log(table.pred_probs))


def viterbi(model: GhostModel, evidences: Sequence[Evidence], g: int = 0,
            capture: bool = True) -> Explanation:
    """The most likely path of ghost ``g`` given every turn's evidence (log space).

    Parameters are those of :func:`forward_backward`. Ties go to the lowest cell index.
    """
    steps, board = len(evidences), evidences[0].board
    n = board.n
    alive = alive_turns(evidences, g)
    path = np.full(steps, -1, dtype=np.int64)
    if alive == 0:
        return Explanation(path, 0.0, 0, 0)
    table = model.table(board)
    log_like = _log(likelihood_matrix(evidences[:alive], g))
    pred, log_pred = table.pred, _log_pred(board, model, table)
    no_pred = pred >= n

    delta = np.empty((alive, n))
    back = np.empty((alive, n), dtype=np.int64)
    restart = np.zeros(alive, dtype=bool)
    buf = np.full(n + 1, -np.inf)
    offset = 0.0  # delta is shifted to a maximum of 0 each step; this is what was taken off
    resets = 0
    d = np.full(n, -np.log(n)) + log_like[0]
    for t in range(alive):
        if t:
            buf[:n] = delta[t - 1]
            for c in evidences[t].ruled_out_before:
                buf[c] = -np.inf
            cand = buf[pred] + log_pred  # (n, 5)
            best = cand.max(axis=1)
            tie = cand >= best[:, None] - TIE_TOL
            back[t] = np.where(tie & ~no_pred, pred, n).min(axis=1)
            if np.isfinite(best).any():
                d = best + log_like[t]
            else:  # nothing survives the move: the filter's reset, then this reading
                d = _log(evidences[t].uniform()) + log_like[t]
                restart[t] = True
                resets += 1
        m = d.max()
        if not np.isfinite(m):
            # Impossible evidence: restart from the exact filter's reset (no link backwards).
            d = _log(evidences[t].uniform())
            m = d.max()
            restart[t] = True
            resets += 1
        offset += m
        delta[t] = d - m
    last = delta[alive - 1]
    caught_at = _capture_cell(evidences, alive) if capture else None
    if caught_at is not None:
        last = last + _log(_capture_factor(table, caught_at))
        if not np.isfinite(last.max()):
            last = delta[alive - 1]
    cell = _lowest_best(last)
    log_prob = float(offset + last[cell])
    path[alive - 1] = cell
    for t in range(alive - 1, 0, -1):
        cell = _lowest_best(delta[t - 1]) if restart[t] else int(back[t, cell])
        path[t - 1] = cell
    return Explanation(path, log_prob, alive, resets)


def _check_ghosts(world: World, evidences: Sequence[Evidence]) -> None:
    """``ValueError`` unless every turn's evidence is about the world's ghosts."""
    bad = [ev.num_ghosts for ev in evidences if ev.num_ghosts != world.num_ghosts]
    if bad:
        raise ValueError(f"evidence about {bad[0]} ghost(s) for a world of {world.num_ghosts}")


def smooth_game(world: World, evidences: Sequence[Evidence],
                capture: bool = True) -> GameSmoothing:
    """:func:`forward_backward` for every ghost of ``world`` over a game's evidence.

    Returns ``filtered`` and ``smoothed`` as ``(T, G, n)`` arrays.
    """
    _check_ghosts(world, evidences)
    runs = [forward_backward(m, evidences, g, capture) for g, m in enumerate(world.ghost_models)]
    return GameSmoothing(
        filtered=np.stack([r.filtered for r in runs], axis=1),
        smoothed=np.stack([r.smoothed for r in runs], axis=1),
        resets=tuple(r.resets for r in runs),
    )


def explain_game(world: World, evidences: Sequence[Evidence],
                 capture: bool = True) -> GameExplanation:
    """:func:`viterbi` for every ghost; ``paths`` is ``(T, G)``, -1 once captured."""
    _check_ghosts(world, evidences)
    runs = [viterbi(m, evidences, g, capture) for g, m in enumerate(world.ghost_models)]
    return GameExplanation(
        paths=np.stack([r.path for r in runs], axis=1),
        log_probs=tuple(r.log_prob for r in runs),
        resets=tuple(r.resets for r in runs),
    )
