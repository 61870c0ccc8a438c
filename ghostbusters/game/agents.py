"""Pacman's agents: they see Pacman's cell, the evidence and the beliefs, never the ghosts.

- :class:`Agent` -- the interface: ``reset(world, rng)`` per game, ``act(evidence, beliefs)``
  per turn. An agent whose class says ``sees_truth = True`` (only ``clairvoyant``, an
  evaluation bound) is asked through ``act_with_truth`` instead, with the true ghost cells in
  a separate argument; the game loop is the only caller that has them, and
  :func:`make_agent` refuses such agents unless asked (``allow_truth=True``), so the grader
  never gets one.
- The batch form (:mod:`ghostbusters.game.batch` plays many games at once): an agent that
  draws nothing may also act on ``B`` games per call -- ``start_batch(world, B)``, then
  ``begin_batch(slots)`` as games start in slots and ``act_batch(pacman, beliefs, active)``
  (``act_batch_with_truth`` for one that sees the truth) each turn, a game's move the one
  ``act`` would make for it. :func:`acts_on_batches` says whether an agent does (``greedy``,
  ``planner``, ``lookahead``, ``clairvoyant``); others play game by game.
- :func:`built_in` -- whether an agent's class is the package's own. Any other agent (a
  plug-in's, a subclass written outside) is handed :func:`sealed_view` s: sealed evidence and
  frozen copies of the beliefs and of Pacman's cells, so that what it writes reaches no one
  else (the rule :mod:`ghostbusters.inference.guard` keeps for inference modules).
- :class:`GreedyAgent` -- the P4 hunter: chase the nearest most-likely ghost cell.
- :class:`StopAgent`, :class:`RandomAgent` -- for tests and baselines.
- The planners live in their own modules, registered here by name:
  :mod:`ghostbusters.game.planners` (``planner``, ``lookahead``) and
  :mod:`ghostbusters.game.clairvoyant` (``clairvoyant``).
- :data:`AGENTS` and :func:`make_agent` -- the registry (entry-point group
  ``ghostbusters.agents``; ``sees_truth`` is stated once: by a class registered as an object
  (its entry reads it) or by the entry of one registered by path (its class reads it, as
  ``clairvoyant`` does); the tests check the two agree),
  with options as ``name:key=value``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from ghostbusters import kernels
from ghostbusters.board import ALL_PAIRS_LIMIT
from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import Evidence
from ghostbusters.registry import Registry, in_package
from ghostbusters.tables import frozen_copy
from ghostbusters.world import World


class Agent(ABC):
    """Chooses Pacman's move (an index into :data:`ghostbusters.board.MOVES`)."""

    name: ClassVar[str]
    #: True only for evaluation bounds that are shown the true ghost cells
    #: (``act_with_truth``); the grader refuses them.
    sees_truth: ClassVar[bool] = False
    #: More (one-game, batch) method pairs whose batch method the batch path calls in place of
    #: the one-game method (a planner's ``plan`` / ``plan_batch``): see :func:`acts_on_batches`.
    batch_pairs: ClassVar[tuple[tuple[str, str], ...]] = ()

    def reset(self, world: World, rng: np.random.Generator) -> None:
        """Start a new game in ``world``."""
        self.world = world
        self.board = world.board
        self.rng = rng

    @abstractmethod
    def act(self, evidence: Evidence, beliefs: np.ndarray) -> int:
        """The move for this turn, given what Pacman knows: the evidence and the beliefs."""

    def act_with_truth(self, evidence: Evidence, beliefs: np.ndarray,
                       ghosts: np.ndarray) -> int:
        """The move of an agent with ``sees_truth``: ``ghosts`` (G,) are the true cells (-1:
        captured). Only the game loop calls this, and only for such agents."""
        raise NotImplementedError(f"agent {self.name!r} does not see the true ghost cells")

    def start_batch(self, world: World, size: int) -> None:
        """Play ``size`` games of ``world`` at once, in slots ``0..size-1`` (only for an
        agent that :func:`acts_on_batches`: it draws nothing, so it gets no stream)."""
        self.reset(world, np.random.default_rng(0))  # never read

    def begin_batch(self, slots: np.ndarray) -> None:  # noqa: B027 -- most keep nothing
        """New games start in ``slots``: forget what was kept about the games there before."""

    def act_batch(self, pacman: np.ndarray, beliefs: np.ndarray,
                  active: np.ndarray | None = None) -> np.ndarray:
        """(B,) the moves of the batch's games: Pacman on ``pacman`` (B,), beliefs
        (B, G, n); only the ``active`` (B,) games (default all) need a move. Game ``b``'s
        move is the one :meth:`act` makes for it alone."""
        raise NotImplementedError(f"agent {self.name!r} plays game by game")

    def act_batch_with_truth(self, pacman: np.ndarray, beliefs: np.ndarray, ghosts: np.ndarray,
                             active: np.ndarray | None = None) -> np.ndarray:
        """:meth:`act_batch` of an agent with ``sees_truth``: ``ghosts`` (B, G) are the true
        cells (-1: captured); game ``b``'s move is :meth:`act_with_truth`'s."""
        raise NotImplementedError(f"agent {self.name!r} plays game by game")


def built_in(agent: Agent) -> bool:
    """True for an agent whose class is the package's own (plug-in files load under other
    module names): it reads the game's arrays as they are; any other gets sealed views. A
    wrapper (a timer, say) is judged by what it wraps (its ``unwrapped``)."""
    return in_package(type(getattr(agent, "unwrapped", agent)))


