"""The game loop: it plays a game and tells its listeners about every turn.

- :class:`TurnEvent` -- one turn as the listeners see it: Pacman's observation and move, the
  captures, the score, Pacman's beliefs, and (for evaluation only) the ghosts' true cells.
- :class:`Listener` -- ``on_start`` / ``on_turn`` / ``on_end`` hooks; displays, recorders and
  comparisons are listeners, so the loop knows none of them.
- :class:`Hunter` -- Pacman: an inference module feeding an agent.
- :class:`GameResult` and :func:`play_game` -- run one seeded game to its end.

The loop knows no display and no inference: it asks ``Hunter`` for a move and tells
listeners what happened.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ghostbusters.board import Board
from ghostbusters.game.agents import Agent
from ghostbusters.game.rules import DEFAULT_MAX_MOVES, Game, Streams, streams
from ghostbusters.inference.base import InferenceModule, Observation
from ghostbusters.models.ghosts import GhostModel
from ghostbusters.models.sensors import Sensor


@dataclass(frozen=True)
class TurnEvent:
    """One turn, after Pacman has taken in its readings.

    Attributes
    ----------
    observation : what Pacman knows now (turn 0 is the start of the game).
    move : the move that led here (``None`` at turn 0).
    captured : the ghosts captured in this turn.
    score : the score so far.
    beliefs : (G, n) Pacman's beliefs after this observation (read-only).
    ghosts : (G,) true ghost cells, ``-1`` when captured -- for evaluation, never for Pacman.
    """

    observation: Observation
    move: int | None
    captured: tuple[int, ...]
    score: int
    beliefs: np.ndarray
    ghosts: np.ndarray


class Listener:
    """Told about a game as it is played. Override what you need."""

    def on_start(self, game: Game, streams: Streams) -> None:
        """Before the first turn; ``game`` is read-only for listeners."""

    def on_turn(self, event: TurnEvent) -> None:
        """After every turn, turn 0 included."""

    def on_end(self, result: GameResult) -> None:
        """When the game is over."""


class Hunter:
    """Pacman: an inference module tracks the ghosts, an agent chooses the move."""

    def __init__(self, inference: InferenceModule, agent: Agent) -> None:
        self.inference = inference
        self.agent = agent

    def start(self, game: Game, rng: Streams) -> None:
        self.inference.initialize(game.board, game.ghost_models, game.sensor, rng.inference)
        self.agent.reset(game.board, rng.agent)

    def update(self, observation: Observation) -> None:
        if observation.turn > 0:
            self.inference.elapse(observation)
        self.inference.observe(observation)

    def act(self, observation: Observation) -> int:
        return self.agent.act(observation, self.inference.beliefs)


@dataclass(frozen=True)
class GameResult:
    """How a game ended."""

    seed: int | None
    won: bool
    score: int
    moves: int
    captured: int
    ghosts: int
    seconds: float
    stats: dict[str, int] = field(default_factory=dict)


def play_game(
    board: Board,
    ghost_models: Sequence[GhostModel],
    sensor: Sensor,
    hunter: Hunter,
    seed: int | None = None,
    max_moves: int = DEFAULT_MAX_MOVES,
    listeners: Sequence[Listener] = (),
) -> GameResult:
    """Play one game to its end and return the result.

    The game is a function of ``seed``: the same seed gives the same game.
    """
    start = time.perf_counter()
    rng = streams(seed)
    game = Game(board, ghost_models, sensor, rng.world, max_moves=max_moves)
    hunter.start(game, rng)
    for listener in listeners:
        listener.on_start(game, rng)
    move: int | None = None
    caught: list[int] = []
    while True:
        observation = game.observation
        hunter.update(observation)
        if listeners:
            event = TurnEvent(
                observation=observation,
                move=move,
                captured=tuple(caught),
                score=game.score,
                beliefs=hunter.inference.beliefs,
                ghosts=game.ghosts.copy(),
            )
            for listener in listeners:
                listener.on_turn(event)
        if game.over:
            break
        move = hunter.act(observation)
        caught = game.step(move)
    result = GameResult(
        seed=seed,
        won=game.won,
        score=game.score,
        moves=game.turn,
        captured=int(game.captured.sum()),
        ghosts=game.num_ghosts,
        seconds=time.perf_counter() - start,
        stats=hunter.inference.stats(),
    )
    for listener in listeners:
        listener.on_end(result)
    return result
