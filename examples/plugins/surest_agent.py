"""An agent plug-in: chase the ghost Pacman is surest about, not the nearest one.

An agent sees Pacman's evidence and the beliefs, never the ghosts. This one takes the living
ghost whose most likely cell holds the most belief and makes the legal move that brings
Pacman closest to that cell by maze distance:

    ghostbusters run --agent examples/plugins/surest_agent.py:SurestAgent
"""

import numpy as np

from ghostbusters.game.agents import AGENTS, Agent


@AGENTS.add
class SurestAgent(Agent):
    """Chases the most likely cell of the ghost whose belief is most certain."""

    name = "surest"

    def act(self, evidence, beliefs):
        living = np.flatnonzero(beliefs.any(axis=1))
        if living.size == 0:
            return 0
        ghost = living[np.argmax(beliefs[living].max(axis=1))]
        target = int(np.argmax(beliefs[ghost]))
        nbrs = self.board.neighbours[evidence.pacman]
        away = self.board.maze_between(np.array([target]), nbrs)[0]
        away = np.where((nbrs >= 0) & (away >= 0), away, np.iinfo(np.int32).max)
        return int(np.argmin(away))
