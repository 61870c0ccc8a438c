"""Pacman's agents: they see Pacman's cell, the evidence and the beliefs, never the ghosts.

- :class:`Agent` -- the interface: ``reset(world, rng)`` per game, ``act(evidence, beliefs)``
  per turn.
- :class:`GreedyAgent` -- the P4 hunter: chase the nearest most-likely ghost cell.
- :class:`StopAgent`, :class:`RandomAgent` -- for tests and baselines.
- :data:`AGENTS` and :func:`make_agent` -- the registry (entry-point group
  ``ghostbusters.agents``), with options as ``name:key=value``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from ghostbusters.evidence import Evidence
from ghostbusters.registry import Registry, build
from ghostbusters.world import World


class Agent(ABC):
    """Chooses Pacman's move (an index into :data:`ghostbusters.board.MOVES`)."""

    name: ClassVar[str]
    #: True only for evaluation bounds that are shown the true ghost cells
    #: (``act_with_truth``); the grader refuses them.
    sees_truth: ClassVar[bool] = False

    def reset(self, world: World, rng: np.random.Generator) -> None:
        """Start a new game in ``world``."""
        self.world = world
        self.board = world.board
        self.rng = rng

    @abstractmethod
    def act(self, evidence: Evidence, beliefs: np.ndarray) -> int:
        """The move for this turn, given what Pacman knows: the evidence and the beliefs."""


class StopAgent(Agent):
    """Never moves."""

    name = "stop"

    def act(self, evidence: Evidence, beliefs: np.ndarray) -> int:
        return 0


class RandomAgent(Agent):
    """A uniformly random legal move, Stop included."""

    name = "random"

    def act(self, evidence: Evidence, beliefs: np.ndarray) -> int:
        legal = np.flatnonzero(self.board.neighbours[evidence.pacman] >= 0)
        return int(legal[self.rng.integers(legal.size)])


_FAR = np.iinfo(np.int32).max  # the distance of a move into a wall


class GreedyAgent(Agent):
    """The P4 greedy hunter.

    For each living ghost take its most likely cell; of those Pacman can reach, pick the
    closest by maze distance (none reachable: Stop), and make the legal move that brings
    Pacman closest to it (ties go to the first move in Stop, North, South, East, West
    order). Maze distances come from the board's breadth-first search, cached per target.
    """

    name = "greedy"

    def act(self, evidence: Evidence, beliefs: np.ndarray) -> int:
        board, here = self.board, evidence.pacman
        living = beliefs.any(axis=1)
        if not living.any():
            return 0
        maze = board.maze_rows(np.argmax(beliefs[living], axis=1))  # (k, n)
        away = maze[:, here]
        nearest = int(np.argmin(away))
        if away[nearest] < 0:  # a target in another region of the board: distance -1
            reachable = away >= 0
            if not reachable.any():
                return 0
            nearest = int(np.argmin(np.where(reachable, away, _FAR)))
        row = maze[nearest]
        nbrs = board.neighbours[here]
        to_target = np.where(nbrs >= 0, row[nbrs], _FAR)
        return int(np.argmin(to_target))


#: The agents by name (entry-point group ``ghostbusters.agents``).
AGENTS = Registry("agent", "ghostbusters.agents")
for _agent in (GreedyAgent, StopAgent, RandomAgent):
    AGENTS.add(_agent)


def make_agent(spec: str) -> Agent:
    """An agent from its registry name and options (``greedy``, ``name:key=value``)."""

    return build(AGENTS, spec, base=Agent)
