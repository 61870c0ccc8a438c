"""The rules of the hunt: the state of one game and what happens in one turn.

Each turn Pacman moves (Stop, North, South, East or West; never into a wall), then every living
ghost moves by its model, all at once, given where every ghost was. A ghost that shares
Pacman's cell after either move is captured: +200 points, and it leaves the board. Each turn
costs 1 point. Pacman wins when every ghost is captured; after ``max_moves`` turns the game
ends. At the start of every turn (and of the game) Pacman gets one reading per ghost from the
sensor (none for a captured ghost); what that tells him is the turn's
:class:`~ghostbusters.evidence.Evidence`, built by :meth:`Evidence.hunt
<ghostbusters.evidence.Evidence.hunt>` (the rules of evidence live there).

:func:`streams` makes the game's random streams from one seed, so a game is a function of its
seed, and the ghosts' moves do not depend on how much randomness an inference module uses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ghostbusters.evidence import Evidence
from ghostbusters.models.ghosts import GhostModel
from ghostbusters.world import DEFAULT_MAX_MOVES, World

CAPTURE_POINTS = 200
TURN_COST = 1
__all__ = ["CAPTURE_POINTS", "DEFAULT_MAX_MOVES", "TURN_COST", "Game", "Streams", "streams"]


@dataclass(frozen=True)
class Streams:
    """The independent random streams of one game, all from its seed."""

    world: np.random.Generator  # ghost moves and sensor readings
    agent: np.random.Generator
    inference: np.random.Generator
    extras: np.random.SeedSequence

    def extra(self, k: int) -> np.random.Generator:
        """Stream ``k`` for an extra module watching the same game (comparisons)."""
        seq = self.extras
        return np.random.default_rng(
            np.random.SeedSequence(seq.entropy, spawn_key=(*seq.spawn_key, k))
        )


def streams(seed: int | None) -> Streams:
    """The streams of a game: one ``SeedSequence`` from ``seed``, spawned per consumer."""
    world, agent, inference, extras = np.random.SeedSequence(seed).spawn(4)
    return Streams(
        world=np.random.default_rng(world),
        agent=np.random.default_rng(agent),
        inference=np.random.default_rng(inference),
        extras=extras,
    )


class Game:
    """One game's state and rules.

    Attributes
    ----------
    world : the world (board, ghost models, sensor, length).
    pacman : Pacman's cell.
    ghosts : (G,) each ghost's true cell, ``-1`` once captured. Never shown to the agent.
    score, turn : the score so far and the number of moves made.
    evidence : the latest :class:`~ghostbusters.evidence.Evidence` (what Pacman knows now).
    """

    def __init__(self, world: World, rng: np.random.Generator) -> None:
        self.world = world
        self.board = world.board
        self.ghost_models = world.ghost_models
        self.sensor = world.sensor
        self.rng = rng
        self.max_moves = world.max_moves
        self.pacman = self.board.pacman_start
        self.ghosts = np.array(self.board.ghost_starts[: world.num_ghosts], dtype=np.int64)
        self.score = 0
        self.turn = 0
        self._groups = self._group_models()
        self._living = world.num_ghosts
        self.evidence = self._sense()

    def _group_models(self) -> list[tuple[GhostModel, np.ndarray]]:
        """The ghosts that share a model object, moved together."""
        groups: dict[int, tuple[GhostModel, list[int]]] = {}
        for g, model in enumerate(self.ghost_models):
            groups.setdefault(id(model), (model, []))[1].append(g)
        return [(m, np.array(rows)) for m, rows in groups.values()]

    def change_world(self, world: World) -> None:
        """From the next turn on, play in ``world`` (the same board and ghosts): the ghosts move
        by its models and are read by its sensor (the display's live teaching controls)."""
        if world.board is not self.board or world.num_ghosts != self.num_ghosts:
            raise ValueError("change_world keeps the board and the number of ghosts")
        self.world = world
        self.ghost_models = world.ghost_models
        self.sensor = world.sensor
        self.max_moves = world.max_moves
        self._groups = self._group_models()

    @property
    def num_ghosts(self) -> int:
        return len(self.ghost_models)

    @property
    def captured(self) -> np.ndarray:
        return self.ghosts < 0

    @property
    def won(self) -> bool:
        return self._living == 0

    @property
    def over(self) -> bool:
        return self._living == 0 or self.turn >= self.max_moves

    def _sense(self) -> Evidence:
        """The readings at the start of a turn, and what they are evidence of."""
        captured = self.ghosts < 0
        readings = np.full(len(self.ghosts), -1, dtype=np.int64)
        living = ~captured
        if self._living:
            readings[living] = self.sensor.sample(self.board, self.ghosts[living], self.pacman,
                                                  self.rng)
        return Evidence.hunt(self.board, self.sensor, self.turn, self.pacman, readings,
                             captured)

    def _capture(self) -> list[int]:
        hit = self.ghosts == self.pacman
        if not hit.any():
            return []
        caught = np.flatnonzero(hit)
        self.ghosts[caught] = -1
        self._living -= caught.size
        self.score += CAPTURE_POINTS * int(caught.size)
        return caught.tolist()

    def _move_ghosts(self) -> None:
        before = self.ghosts.copy()
        for model, rows in self._groups:
            if self._living < len(before):
                rows = rows[before[rows] >= 0]
            if not rows.size:
                continue
            others = None
            if model.uses_context:
                # Each ghost sees where every other ghost was before this move.
                others = np.stack([np.delete(before, g) for g in rows])
            self.ghosts[rows] = model.sample(self.board, before[rows], self.rng, self.pacman, others)

    def step(self, move: int) -> list[int]:
        """Play one turn with Pacman's ``move``; returns the ghosts captured in it.

        Raises ``ValueError`` for an illegal move or a game that is over.
        """
        if self.over:
            raise ValueError("the game is over")
        target = int(self.board.neighbours[self.pacman, move]) if 0 <= move < 5 else -1
        if target < 0:
            raise ValueError(f"illegal move {move} from cell {self.pacman}")
        self.pacman = target
        self.turn += 1
        self.score -= TURN_COST
        caught = self._capture()
        self._move_ghosts()
        caught += self._capture()
        self.evidence = self._sense()
        return caught
