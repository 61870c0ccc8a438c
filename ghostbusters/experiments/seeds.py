"""Which seeds choose the tuned parameters, and which seeds report the figures.

A figure measured on the seeds that chose a parameter flatters it (the choice fits that
sample's noise as well as the agent), so the two sets are kept apart, here, in one place:

- :data:`TUNING_SEEDS` (0-999) -- the seeds every tuned parameter was chosen on: the
  planner's ``info=5`` (moves per nat; the best of 0.5-50 on smallHunt and bigHunt), the
  sensing advisor's default ``bust_at=0.5`` (of 0.3, 0.5 and 0.7 it scored best on room),
  and the tolerances of the small seeded tests of the targets in ``tests/test_agents.py``
  and ``tests/test_agents_bust.py`` (seeds 0-29). Tune only here.
- :data:`REPORTING_SEEDS` (100,000-100,999) -- the held-out seeds docs/agents.md's planner and
  advisor tables report (``compare --seed 100000 --games 1000``); no parameter was chosen
  on them. :func:`held_out` gives the first ``games`` of them, as ``tests/test_held_out.py``
  uses.

The game draws every random stream from its seed alone, so any two seeds give independent
worlds; disjoint ranges are all that holding out needs.
"""

from __future__ import annotations

from ghostbusters.errors import GhostbustersError

#: Seeds the tuned parameters were chosen on.
TUNING_SEEDS = range(0, 1000)
#: Held-out seeds that report the figures (disjoint from :data:`TUNING_SEEDS`).
REPORTING_SEEDS = range(100_000, 101_000)


def held_out(games: int) -> range:
    """The first ``games`` reporting seeds (``compare --seed 100000 --games games``)."""
    if not 1 <= games <= len(REPORTING_SEEDS):
        raise GhostbustersError(f"games must be 1..{len(REPORTING_SEEDS)} (got {games})")
    return REPORTING_SEEDS[:games]
