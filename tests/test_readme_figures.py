"""The seeded figures docs/inference.md quotes (they were the README's) are the ones the code
produces (re-measured here)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from test_particle import mean_tv  # tests/ is on sys.path (pytest prepends it)

from ghostbusters.inference.particle import ParticleFilter
from ghostbusters.models.ghosts import make_ghost_model
from ghostbusters.models.sensors import make_sensor

README = (Path(__file__).resolve().parent.parent / "docs" / "inference.md").read_text(encoding="utf-8")
TEXT = " ".join(README.split())  # the paragraphs on one line: quotes may wrap anywhere


def _quoted(pattern: str) -> tuple[str, ...]:
    found = re.search(pattern, TEXT)
    assert found, f"docs/inference.md no longer says {pattern!r}"
    return found.groups()


def test_one_over_root_n_figures_and_slope():
    sizes = [100, 300, 1000, 3000, 10_000]
    *values, slope = _quoted(r"falls as 1/√N — ([\d.]+), ([\d.]+), ([\d.]+), ([\d.]+), ([\d.]+) "
                             r"at N = 100, 300, 1k, 3k, 10k \(log-log slope −([\d.]+)\)")
    tv = mean_tv("smallHunt", [make_ghost_model("clockwise")] * 2, make_sensor("sonar"),
                 {n: (lambda n=n: ParticleFilter(particles=n)) for n in sizes}, seeds=range(3))
    measured = [tv[n] for n in sizes]
    for quote, value in zip(values, measured):
        digits = len(quote.split(".")[1])
        assert f"{value:.{digits}f}" == quote, (quote, value)
    fit = np.polyfit(np.log(sizes), np.log(measured), 1)[0]
    assert f"{-fit:.2f}" == slope


@pytest.mark.parametrize("ghosts, sensor, pattern", [
    ("random", "sonar:width=2",
     r"`random`, `sonar:width=2`, seeds 0–5: ([\d.]+) → ([\d.]+), a ratio of ([\d.]+)"),
    ("clockwise", "sonar", r"default clockwise ghosts and sonar \(([\d.]+) → ([\d.]+), ([\d.]+)\)"),
])
def test_optimal_proposal_figures(ghosts, sensor, pattern):
    bootstrap, optimal, ratio = _quoted(pattern)
    tv = mean_tv("smallHunt", [make_ghost_model(ghosts)] * 2, make_sensor(sensor),
                 {"bootstrap": lambda: ParticleFilter(particles=300),
                  "optimal": lambda: ParticleFilter(particles=300, proposal="optimal")},
                 seeds=range(6))
    assert f"{tv['bootstrap']:.3f}" == bootstrap
    assert f"{tv['optimal']:.3f}" == optimal
    assert f"{tv['optimal'] / tv['bootstrap']:.2f}" == ratio


def test_joint_optimal_factor_is_the_tables_own():
    factor, before, after = _quoted(r"cuts the mean error by a factor of ([\d.]+) "
                                    r"\(([\d.]+) → ([\d.]+) at 3,000 particles")
    rows = {m: float(tv) for m, tv in re.findall(r"^\| (joint:3000[^ ]*) \| ([\d.]+) \|", README,
                                                 flags=re.M)}
    assert rows["joint:3000"] == float(before)
    assert rows["joint:3000,proposal=optimal"] == float(after)
    assert f"{float(before) / float(after):.1f}" == factor
