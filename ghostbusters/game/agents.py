"""Pacman's agents: they see Pacman's cell, the readings and the beliefs, never the ghosts.

- :class:`Agent` -- the interface: ``reset`` per game, ``act`` per turn. An agent whose class
  says ``sees_truth = True`` (only ``clairvoyant``, an evaluation bound) is asked through
  ``act_with_truth`` instead, with the true ghost cells in a separate argument; the game loop
  is the only caller that has them, and :func:`make_agent` refuses such agents unless asked
  (``allow_truth=True``), so the grader never gets one.
- :class:`GreedyAgent` -- the P4 hunter: chase the nearest most-likely ghost cell.
- :class:`StopAgent`, :class:`RandomAgent` -- for tests and baselines.
- The planners live in their own modules: :mod:`ghostbusters.game.planners` (``planner``,
  ``lookahead``) and :mod:`ghostbusters.game.clairvoyant`.
- :data:`AGENTS` and :func:`make_agent` -- the registry, with options as
  ``name:key=value,...`` (``planner:horizon=2``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from ghostbusters.board import Board
from ghostbusters.errors import GhostbustersError
from ghostbusters.inference.base import Observation
from ghostbusters.models.ghosts import GhostModel, parse_spec
from ghostbusters.models.sensors import Sensor


class Agent(ABC):
    """Chooses Pacman's move (an index into :data:`ghostbusters.board.MOVES`)."""

    name: ClassVar[str]
    #: True only for evaluation bounds that are told the true ghost cells (``act_with_truth``).
    sees_truth: ClassVar[bool] = False

    def reset(self, board: Board, rng: np.random.Generator,
              ghost_models: Sequence[GhostModel] = (), sensor: Sensor | None = None) -> None:
        """Start a new game on ``board`` with ghosts that move by ``ghost_models``, read by
        ``sensor`` (the world's models, which planners use; simple agents ignore them)."""
        self.board = board
        self.rng = rng
        self.ghost_models = tuple(ghost_models)
        self.sensor = sensor

    @abstractmethod
    def act(self, observation: Observation, beliefs: np.ndarray) -> int:
        """The move for this turn, given what Pacman knows: his cell, readings, beliefs."""

    def act_with_truth(self, observation: Observation, beliefs: np.ndarray,
                       ghosts: np.ndarray) -> int:
        """The move of an agent with ``sees_truth``: ``ghosts`` (G,) are the true cells (-1:
        captured). Only the game loop calls this, and only for such agents."""
        raise NotImplementedError(f"agent {self.name!r} does not see the true ghost cells")


class StopAgent(Agent):
    """Never moves."""

    name = "stop"

    def act(self, observation: Observation, beliefs: np.ndarray) -> int:
        return 0


class RandomAgent(Agent):
    """A uniformly random legal move, Stop included."""

    name = "random"

    def act(self, observation: Observation, beliefs: np.ndarray) -> int:
        legal = np.flatnonzero(self.board.neighbours[observation.pacman] >= 0)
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

    def act(self, observation: Observation, beliefs: np.ndarray) -> int:
        board, here = self.board, observation.pacman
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


# The planners subclass Agent, so they are imported once it exists.
from ghostbusters.game.clairvoyant import ClairvoyantAgent  # noqa: E402
from ghostbusters.game.planners import LookaheadAgent, PlannerAgent  # noqa: E402

AGENTS: dict[str, type[Agent]] = {a.name: a for a in (
    GreedyAgent, PlannerAgent, LookaheadAgent, ClairvoyantAgent, StopAgent, RandomAgent)}


def make_agent(spec: str, *, allow_truth: bool = False) -> Agent:
    """An agent from ``name`` or ``name:key=value,...`` (e.g. ``lookahead:horizon=3``).

    Agents that see the true ghost cells (``clairvoyant``) are refused unless
    ``allow_truth``: they are bounds for experiments, never players to grade or to compare
    inference with.
    """
    name, params = parse_spec(spec, "agent")
    if name not in AGENTS:
        raise GhostbustersError(f"unknown agent {name!r}; choose from {', '.join(AGENTS)}")
    cls = AGENTS[name]
    if cls.sees_truth and not allow_truth:
        raise GhostbustersError(f"agent {name!r} sees the true ghost cells: it is an evaluation "
                                "bound for 'ghostbusters run' and 'compare --agents', not "
                                "allowed here")
    try:
        return cls(**params)
    except TypeError:
        raise GhostbustersError(f"agent {name!r} takes no parameter "
                                f"{', '.join(params)}") from None
