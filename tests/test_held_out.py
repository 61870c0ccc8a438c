"""The README's planner and advisor figures, re-measured small on held-out seeds.

The tuned parameters (the planner's ``info=5``, the advisor's ``bust_at=0.5``) were chosen on
:data:`~ghostbusters.experiments.seeds.TUNING_SEEDS`; these tests play the first reporting
seeds (:func:`~ghostbusters.experiments.seeds.held_out`), which chose nothing. Exact
inference and a fixed seed make every game the same on every run, so each test is an exact
regression check of a seeded figure (it fails only when the program's play changes: its
false-failure rate is 0), and beside the exact value it asks for the direction of the
README's claim on that small sample.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from ghostbusters.errors import GhostbustersError
from ghostbusters.experiments.agent_compare import run_agent_comparison
from ghostbusters.experiments.bust_compare import run_bust_comparison
from ghostbusters.experiments.seeds import REPORTING_SEEDS, TUNING_SEEDS, held_out
from ghostbusters.world import World

README = " ".join((Path(__file__).resolve().parent.parent / "docs" / "agents.md").read_text(
    encoding="utf-8").split())  # the paragraphs on one line: quotes may wrap anywhere


def _quoted(pattern: str) -> tuple[str, ...]:
    found = re.search(pattern, README)
    assert found, f"docs/agents.md no longer says {pattern!r}"
    return found.groups()


def test_the_reporting_seeds_are_disjoint_from_the_tuning_seeds():
    assert not set(TUNING_SEEDS) & set(REPORTING_SEEDS)
    assert held_out(60) == range(100_000, 100_060)
    for bad in (0, len(REPORTING_SEEDS) + 1):
        with pytest.raises(GhostbustersError, match="games must be"):
            held_out(bad)


def test_the_planner_closes_part_of_the_gap_on_held_out_seeds():
    # README: planner closes 41% of the greedy -> bound gap on smallHunt, random ghosts, on
    # 1,000 held-out seeds (46% on the tuning seeds). 60 held-out seeds, ~5 s of CPU.
    seeds = held_out(60)
    result = run_agent_comparison(World.from_spec("smallHunt", "random"),
                                  ("greedy", "planner", "clairvoyant"), len(seeds),
                                  seed=seeds.start)
    greedy, planner, bound = result.agents
    assert all(a.win_rate == 1 for a in result.agents)  # so score = 800 - moves to capture
    assert [sum(result.scores[a.spec]) for a in result.agents] == [45376, 45938, 46537]
    assert planner.capture_moves == pytest.approx(800 - 45938 / 60)
    assert planner.gap_closed == pytest.approx((45938 - 45376) / (46537 - 45376))  # 48%
    # The claim's direction: planner above greedy with the paired 95% interval clear of 0,
    # below the bound, and the gap wider than both intervals.
    assert planner.vs_baseline - planner.vs_baseline_ci95 > 0
    assert 0 < planner.gap_closed < 1 and result.gap_resolved
    # Per game: the planner beats greedy in 41 of 60, and the bound in 8 of 60.
    assert (round(planner.beats_baseline * 60), round(planner.ties_baseline * 60),
            round(planner.loses_to_baseline * 60)) == (41, 5, 14)
    assert (round(planner.beats_bound * 60), round(planner.ties_bound * 60),
            round(planner.loses_to_bound * 60)) == (8, 4, 48)
    assert greedy.gap_closed == 0 and bound.gap_closed == 1
    assert _quoted(r"on the first 60 \(smallHunt, random ghosts\) the planner closes (\d+)% of "
                   r"the gap and scores above greedy in (\d+) games of 60 and above the bound "
                   r"in (\d+)") == (f"{planner.gap_closed:.0%}"[:-1], "41", "8")


def test_the_sensing_advisor_saves_probes_on_held_out_seeds():
    # README: 78% fewer probes than probing the most likely cell at bust_at=0.5 on room
    # (2 clockwise ghosts), re-measured on held-out seeds; the target is >= 30%. 30 seeds.
    seeds = held_out(30)
    result = run_bust_comparison(World.from_spec("room", "clockwise", "colour"), len(seeds),
                                 seed=seeds.start, bust_at=(0.5,))
    info, likely = result.rows
    assert (info.probe, likely.probe) == ("info", "likely")
    assert info.finished == likely.finished == 1
    assert round(info.mean_probes * 30) == 379 and round(likely.mean_probes * 30) == 1961
    assert info.probes_saved == pytest.approx(1 - 379 / 1961)  # 81%
    assert info.mean_probes + info.probes_ci95 < 0.7 * (likely.mean_probes - likely.probes_ci95)
    assert _quoted(r"On the first 30 held-out seeds \(`tests/test_held_out.py`, an exact seeded "
                   r"regression check\) it takes (\d+)% fewer probes") == (
        f"{info.probes_saved:.0%}"[:-1],)
