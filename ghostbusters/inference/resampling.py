"""Resampling for particle filters: schemes behind one signature, and weight helpers.

The map of this module
----------------------
Every scheme has the signature ``scheme(weights, m, rng) -> indices``: ``weights`` is an
``(N,)`` array of non-negative weights with a positive sum (they need not be normalised),
``m`` the number of offspring, and the result an ``(m,)`` int64 array of indices into
``weights``. Each index ``i`` is drawn ``m * w_i`` times on average (``w`` normalised): every
scheme is unbiased, and a zero weight is never drawn. They differ in their variance.

- :func:`multinomial` -- ``m`` independent draws (the lecture's "draw with replacement").
- :func:`stratified` -- one uniform draw in each of ``m`` equal strata of ``[0, 1)``.
- :func:`systematic` -- one uniform draw shifted across all strata (the default: the lowest
  variance in practice and the cheapest).
- :func:`residual` -- ``floor(m * w_i)`` copies of each index, the remainder multinomial.
- :data:`SCHEMES`, :data:`DEFAULT_SCHEME` and :func:`get_scheme` -- the registry (a
  :class:`~ghostbusters.registry.Registry`, as every kind of plug-in has): a scheme by name,
  or one of your own as ``path/to/file.py:function`` or ``package.module:function``.
- :func:`normalise_log_weights` -- weights from log weights without underflow;
  :func:`log_of_weights` -- the other way, ``-inf`` for a zero weight.
- :func:`effective_sample_size` -- ``(sum w)^2 / sum w^2``, the usual trigger for resampling.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ghostbusters import kernels
from ghostbusters.errors import GhostbustersError
from ghostbusters.registry import Registry
from ghostbusters.values import elide

Scheme = Callable[[np.ndarray, int, np.random.Generator], np.ndarray]


def _cdf(weights: np.ndarray) -> tuple[np.ndarray, float]:
    """The cumulative weights and their total (checked positive and finite)."""
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim != 1 or w.size == 0:
        raise ValueError("weights must be a non-empty 1-D array")
    cdf = np.cumsum(w)
    total = float(cdf[-1])
    if not 0 < total < np.inf:
        raise ValueError("weights must have a positive, finite sum")
    return cdf, total


def counts_to_indices(counts: np.ndarray) -> np.ndarray:
    """Offspring counts per particle to the sorted list of parent indices."""
    return np.repeat(np.arange(counts.size), counts)


def _parents(below: np.ndarray, m: int) -> np.ndarray:
    """Parent of each point ``k`` given ``below[i]`` = the number of points under particle
    ``i``'s cumulative weight: the first ``i`` with ``below[i] > k``, which is
    ``#{i : below[i] <= k}`` as ``below`` never decreases. A zero weight repeats the count
    before it, so it is never first."""
    return np.cumsum(np.bincount(below, minlength=m + 1)[:m])


def _scaled_cdf(weights: np.ndarray, m: int) -> np.ndarray:
    """``m`` times the normalised cumulative weights, exactly ``m`` from the last positive
    weight on (trailing zeros share its cumulative sum), so the last point is always placed."""
    mc, total = _cdf(weights)
    w = np.asarray(weights)
    last = mc.size - 1 if w[-1] > 0 else int(np.flatnonzero(w > 0)[-1])
    mc *= m / total
    mc[last:] = m
    return mc


def _systematic_parents(weights: np.ndarray, m: int, u: float) -> np.ndarray:
    """Parents of the points ``(k + u) / m``: ``#{k : k + u < m c}`` is ``ceil(m c - u)``."""
    mc = _scaled_cdf(weights, m)
    mc -= u
    np.ceil(mc, out=mc)
    return _parents(mc.astype(np.int64), m)


def _stratified_parents(weights: np.ndarray, m: int, u: np.ndarray) -> np.ndarray:
    """Parents of the points ``(k + u_k) / m`` (``u`` has ``m + 1`` entries, the last unused).

    The points below ``c`` are those of every stratum ``k < floor(m c)`` and, in stratum
    ``floor(m c)``, its point if ``u_k < frac(m c)`` (where ``m c = m`` the fraction is 0).
    """
    mc = _scaled_cdf(weights, m)
    below = mc.astype(np.int64)  # floor: mc >= 0
    mc -= below
    below += u[below] < mc
    return _parents(below, m)


