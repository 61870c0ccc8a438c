"""The native vector environment of ``Hunt-v0``: ``B`` games stepped as arrays.

- :class:`HuntVectorEnv` -- ``gym.make_vec("ghostbusters/Hunt-v0", num_envs=B,
  vectorization_mode="vector_entry_point")``: the batch of ``B`` games of
  :class:`~ghostbusters.game.rules.Hunts` (the one home of the turn rules) behind Gymnasium's
  vector API, with its default (next-step) autoreset.

What "exactly the single env's games" means
-------------------------------------------
Game ``b`` of the batch, reset with seed ``s_b``, is bit for bit the game that
``HuntEnv.reset(seed=s_b)`` (and ``ghostbusters run --seed s_b``) plays for the same moves: the
same observations, rewards, ``terminated`` and ``truncated``, and after an autoreset the same
next game (its seed drawn from the game's own seeding generator, as ``HuntEnv.reset()`` does).
Both are :class:`~ghostbusters.game.rules.Hunts`: the single env a batch of one, this a batch
of ``B`` reading each game's world stream ahead (:class:`~ghostbusters.game.draws.UniformBuffer`)
with the batch back ends of the models' draws. A test steps the vector env beside Gymnasium's
``SyncVectorEnv`` of single envs and compares every array.

``reset(seed=s)`` seeds game ``b`` with ``s + b`` (Gymnasium's convention); a list gives each
its own. The ``info`` dict is empty (speed); a game's score is the sum of its rewards.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ghostbusters.board import Board
from ghostbusters.envs.hunt import (
    MAX_MOVES,
    captured_code,
    gym,
    hunt_observation_space,
    make_world,
    next_game_seed,
    spaces,
)
from ghostbusters.errors import GhostbustersError
from ghostbusters.game.draws import UniformBuffer
from ghostbusters.game.rules import Hunts, world_stream
from ghostbusters.models.ghosts import GhostModel
from ghostbusters.models.sensors import Sensor

AutoresetMode = gym.vector.AutoresetMode


class HuntVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` hunts stepped together (see the module docstring).

    Parameters are those of :class:`~ghostbusters.envs.hunt.HuntEnv`, plus ``num_envs`` and
    ``max_episode_steps`` (both truncate: a game ends at ``min(max_moves,
    max_episode_steps)`` moves, as a single env under ``gym.make``'s time limit does), and
    ``block``, how many uniforms each game reads ahead.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, layout: str = "smallHunt", ghosts: str = "clockwise",
                 sensor: str = "sonar", num_ghosts: int | None = None,
                 max_moves: int = MAX_MOVES, max_episode_steps: int | None = None,
                 render_mode: str | None = None, block: int | None = None) -> None:
        if num_envs < 1:
            raise GhostbustersError(f"num_envs must be at least 1, got {num_envs}")
        if render_mode is not None:
            raise GhostbustersError("the vector env does not render; render a single Hunt-v0")
        limit = max_moves if max_episode_steps is None else min(max_moves, max_episode_steps)
        self.world = make_world(layout, ghosts, sensor, num_ghosts, limit)
        board, models, sensor_model = self.world.board, self.world.ghost_models, self.world.sensor
        self.board: Board = board
        self.ghost_models: tuple[GhostModel, ...] = tuple(models)
        self.sensor: Sensor = sensor_model
        self.num_envs = b = int(num_envs)
        self.num_ghosts = g = len(models)
        self.max_moves = self.world.max_moves
        self.render_mode = None
        self.captured_code = captured_code(board, sensor_model)
        self.single_observation_space = hunt_observation_space(board, g, sensor_model)
        self.single_action_space = spaces.Discrete(5)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, b)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, b)

        self._xy = board.xy.astype(np.int64)
        self.hunts = Hunts(self.world, b, UniformBuffer(b, 2 * g, block or 512 * g),
                           no_reading=self.captured_code)
        self.game_seeds: list[int | None] = [None] * b
        self._seeders: list[np.random.Generator | None] = [None] * b
        self._needs_reset = np.zeros(b, dtype=bool)
        #: The games that started afresh in the last ``reset`` or ``step`` (for wrappers).
        self.restarted = np.ones(b, dtype=bool)

    @property
    def pacman(self) -> np.ndarray:
        return self.hunts.pacman

    @property
    def ghosts(self) -> np.ndarray:
        return self.hunts.ghosts

    @property
    def readings(self) -> np.ndarray:
        return self.hunts.readings

    @property
    def turn(self) -> np.ndarray:
        return self.hunts.turn

    # -- the Gymnasium API ------------------------------------------------------------------

    def reset(self, *, seed: int | Sequence[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict[str, np.ndarray], dict]:
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + b for b in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise GhostbustersError(f"{len(seeds)} seeds for {self.num_envs} envs")
        self._start_games(np.arange(self.num_envs), seeds)
        self._needs_reset[:] = False
        self.restarted = np.ones(self.num_envs, dtype=bool)
        return self._observation(), {}

    def step(self, actions: Any) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray,
                                          np.ndarray, dict]:
        actions = np.asarray(actions, dtype=np.int64).reshape(self.num_envs)
        if actions.min() < 0 or actions.max() > 4:
            raise GhostbustersError("actions must be moves 0..4")
        restart = self._needs_reset
        hunts = self.hunts
        hunts.step(actions)
        rewards = hunts.gained.astype(np.float64)
        terminated = hunts.won
        truncated = (hunts.turn >= self.max_moves) & ~terminated
        if restart.any():  # Gymnasium's next-step autoreset: these games start again
            rows = np.flatnonzero(restart)
            self._start_games(rows, [None] * rows.size)
            rewards[rows] = 0.0
            terminated[rows] = False
            truncated[rows] = False
        self._needs_reset = terminated | truncated
        self.restarted = restart
        return self._observation(), rewards, terminated, truncated, {}

    def _start_games(self, rows: np.ndarray, seeds: Sequence[int | None]) -> None:
        """New games in ``rows``: seed ``s`` plays game ``s``; None draws the next game's seed
        from that env's seeding generator, as ``HuntEnv.reset()`` does."""
        generators = []
        for b, seed in zip(rows.tolist(), seeds):
            if seed is not None:
                self._seeders[b] = gym.utils.seeding.np_random(int(seed))[0]
                game_seed = int(seed)
            else:
                seeder = self._seeders[b]
                if seeder is None:
                    seeder = self._seeders[b] = gym.utils.seeding.np_random(None)[0]
                game_seed = next_game_seed(seeder)
            self.game_seeds[b] = game_seed
            generators.append(world_stream(game_seed))
        self.hunts.start(rows, generators)

    def _observation(self) -> dict[str, np.ndarray]:
        return {"pacman": self._xy[self.hunts.pacman], "readings": self.hunts.readings.copy()}
