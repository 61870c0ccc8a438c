"""The game loop: it plays a game and tells its listeners about every turn.

- :class:`TurnEvent` -- one turn as the listeners see it: the turn's evidence and Pacman's move,
  the captures, the score, Pacman's beliefs, and (for evaluation only) the ghosts' true cells.
- :class:`Listener` -- ``on_start`` / ``on_turn`` / ``on_end`` hooks; displays, recorders and
  comparisons are listeners, so the loop knows none of them.
- :class:`Hunter` -- Pacman: an inference module feeding an agent.
- :class:`GameSession` -- one game stepped turn by turn (interactive front ends drive it).
- :class:`GameResult` and :func:`play_game` -- run one seeded game to its end.
- :class:`Watcher` -- a listener that runs another inference module on the same evidence.

The loop knows no display and no inference: it asks ``Hunter`` for a move and tells
listeners what happened.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ghostbusters.evidence import Evidence
from ghostbusters.game.agents import Agent, built_in, sealed_view
from ghostbusters.game.rules import Game, Streams, streams
from ghostbusters.inference.base import InferenceModule
from ghostbusters.world import World


@dataclass(frozen=True)
class TurnEvent:
    """One turn, after Pacman has taken in its readings.

    Attributes
    ----------
    evidence : what Pacman knows now (turn 0 is the start of the game).
    move : the move that led here (``None`` at turn 0).
    captured : the ghosts captured in this turn.
    score : the score so far.
    beliefs : (G, n) Pacman's beliefs after this observation (read-only).
    ghosts : (G,) true ghost cells, ``-1`` when captured -- for evaluation, never for Pacman.
    """

    evidence: Evidence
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

    def start(self, world: World, rng: Streams) -> None:
        self.inference.initialize(world, rng.inference)
        self.agent.reset(world, rng.agent)

    def update(self, evidence: Evidence) -> None:
        self.inference.update(evidence)

    def act(self, evidence: Evidence, ghosts: np.ndarray) -> int:
        """The agent's move; only an agent that ``sees_truth`` (an evaluation bound) is also
        shown the true ghost cells ``ghosts`` (a copy). An agent that is not the package's own
        reads sealed views (:func:`~ghostbusters.game.agents.sealed_view`)."""
        beliefs = self.inference.beliefs
        if not built_in(self.agent):
            evidence, beliefs = sealed_view(evidence, beliefs)
        if getattr(self.agent, "sees_truth", False):
            return self.agent.act_with_truth(evidence, beliefs, ghosts.copy())
        return self.agent.act(evidence, beliefs)


@dataclass(frozen=True)
class GameResult:
    """How a game ended."""

    seed: int | None
    won: bool
    score: int
    moves: int
    captured: int
    ghosts: int
    seconds: float = field(compare=False)  # wall-clock time: not part of the game
    stats: dict[str, int] = field(default_factory=dict)


class GameSession:
    """One game, stepped by its caller: the loop behind :func:`play_game`, and the driver for
    interactive front ends (a person's key press is the ``move`` of :meth:`advance`).

    ``start()`` plays turn 0 (the first readings); each ``advance(move)`` plays one turn, with
    ``move=None`` asking the hunter's agent. Listeners hear every turn either way.
    """

    def __init__(self, world: World, hunter: Hunter, seed: int | None = None,
                 listeners: Sequence[Listener] = ()) -> None:
        self.seed = seed
        self.world = world
        self.hunter = hunter
        self.listeners = list(listeners)
        self.streams = streams(seed)
        self.game = Game(world, self.streams.world)
        self._clock = time.perf_counter()
        self.result: GameResult | None = None

    def start(self) -> TurnEvent:
        self._clock = time.perf_counter()
        self.hunter.start(self.world, self.streams)
        for listener in self.listeners:
            listener.on_start(self.game, self.streams)
        return self._report(None, [])

    @property
    def over(self) -> bool:
        return self.game.over

    def advance(self, move: int | None = None) -> TurnEvent:
        """Play one turn; ``move`` defaults to the agent's choice. Raises if the game is over."""
        if move is None:
            move = self.hunter.act(self.game.evidence, self.game.ghosts)
        caught = self.game.step(move)
        return self._report(move, caught)

    def _report(self, move: int | None, caught: list[int]) -> TurnEvent:
        game = self.game
        evidence = game.evidence
        self.hunter.update(evidence)
        event = TurnEvent(
            evidence=evidence,
            move=move,
            captured=tuple(caught),
            score=game.score,
            beliefs=self.hunter.inference.beliefs,
            ghosts=game.ghosts.copy(),
        )
        for listener in self.listeners:
            listener.on_turn(event)
        if game.over and self.result is None:
            self.result = GameResult(
                seed=self.seed,
                won=game.won,
                score=game.score,
                moves=game.turn,
                captured=int(game.captured.sum()),
                ghosts=game.num_ghosts,
                seconds=time.perf_counter() - self._clock,
                stats=self.hunter.inference.stats(),
            )
            for listener in self.listeners:
                listener.on_end(self.result)
        return event


def play_game(world: World, hunter: Hunter, seed: int | None = None,
              listeners: Sequence[Listener] = ()) -> GameResult:
    """Play one game to its end and return the result.

    The game is a function of ``seed``: the same seed gives the same game.
    """
    session = GameSession(world, hunter, seed, listeners)
    session.start()
    while not session.over:
        session.advance()
    assert session.result is not None
    return session.result


class Watcher(Listener):
    """Runs one more inference module on exactly the evidence Pacman gets.

    It never drives Pacman; comparisons and the display's compare view use it. Watcher ``k``
    draws its randomness from the game's extra stream ``k``, so adding watchers changes
    nothing else in the game.
    """

    def __init__(self, inference: InferenceModule, k: int = 0) -> None:
        self.inference = inference
        self.k = k
        self.last: TurnEvent | None = None

    def on_start(self, game: Game, streams: Streams) -> None:
        self.inference.initialize(game.world, streams.extra(self.k))

    def on_turn(self, event: TurnEvent) -> None:
        self.inference.update(event.evidence)
        self.last = event

    @property
    def beliefs(self) -> np.ndarray:
        return self.inference.beliefs