def multinomial(weights: np.ndarray, m: int, rng: np.random.Generator) -> np.ndarray:
    """``m`` independent draws with probabilities proportional to ``weights``.

    Returned sorted (the order of the offspring carries no information).
    """
    cdf, total = _cdf(weights)
    u = rng.random(m)
    u.sort()
    u *= total
    # Keep every point strictly below the total, so rounding cannot run off the end.
    np.minimum(u, np.nextafter(total, 0.0), out=u)
    return np.searchsorted(cdf, u, side="right").astype(np.int64)


def stratified(weights: np.ndarray, m: int, rng: np.random.Generator) -> np.ndarray:
    """One independent uniform draw in each stratum ``[k/m, (k+1)/m)``."""
    return _stratified_parents(weights, m, rng.random(m + 1))


def systematic(weights: np.ndarray, m: int, rng: np.random.Generator) -> np.ndarray:
    """The points ``(k + u) / m`` for one uniform ``u``: a single random number per call."""
    u = float(rng.random())
    w = np.asarray(weights)
    if w.ndim == 1 and w.dtype == np.float64 and kernels.worth(w.size + m):
        out = np.empty(m, dtype=np.int64)
        total = kernels.systematic_parents(np.ascontiguousarray(w), m, u, out)
        if not 0 < total < np.inf:
            raise ValueError("weights must have a positive, finite sum")
        return out  # the numpy path's parents, bit for bit (tests/test_resampling.py)
    return _systematic_parents(weights, m, u)


def residual(weights: np.ndarray, m: int, rng: np.random.Generator) -> np.ndarray:
    """``floor(m * w_i)`` copies of each ``i``, then multinomial draws on what is left over."""
    w = np.asarray(weights, dtype=np.float64)
    _cdf(w)  # validates
    scaled = w * (m / w.sum())
    copies = np.floor(scaled).astype(np.int64)
    # Rounding can push the deterministic part past m by a copy; take it back from the largest.
    while (excess := int(copies.sum()) - m) > 0:
        copies[np.argsort(copies)[-excess:]] -= 1
    rest = m - int(copies.sum())
    if rest > 0:
        leftover = np.maximum(scaled - copies, 0.0)
        if not leftover.sum() > 0:  # all mass was placed; draw the rest from the weights
            leftover = w
        copies += np.bincount(multinomial(leftover, rest, rng), minlength=w.size)
    return counts_to_indices(copies)


#: The schemes by name.
SCHEMES = Registry("resampling scheme", "ghostbusters.resampling")
for _scheme in (multinomial, systematic, stratified, residual):
    SCHEMES.add(_scheme)
DEFAULT_SCHEME = "systematic"


def get_scheme(spec: str) -> Scheme:
    """The scheme ``spec`` names: a registered name, ``package.module:function`` or
    ``path/to/file.py:function``, through the one plug-in loader
    (:meth:`~ghostbusters.registry.Registry.resolve`); :class:`GhostbustersError` naming the
    choices otherwise. A scheme takes no options."""
    if not isinstance(spec, str):
        raise SCHEMES.unknown(repr(spec))
    plugin = SCHEMES.resolve(spec)
    if plugin.options or not callable(plugin.obj):
        raise GhostbustersError(f"resampling scheme {elide(spec)!r}: a scheme is a function "
                                "f(weights, m, rng) -> indices and takes no options")
    scheme: Scheme = plugin.obj
    return scheme


def log_of_weights(weights: np.ndarray) -> np.ndarray:
    """``log(weights)``, ``-inf`` where a weight is 0, without numpy's divide-by-zero warning."""
    w = np.asarray(weights, dtype=np.float64)
    return np.log(w, out=np.full(w.shape, -np.inf), where=w > 0)


def normalise_log_weights(log_weights: np.ndarray) -> tuple[np.ndarray, float]:
    """Normalised weights from log weights, and the log of their total.

    The largest log weight is subtracted before exponentiating, so weights never all
    underflow. When every log weight is ``-inf`` (or NaN) the weights are all zero and the
    log total is ``-inf``: the caller decides how to recover.
    """
    lw = np.asarray(log_weights, dtype=np.float64)
    finite = np.isfinite(lw)
    if not finite.any():
        return np.zeros(lw.shape), -np.inf
    top = lw[finite].max()
    w = np.where(finite, np.exp(np.where(finite, lw, top) - top), 0.0)
    total = w.sum()
    return w / total, float(top + np.log(total))


def effective_sample_size(weights: np.ndarray) -> float:
    """``(sum w)^2 / sum w^2``: ``N`` for equal weights, 1 when one particle holds everything."""
    w = np.asarray(weights, dtype=np.float64)
    sq = float(np.dot(w, w))
    return float(w.sum()) ** 2 / sq if sq > 0 else 0.0
