"""The clairvoyant hunter: an evaluation bound, because it sees what no hunter with readings can.

- :class:`ClairvoyantAgent` (``clairvoyant``) -- told the true ghost cells each turn, it plays
  the solved one-ghost pursuit game (:mod:`ghostbusters.game.pursuit`): it intercepts where
  the ghost's model will take it instead of walking to where it is, and it chooses the ghost
  to chase by the best order of catching them all (``tour=1``, on by default here). It is the
  ``planner`` agent given perfect beliefs (a point mass on each true cell). With one ghost
  its play is optimal; with several the order heuristic is not, so comparisons take the
  better of ``clairvoyant`` and ``clairvoyant:tour=0`` as the bound.

Its registry entry (:data:`~ghostbusters.game.agents.AGENTS`) says ``sees_truth=True`` -- the
command line's help reads it there before this module is imported -- and the class reads it
from the entry: the game loop hands it the truth through ``act_with_truth``
(never through the evidence), ``make_agent`` refuses it unless ``allow_truth=True``, and
the grader never allows it. On boards too big for the pursuit table it chases the true cells
pushed ahead by the motion model, as ``lookahead`` does with beliefs.
"""

from __future__ import annotations

from typing import cast

import numpy as np

from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import Evidence
from ghostbusters.game.agents import AGENTS
from ghostbusters.game.planners import PlannerAgent


class ClairvoyantAgent(PlannerAgent):
    """Sees the true ghost cells (an evaluation bound; see the module docstring)."""

    name = "clairvoyant"

    def __init__(self, tour: float = 1, horizon: float = 2) -> None:
        super().__init__(tour, horizon, info=0)  # it knows the cells: a reading tells nothing

    def act(self, evidence: Evidence, beliefs: np.ndarray) -> int:
        raise GhostbustersError("agent 'clairvoyant' must be told the true ghost cells "
                                "(the game loop calls act_with_truth)")

    def act_with_truth(self, evidence: Evidence, beliefs: np.ndarray,
                       ghosts: np.ndarray) -> int:
        ghosts = np.asarray(ghosts)
        living = np.flatnonzero(ghosts >= 0)
        point = np.zeros((ghosts.size, self.board.n))
        point[living, ghosts[living]] = 1.0
        return self.plan(cast(int, evidence.pacman), point)  # a hunt's: Pacman's cell, an int


# Stated once, on the entry (registered by path in ghostbusters.game.agents); read, not repeated.
ClairvoyantAgent.sees_truth = AGENTS.entry_for(ClairvoyantAgent).sees_truth