def sealed_view(evidence: Evidence, beliefs: np.ndarray) -> tuple[Evidence, np.ndarray]:
    """What an agent that is not :func:`built_in` is handed: the evidence sealed (a frozen
    copy, unless it already is one) and a frozen copy of the beliefs. Neither can be made
    writeable again, so the game, the listeners and the other modules read what they would
    read without it."""
    return evidence.sealed(), frozen_copy(np.asarray(beliefs))


def acts_on_batches(agent: Agent) -> bool:
    """True when ``agent`` acts on a batch (:meth:`Agent.act_batch`, or
    :meth:`Agent.act_batch_with_truth` for one that sees the truth): the class that writes its
    one-game move writes the batch's too, or a subclass of it does (a subclass that rewrites
    ``act`` alone plays game by game). The same holds for each of its :attr:`Agent.batch_pairs`
    (a planner that rewrites ``plan`` alone plays game by game)."""
    one, many = (("act_with_truth", "act_batch_with_truth") if agent.sees_truth
                 else ("act", "act_batch"))
    mro = type(agent).__mro__

    def writer(name: str) -> int:
        return next((i for i, c in enumerate(mro) if name in c.__dict__), len(mro))

    return writer(many) <= writer(one) < len(mro) and all(
        writer(batch) <= writer(single) for single, batch in agent.batch_pairs)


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
        nbrs = board.neighbours[here]  # nbrs[0] is Pacman's own cell (Stop)
        # From each target to where each move leads (column 0: Pacman's cell; a wall's -1
        # reads some cell, masked below).
        maze = board.maze_between(np.argmax(beliefs[living], axis=1), nbrs)
        away = maze[:, 0]
        nearest = int(np.argmin(away))
        if away[nearest] < 0:  # a target in another region of the board: distance -1
            reachable = away >= 0
            if not reachable.any():
                return 0
            nearest = int(np.argmin(np.where(reachable, away, _FAR)))
        to_target = np.where(nbrs >= 0, maze[nearest], _FAR)
        return int(np.argmin(to_target))

    def act_batch(self, pacman: np.ndarray, beliefs: np.ndarray,
                  active: np.ndarray | None = None) -> np.ndarray:
        """(B,) the moves of ``B`` games at once: Pacman on ``pacman`` (B,), beliefs
        (B, G, n) -- the batch back end of :meth:`act`: game ``b``'s move is ``act``'s for its
        row, held there by a test (the agent keeps no state between turns). Every game gets
        a move, ``active`` or not (cheaper than choosing rows). With the compiled kernels, on
        a board that keeps every pair's maze distance, one compiled pass
        (:func:`kernels.greedy_moves`)."""
        board = self.board
        if kernels.ENABLED and board.n <= ALL_PAIRS_LIMIT:
            moves = np.empty(pacman.shape[0], dtype=np.int64)
            kernels.greedy_moves(beliefs, np.ascontiguousarray(pacman), board.neighbours,
                                 board.all_pairs(), int(_FAR), moves)
            return moves
        nbrs = board.neighbours[pacman]  # (B, 5); column 0 is Pacman's own cell (Stop)
        # From each target to where each move leads (column 0: Pacman's cell; a wall's -1
        # reads some cell, masked below).
        maze = board.maze_between(np.argmax(beliefs, axis=-1), nbrs)  # (B, G, 5)
        # The nearest target Pacman can reach (-1: in another region of the board) of a
        # living ghost, the first such ghost on a tie; none: Stop.
        away = np.where(beliefs.any(axis=-1) & (maze[..., 0] >= 0), maze[..., 0], _FAR)
        nearest = np.argmin(away, axis=1)
        games = np.arange(nearest.shape[0])
        moves = np.argmin(np.where(nbrs >= 0, maze[games, nearest], _FAR), axis=1)
        return np.where(away[games, nearest] < _FAR, moves, 0)


#: The agents by name (entry-point group ``ghostbusters.agents``).
AGENTS = Registry("agent", "ghostbusters.agents", base=Agent)
AGENTS.add(GreedyAgent)
# The planners subclass Agent: registered by import path, loaded when first asked for.
AGENTS.register("planner", "ghostbusters.game.planners:PlannerAgent",
                help="plans in belief space: expected moves to capture, plus what a reading tells")
AGENTS.register("lookahead", "ghostbusters.game.planners:LookaheadAgent",
                help="the expected maze distance to each ghost's belief pushed a few steps ahead")
AGENTS.register("clairvoyant", "ghostbusters.game.clairvoyant:ClairvoyantAgent",
                help="sees the true ghost cells: an evaluation bound, never for grading",
                sees_truth=True)
for _agent in (StopAgent, RandomAgent):
    AGENTS.add(_agent)


def make_agent(spec: str, *, allow_truth: bool = False) -> Agent:
    """An agent from its registry name and options (``greedy``, ``name:key=value``), or from
    ``path/to/file.py:Class[:options]`` / ``package.module:Class[:options]``.

    Agents that see the true ghost cells (``clairvoyant``) are refused unless
    ``allow_truth``: they are bounds for experiments, never players to grade.
    """
    plugin = AGENTS.resolve(spec)
    # The entry says it (for help and choices, before anything is loaded); the class is what
    # the game loop reads: either is enough to refuse.
    if (plugin.entry.sees_truth or plugin.obj.sees_truth) and not allow_truth:
        raise GhostbustersError(f"agent {plugin.name!r} sees the true ghost cells: it is an "
                                "evaluation bound for 'ghostbusters run', 'compare --agents', "
                                "'play' and 'snapshot', not allowed here")
    agent: Agent = plugin.make()
    return agent
