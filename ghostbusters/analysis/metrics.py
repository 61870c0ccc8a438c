"""How far a belief is from the reference and from the truth, for many ghosts at once.

- :func:`tv_distance` -- total-variation distance between two beliefs, row by row.
- :func:`prob_true` -- the probability each belief gives to the ghost's true cell.
- :func:`argmax_hit` -- whether each belief's most likely cell is the true one.
- :func:`percentile` -- a percentile that is 0 (not NaN) for no data, for summaries.

All take ``(..., n)`` belief arrays (one row per ghost, or per ghost per turn) and, where a true
cell is needed, an integer array of the leading shape; nothing loops over cells.
"""

from __future__ import annotations

import numpy as np


def tv_distance(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``0.5 * sum_x |p(x) - q(x)|`` over the last axis.

    Parameters
    ----------
    p, q : (..., n) beliefs whose shapes broadcast (e.g. (M, G, n) against (1, G, n)).

    Returns
    -------
    (...,) distances in [0, 1] for distributions.
    """
    p = np.asarray(p, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    if p.shape[-1:] != q.shape[-1:]:
        raise ValueError(f"beliefs of shapes {p.shape} and {q.shape} cannot be compared")
    return 0.5 * np.abs(p - q).sum(axis=-1)


def _pick(beliefs: np.ndarray, cells: np.ndarray) -> np.ndarray:
    beliefs = np.asarray(beliefs)
    cells = np.asarray(cells, dtype=np.int64)
    if beliefs.shape[:-1] != cells.shape:
        raise ValueError(f"{cells.shape} true cells for beliefs of shape {beliefs.shape}")
    return cells


def prob_true(beliefs: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """The probability each row gives to its true cell.

    Parameters
    ----------
    beliefs : (..., n) beliefs.
    cells : (...,) the true cells (valid indices; leave captured ghosts out beforehand).

    Returns
    -------
    (...,) probabilities.
    """
    cells = _pick(beliefs, cells)
    return np.take_along_axis(np.asarray(beliefs, dtype=np.float64), cells[..., None], -1)[..., 0]


def argmax_hit(beliefs: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Whether each row's most likely cell (the first, on ties) is its true cell.

    Parameters
    ----------
    beliefs : (..., n) beliefs.
    cells : (...,) the true cells.

    Returns
    -------
    (...,) booleans.
    """
    cells = _pick(beliefs, cells)
    return np.argmax(beliefs, axis=-1) == cells


def percentile(values: np.ndarray, q: float) -> float:
    """The ``q``-th percentile of ``values`` (linear interpolation); 0.0 for no values."""
    values = np.asarray(values, dtype=np.float64)
    return float(np.percentile(values, q)) if values.size else 0.0
