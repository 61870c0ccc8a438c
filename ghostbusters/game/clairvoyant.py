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
from the entry: the game loop hands it the truth through ``act_with_truth`` (a batch of
games through ``act_batch_with_truth``, its one-game move being the batch of one), never
through the evidence; ``make_agent`` refuses it unless ``allow_truth=True``, and the grader
never allows it. On boards too big for the pursuit table it chases the true cells pushed
ahead by the motion model, as ``lookahead`` does with beliefs.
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

    def act_batch(self, pacman: np.ndarray, beliefs: np.ndarray,
                  active: np.ndarray | None = None) -> np.ndarray:
        raise GhostbustersError("agent 'clairvoyant' must be told the true ghost cells "
                                "(the batch calls act_batch_with_truth)")

    def act_with_truth(self, evidence: Evidence, beliefs: np.ndarray,
                       ghosts: np.ndarray) -> int:
        # The batch of one; a hunt's evidence: Pacman's cell, an int.
        pacman = np.array([cast(int, evidence.pacman)])
        return int(self.act_batch_with_truth(pacman, beliefs, np.asarray(ghosts)[None])[0])

    def act_batch_with_truth(self, pacman: np.ndarray, beliefs: np.ndarray, ghosts: np.ndarray,
                             active: np.ndarray | None = None) -> np.ndarray:
        """The planner's moves for beliefs that are a point mass on each true cell (``beliefs``
        are not read); the slots not ``active`` Stop."""
        slots = np.arange(pacman.shape[0]) if active is None else np.flatnonzero(active)
        cells = np.asarray(ghosts)[slots]
        point = np.zeros((*cells.shape, self.board.n))
        games, living = np.nonzero(cells >= 0)
        point[games, living, cells[games, living]] = 1.0
        if slots.size == pacman.shape[0]:
            return self.plan_batch(pacman, point, slots, cells)
        moves = np.zeros(pacman.shape[0], dtype=np.int64)
        moves[slots] = self.plan_batch(pacman[slots], point, slots, cells)
        return moves


# Stated once, on the entry (registered by path in ghostbusters.game.agents); read, not repeated.
ClairvoyantAgent.sees_truth = AGENTS.entry_for(ClairvoyantAgent).sees_truth
