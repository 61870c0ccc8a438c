"""Calibrate the statistical tests' bounds over many random streams (run by hand, not in CI).

Each statistical test bounds a random quantity measured on one stream (its seeds). This
script measures the same quantity, with the test's own helper, on many other streams
(disjoint seeds) and prints its mean, sd, range and three estimates of the point one stream
passes with probability 1e-4 on either side: a normal fit, a log-normal fit of its size
(the quantities are skewed) and an exponential fit to its top (or bottom) 5%
(:func:`tail_point`, for tails heavier than the other two). A test's bound lies beyond the
widest of them and beyond every measured stream, and its docstring quotes the numbers.

    PYTHONPATH=. python tests/calibrate.py turn0 400      # quantities (a,b,...), streams
"""

from __future__ import annotations

import functools
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

Z = 3.72  # P(N(0, 1) > 3.72) = 1.0e-4


def _quantities() -> dict:
    import test_agents as ta
    import test_agents_bust as tb
    import test_compare as tcmp
    import test_contract as tc
    import test_joint as tj
    import test_particle as tp

    # Quantities that share a measurement share it (run them together: ``slope,slope-monotone``).
    by_size = functools.lru_cache(maxsize=2)(tp.tv_by_size)
    tracking = functools.lru_cache(maxsize=2)(tj.tracking_tv)
    return {
        "turn0": lambda s: tp.turn0_bias("particle:100", stream=s + 1),
        "slope": lambda s: tp.size_slope(by_size(s + 1)),
        "slope-monotone": lambda s: float(np.diff(by_size(s + 1)).max()),
        "particle-ratio": lambda s: tp.optimal_ratio(s + 1),
        **{f"scheme-{r}": (lambda s, r=r: max(tp.scheme_tvs(r, s + 1).values()))
           for r in ("multinomial", "stratified", "residual")},
        "one-reading-particle": lambda s: tp.one_reading_tv(tp.ParticleFilter, s + 1),
        "one-reading-joint": lambda s: tp.one_reading_tv(tp.JointParticleFilter, s + 1),
        "tracking-joint": lambda s: tracking(s + 1)[0],
        "tracking-independent": lambda s: tracking(s + 1)[1],
        "joint-ratio": lambda s: tj.optimal_ratio(s + 1),
        "deferred": lambda s: max(max(v) for v in tj.deferred_tvs(s + 1)),
        # One game per stream, seeds 10,000 on (the planner's info was tuned on 0-999).
        "small-greedy": lambda s: float(ta._scores("smallHunt", "greedy", [10_000 + s])[0]),
        "small-planner": lambda s: float(ta._scores("smallHunt", "planner", [10_000 + s])[0]),
        **{f"big-{a}": (lambda s, a=a: float(ta._scores("bigHunt", a, [10_000 + s])[0]))
           for a in ("greedy", "planner", "clairvoyant")},
        **{f"advisor-{rule}": (lambda s, rule=rule: float(tb.probes_taken(rule, [10_000 + s])[0]))
           for rule in ("info", "likely")},
        "compare-particle": lambda s: tcmp.error_ratios(tcmp.world.__wrapped__(), "particle", 25,
                                                         1000, 6 * (s + 1000))[1],
        "compare-joint": lambda s: tcmp.error_ratios(tcmp.world.__wrapped__(), "joint", 50, 2000,
                                                      6 * (s + 1000))[1],
        "bust-joint": lambda s: tc.bust_worst_tv("joint:20000", 1000 + s),
        "bust-particle": lambda s: tc.bust_worst_tv("particle:20000", 1000 + s),
        "bust-particle-ghost": lambda s: tc.bust_worst_tv("particle-ghost:20000", 1000 + s),
    }


def summary(values: np.ndarray) -> str:
    """Mean, sd, range and the two one-sided 1e-4 points of ``values``: the wider of a normal
    fit and (for values of one sign) a log-normal fit of their size."""
    mu, sd = values.mean(), values.std(ddof=1)
    lo, hi = mu - Z * sd, mu + Z * sd
    sign = np.sign(values[0])
    if sign and (np.sign(values) == sign).all():
        logs = np.log(np.abs(values))
        a, b = sorted(sign * np.exp(logs.mean() + np.array([-Z, Z]) * logs.std(ddof=1)))
        lo, hi = min(lo, a), max(hi, b)
    return (f"n={values.size} mean={mu:.4g} sd={sd:.3g} min={values.min():.4g} "
            f"max={values.max():.4g} low@1e-4={lo:.4g} high@1e-4={hi:.4g} "
            f"tail-low@1e-4={-tail_point(-values):.4g} tail-high@1e-4={tail_point(values):.4g}")


def tail_point(values: np.ndarray, rate: float = 1e-4, top: float = 0.05) -> float:
    """The ``rate`` upper point of a peaks-over-threshold fit: above the ``1 - top`` quantile
    ``u`` the excesses are taken as exponential with their mean ``beta`` (a generalised
    Pareto tail of shape 0), so ``P(X > x) = top * exp(-(x - u) / beta)``. It follows the
    measured tail where a single outlier makes the normal fits meaningless."""
    u = np.quantile(values, 1 - top)
    beta = (values[values > u] - u).mean()
    return float(u + beta * np.log(top / rate))


def main(argv: list[str]) -> None:
    names, count = argv[0].split(","), int(argv[1])
    quantities = _quantities()
    start = time.time()
    values = {name: [] for name in names}
    for stream in range(count):
        for name in names:
            values[name].append(quantities[name](stream))
    for name in names:
        v = np.array(values[name])
        print(name, summary(v), f"({time.time() - start:.0f} s)", flush=True)
        np.save(f"/tmp/calibration-{name}.npy", v)


if __name__ == "__main__":
    main(sys.argv[1:])
