"""Many games per call: ``B`` hunters playing through one :class:`~ghostbusters.game.rules.Hunts`.

- :func:`play_games` -- play the games of ``seeds`` to their ends, ``B`` at a time, and yield
  each game's :class:`~ghostbusters.game.loop.GameResult` in the order of ``seeds``.
- :class:`ExactSeats`, :class:`ModuleSeats` -- the inference side of a batch: the one exact
  filter over every game at once, or one inference module per game.
- :class:`BatchAgent`, :class:`AgentSeats` -- the agent side: an agent that acts on the whole
  batch (``act_batch``: greedy and the planners), or one agent per game.
- :class:`BatchListener` -- told about every turn of the batch (the batch form of
  :class:`~ghostbusters.game.loop.Listener`): comparisons watch and time the games through it.

Why the results do not depend on the batch
------------------------------------------
Game ``k`` is the game :func:`~ghostbusters.game.loop.play_game` plays for ``seeds[k]``: it
draws from the same streams (:func:`~ghostbusters.game.rules.streams`: its world stream
moves its ghosts and takes its readings, its agent and inference streams go to its own agent
and module), its rules are the same :class:`Hunts` turn, and each batched part is the
per-game part over rows (the exact filter, the greedy agent and the planners), so neither
the batch size nor which games share a batch changes a number. When a game ends its slot takes the next seed.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence

import numpy as np

from ghostbusters.evidence import HuntTurns
from ghostbusters.game.agents import Agent, acts_on_batches, built_in, sealed_view
from ghostbusters.game.draws import UniformBuffer
from ghostbusters.game.loop import GameResult
from ghostbusters.game.rules import Hunts, Streams, streams, world_stream
from ghostbusters.inference.base import InferenceModule
from ghostbusters.inference.exact import ExactFilter, ExactInference
from ghostbusters.tables import frozen_copy
from ghostbusters.world import World

#: Games played at once by default: enough to amortise numpy's per-call cost, few enough
#: that the batch's beliefs stay in cache on the shipped maps.
DEFAULT_BATCH = 256


class ExactSeats:
    """The ``exact`` module of every game of the batch: one :class:`ExactFilter`."""

    def __init__(self, world: World, size: int) -> None:
        self.filter = ExactFilter(world, size)

    def begin(self, rows: np.ndarray, games: list[Streams], turns: HuntTurns) -> None:
        f = self.filter
        f.restart(rows)
        f.resets[rows] = 0
        f.observe(turns.likelihoods(rows), turns.captured[rows],
                  lambda games: turns.reset_rows(rows[games]), rows)

    def update(self, turns: HuntTurns, active: np.ndarray) -> None:
        self.filter.update_hunt(turns, np.zeros(turns.pacman.shape[0], dtype=bool))

    def beliefs(self) -> np.ndarray:
        return self.filter.beliefs

    def rows_beliefs(self, rows: np.ndarray) -> np.ndarray:
        """(R, G, n) the beliefs of the games ``rows``."""
        out: np.ndarray = self.filter.beliefs[rows]
        return out

    def stats(self, b: int) -> dict[str, int]:
        return {"resets": int(self.filter.resets[b])}


class ModuleSeats:
    """One inference module per game, each fed its game's evidence and drawing from its
    game's ``stream`` (default the inference stream; a comparison's watcher: an extra one)."""

    def __init__(self, world: World, size: int, make: Callable[[], InferenceModule],
                 stream: Callable[[Streams], np.random.Generator] | None = None) -> None:
        self.world, self.make = world, make
        self.stream = stream or (lambda s: s.inference)
        self.modules: list[InferenceModule | None] = [None] * size
        self._beliefs: np.ndarray | None = None

    def begin(self, rows: np.ndarray, games: list[Streams], turns: HuntTurns) -> None:
        for b, rng in zip(rows.tolist(), games):
            module = self.modules[b] = self.make()
            module.initialize(self.world, self.stream(rng))
            module.update(turns.game(b))

    def update(self, turns: HuntTurns, active: np.ndarray) -> None:
        for b in np.flatnonzero(active).tolist():
            module = self.modules[b]
            assert module is not None
            module.update(turns.game(b))

    def beliefs(self) -> np.ndarray:
        idle = np.zeros((self.world.num_ghosts, self.world.board.n))
        return np.stack([idle if m is None else m.beliefs for m in self.modules])

    def module_beliefs(self, b: int) -> np.ndarray:
        module = self.modules[b]
        assert module is not None
        return module.beliefs

    def rows_beliefs(self, rows: np.ndarray) -> np.ndarray:
        """(R, G, n) the beliefs of the games ``rows`` (each module's read once)."""
        return np.stack([self.module_beliefs(b) for b in rows.tolist()])

    def stats(self, b: int) -> dict[str, int]:
        module = self.modules[b]
        assert module is not None
        return module.stats()


class BatchAgent:
    """An agent that acts on every game of the batch at once (``act_batch``, or
    ``act_batch_with_truth`` for one that sees the truth): one object serves every game, and
    keeps what it keeps about a game by slot."""

    def __init__(self, agent: Agent, world: World, size: int) -> None:
        self.agent = agent
        self.built_in = built_in(agent)
        agent.start_batch(world, size)

    def begin(self, rows: np.ndarray, games: list[Streams]) -> None:
        self.agent.begin_batch(rows)

    def act(self, hunts: Hunts, turns: HuntTurns, beliefs: Callable[[int], np.ndarray],
            stacked: Callable[[], np.ndarray], active: np.ndarray) -> np.ndarray:
        pacman, shown = hunts.pacman, stacked()
        if not self.built_in:  # a plug-in's batch agent reads frozen copies (see sealed_view)
            pacman, shown, active = frozen_copy(pacman), frozen_copy(shown), active.copy()
        if self.agent.sees_truth:
            return self.agent.act_batch_with_truth(pacman, shown, hunts.ghosts.copy(), active)
        return self.agent.act_batch(pacman, shown, active)


class AgentSeats:
    """One agent per game, each reset with its game's agent stream."""

    def __init__(self, world: World, size: int, make: Callable[[], Agent]) -> None:
        self.world, self.make = world, make
        self.agents: list[Agent | None] = [None] * size

    def begin(self, rows: np.ndarray, games: list[Streams]) -> None:
        for b, rng in zip(rows.tolist(), games):
            agent = self.agents[b] = self.make()
            agent.reset(self.world, rng.agent)

    def act(self, hunts: Hunts, turns: HuntTurns, beliefs: Callable[[int], np.ndarray],
            stacked: Callable[[], np.ndarray], active: np.ndarray) -> np.ndarray:
        moves = np.zeros(hunts.size, dtype=np.int64)
        for b in np.flatnonzero(active).tolist():
            agent = self.agents[b]
            assert agent is not None
            evidence, seen = turns.game(b), beliefs(b)
            if not built_in(agent):
                evidence, seen = sealed_view(evidence, seen)
            if agent.sees_truth:
                moves[b] = agent.act_with_truth(evidence, seen, hunts.ghosts[b].copy())
            else:
                moves[b] = agent.act(evidence, seen)
        return moves


class BatchListener:
    """Told about the games of a batch as they are played (override what you need). ``rows``
    are slots of the batch; ``beliefs(rows)`` gives the hunter's (R, G, n) beliefs of those
    games; ``hunts`` is read-only for listeners."""

    def begin(self, rows: np.ndarray, games: list[Streams], hunts: Hunts, turns: HuntTurns,
              beliefs: Callable[[np.ndarray], np.ndarray]) -> None:
        """New games in ``rows`` (their streams ``games``), after their turn 0."""

    def acted(self, rows: np.ndarray, seconds: float) -> None:
        """The agents chose the moves of the games ``rows`` in ``seconds`` (all of them)."""

    def turn(self, rows: np.ndarray, hunts: Hunts, turns: HuntTurns,
             beliefs: Callable[[np.ndarray], np.ndarray]) -> None:
        """After a turn of the games ``rows`` and the hunter's update (the last turn included)."""

    def end(self, b: int, k: int) -> None:
        """The game in slot ``b``, ``seeds[k]``, is over (before the slot takes another)."""


def play_games(world: World, make_inference: Callable[[], InferenceModule],
               make_agent: Callable[[], Agent], seeds: Sequence[int],
               batch: int = DEFAULT_BATCH,
               listener: BatchListener | None = None) -> Iterator[GameResult]:
    """Play the game of each of ``seeds`` to its end, ``batch`` at a time; yield the results
    in the order of ``seeds``, each as soon as it and those before it are done. ``listener``
    hears every turn of every game (:class:`BatchListener`)."""
    seeds = seeds if isinstance(seeds, range) else list(seeds)  # a range stays lazy (10^7 games)
    if not seeds:
        return
    size = max(1, min(int(batch), len(seeds)))
    g = world.num_ghosts
    hunts = Hunts(world, size, UniformBuffer(size, 2 * g, 512 * g))
    probe = make_inference()
    inference: ExactSeats | ModuleSeats
    if type(probe) is ExactInference:
        inference = ExactSeats(world, size)
    else:
        inference = ModuleSeats(world, size, make_inference)
    agent_probe = make_agent()
    agents: BatchAgent | AgentSeats
    agents = (BatchAgent(agent_probe, world, size) if acts_on_batches(agent_probe)
              else AgentSeats(world, size, make_agent))

    per_game = (isinstance(inference, ModuleSeats) or isinstance(agents, AgentSeats)
                or listener is not None)
    board, sensor = world.board, world.sensor
    slot_game = np.full(size, -1, dtype=np.int64)  # which game each slot plays (-1: none)
    clocks = np.zeros(size)
    done: dict[int, GameResult] = {}
    next_game = 0
    reported = 0

    def turns() -> HuntTurns:
        return HuntTurns(board, sensor, hunts.pacman, hunts.readings, hunts.ghosts < 0,
                         hunts.turn)

    def begin(rows: np.ndarray) -> None:
        nonlocal next_game
        count = min(rows.size, len(seeds) - next_game)
        rows = rows[:count]
        if not count:
            return
        chosen = seeds[next_game:next_game + count]
        slot_game[rows] = np.arange(next_game, next_game + count)
        next_game += count
        # Only a game's own modules and agents read its other streams.
        games = [streams(seed) for seed in chosen] if per_game else []
        hunts.start(rows, [s.world for s in games] if per_game
                    else [world_stream(seed) for seed in chosen])
        now = turns()
        inference.begin(rows, games, now)
        agents.begin(rows, games)
        if listener is not None:
            listener.begin(rows, games, hunts, now, inference.rows_beliefs)
        clocks[rows] = time.perf_counter()

    def beliefs_of(b: int) -> np.ndarray:
        if isinstance(inference, ModuleSeats):
            return inference.module_beliefs(b)
        row: np.ndarray = inference.beliefs()[b]
        return row

    begin(np.arange(size))
    while True:
        active = slot_game >= 0
        ended = np.flatnonzero(active & hunts.over)
        if ended.size:
            stamp = time.perf_counter()
            for b in ended.tolist():
                k = int(slot_game[b])
                done[k] = GameResult(
                    seed=seeds[k], won=bool(hunts.won[b]), score=int(hunts.score[b]),
                    moves=int(hunts.turn[b]), captured=int((hunts.ghosts[b] < 0).sum()),
                    ghosts=g, seconds=stamp - clocks[b], stats=inference.stats(b))
                if listener is not None:
                    listener.end(b, k)
            slot_game[ended] = -1
            while reported in done:
                yield done.pop(reported)
                reported += 1
            if reported == len(seeds):
                return
            begin(ended)
            continue  # a new game may be over at once (no moves allowed)
        if listener is None:
            moves = agents.act(hunts, turns(), beliefs_of, inference.beliefs, active)
            hunts.step(moves)
            inference.update(turns(), active)
            continue
        rows = np.flatnonzero(active)
        start = time.perf_counter()
        moves = agents.act(hunts, turns(), beliefs_of, inference.beliefs, active)
        listener.acted(rows, time.perf_counter() - start)
        hunts.step(moves)
        now = turns()
        inference.update(now, active)
        listener.turn(rows, hunts, now, inference.rows_beliefs)
