"""The native vector environment of ``Hunt-v0``: ``B`` games stepped as arrays.

- :func:`world_stream` -- a game's world stream, as :func:`~ghostbusters.game.rules.streams`
  makes it.
- :class:`UniformBuffer` -- one numpy ``Generator`` per game, read ahead into a ``(B, K)``
  block of uniforms, so a step takes each game's next numbers with one gather.
- :class:`RowSampler` -- the samplers' draw (first entry of a cumulative row above ``u``
  times its total) for many rows at once.
- :class:`HuntVectorEnv` -- ``gym.make_vec("ghostbusters/Hunt-v0", num_envs=B,
  vectorization_mode="vector_entry_point")``: Pacman's moves, the captures, the ghosts' moves
  and the readings of all ``B`` games at once, with Gymnasium's default (next-step) autoreset.

What "exactly the single env's games" means
-------------------------------------------
Game ``b`` of the batch, reset with seed ``s_b``, is bit for bit the game that
``HuntEnv.reset(seed=s_b)`` (and ``ghostbusters run --seed s_b``) plays for the same moves: the
same observations, rewards, ``terminated`` and ``truncated``, and after an autoreset the same
next game (its seed drawn from the game's own seeding generator, as ``HuntEnv.reset()`` does).
That holds because the batch draws each game's random numbers from that game's own world
stream, the same numbers in the same order as :class:`~ghostbusters.game.rules.Game`: per turn,
one uniform per living ghost for its move (model group by model group, in ghost order), then
one per living ghost for its reading. Each uniform becomes a move or a reading through the
model's own tables (``GhostModel.table(board).cdf`` and ``.succ``, the sensor's cumulative
table) and the same comparison as the single game's sampler, so the vector engine is a batched
``Game.step``, not a second model. Context-dependent ghosts (``dispersing``) are drawn by their
model's ``move_probs`` game by game (correct, not fast). A test steps the vector env beside
Gymnasium's ``SyncVectorEnv`` of single envs and compares every array.

``reset(seed=s)`` seeds game ``b`` with ``s + b`` (Gymnasium's convention); a list gives each
its own. The ``info`` dict is empty (speed); a game's score is the sum of its rewards.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ghostbusters import kernels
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
from ghostbusters.game.rules import CAPTURE_POINTS, TURN_COST
from ghostbusters.models.ghosts import GhostModel
from ghostbusters.models.sensors import Sensor

AutoresetMode = gym.vector.AutoresetMode
#: Boards up to this many cells keep every pair's Manhattan distance (int32, 16 MiB at most).
MANHATTAN_TABLE_CELLS = 2048


def world_stream(seed: int) -> np.random.Generator:
    """``streams(seed).world`` without making the game's other streams (a test holds them equal).

    :func:`~ghostbusters.game.rules.streams` spawns the seed's ``SeedSequence`` into world,
    agent, inference and extras; child ``k`` is ``SeedSequence(seed, spawn_key=(k,))``.
    """
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0,)))


class UniformBuffer:
    """Each game's world stream, read ahead: ``take`` gives every game its next numbers.

    ``take(mask)`` hands game ``b`` as many consecutive uniforms as ``mask[b]`` has True
    entries, in the order of the True entries: exactly the numbers its own
    ``Generator.random`` would give next (a double is one 64-bit draw, so reading ahead in
    blocks changes nothing).
    """

    def __init__(self, size: int, width: int, block: int) -> None:
        self.width = int(width)  # the most numbers one ``take`` gives a game
        self.block = max(int(block), 2 * self.width)
        self.buffer = np.zeros((size, self.block))
        self._flat = self.buffer.reshape(-1)
        self._row_start = np.arange(size) * self.block
        self.cursor = np.zeros(size, dtype=np.int64)
        self.generators: list[np.random.Generator | None] = [None] * size

    def restart(self, b: int, rng: np.random.Generator) -> None:
        """Game ``b`` reads ``rng`` from now on."""
        self.generators[b] = rng
        rng.random(out=self.buffer[b])
        self.cursor[b] = 0

    def take(self, mask: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """(b, k) uniforms for the True entries of ``mask`` (``(b, k)``; junk elsewhere), for
        the games ``rows`` (default: every game, in order)."""
        cursor = self.cursor if rows is None else self.cursor[rows]
        if cursor.max() > self.block - self.width:
            self._refill(np.flatnonzero(self.cursor > self.block - self.width))
            cursor = self.cursor if rows is None else self.cursor[rows]
        rank = np.empty(mask.shape, dtype=np.int64)  # 1, 2, ... along each row's True entries
        running = np.zeros(mask.shape[0], dtype=np.int64)
        for k in range(mask.shape[1]):  # a few ghosts: cheaper than cumsum along short rows
            running += mask[:, k]
            rank[:, k] = running
        start = self._row_start if rows is None else self._row_start[rows]
        u = self._flat[(start + cursor - 1)[:, None] + rank]
        if rows is None:
            self.cursor += running
        else:
            self.cursor[rows] += running
        return u

    def _refill(self, games: np.ndarray) -> None:
        for b in games.tolist():  # about one game in block / width per call
            gen = self.generators[b]
            assert gen is not None
            rest = self.buffer[b, self.cursor[b]:].copy()
            self.buffer[b, : rest.size] = rest
            self.buffer[b, rest.size:] = gen.random(self.block - rest.size)
            self.cursor[b] = 0


class RowSampler:
    """The samplers' draw, ``argmax(cdf[row] > u * cdf[row, -1])``, for many rows at once.

    ``cdf`` is a table of running sums (a ghost model's ``Transition.cdf``, a sensor's
    cumulative table), so each row is non-decreasing. The entries before a row's first
    positive one are 0 and never exceed ``x = u * total``, and the answer is at most the
    row's first entry equal to its total; :meth:`draw` keeps that span of each row (``lo``
    onwards, padded with ``+inf`` to a power of two) and counts its entries ``<= x`` by a
    branchless binary search. The count is the first index whose entry exceeds ``x``: the
    samplers' index, and 0, as theirs, in the one case where no entry exceeds ``x``
    (``u * total`` rounding up to ``total``).
    """

    def __init__(self, cdf: np.ndarray) -> None:
        cdf = np.asarray(cdf, dtype=np.float64)
        self.cdf = np.ascontiguousarray(cdf)
        positive = cdf > 0
        self.lo = np.where(positive.any(axis=1), np.argmax(positive, axis=1), 0)
        hi = np.argmax(cdf >= cdf[:, -1:], axis=1)
        span = int((hi - self.lo).max()) + 1
        self.pad = 1 << span.bit_length()  # > span: at least one +inf per row
        cols = self.lo[:, None] + np.arange(self.pad)[None, :]
        inside = np.take_along_axis(cdf, np.minimum(cols, cdf.shape[1] - 1), axis=1)
        self.window = np.where(cols <= hi[:, None], inside, np.inf).reshape(-1)
        self.total = np.ascontiguousarray(cdf[:, -1])
        self.steps = [self.pad >> (k + 1) for k in range(self.pad.bit_length() - 1)]

    def draw(self, rows: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The drawn column of each of ``rows`` (any shape) for uniforms ``u`` (same shape)."""
        if kernels.ENABLED:
            out = np.empty(rows.size, dtype=np.int64)
            kernels.first_above(self.cdf, np.ascontiguousarray(rows).reshape(-1),
                                np.ascontiguousarray(u, dtype=np.float64).reshape(-1), out)
            return out.reshape(rows.shape)
        total = self.total[rows]
        x = u * total
        base = rows * self.pad - 1
        pos = np.zeros(rows.shape, dtype=np.int64)
        for step in self.steps:
            pos += (self.window[base + pos + step] <= x) * step
        return np.where(x < total, self.lo[rows] + pos, 0)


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

        # The tables the single game samples with, built once per board.
        self._neighbours = board.neighbours
        self._xy = board.xy.astype(np.int64)
        self._sensor = RowSampler(sensor_model._cdf(board))  # the rows Sensor.sample draws from
        self._manhattan = None
        if board.n <= MANHATTAN_TABLE_CELLS:
            self._manhattan = (np.abs(self._xy[:, None, :] - self._xy[None, :, :]).sum(axis=-1)
                               .astype(np.int32).reshape(-1))
        self._starts = np.array(board.ghost_starts[:g], dtype=np.int64)
        groups: dict[int, tuple[GhostModel, list[int]]] = {}
        for k, model in enumerate(models):
            groups.setdefault(id(model), (model, []))[1].append(k)
        # Game draws the ghosts' moves model group by model group: the order of the uniforms.
        self._groups = [(model, np.array(rows)) for model, rows in groups.values()]
        self._draw_order = np.concatenate([rows for _, rows in self._groups])
        self._movers = {id(m): (RowSampler(m.table(board).cdf), m.table(board).succ.reshape(-1))
                        for m, _ in self._groups if not m.uses_context}

        self.uniforms = UniformBuffer(b, 2 * g, block or 512 * g)
        self._compiled = None
        if kernels.ENABLED and len(self._groups) == 1 and not models[0].uses_context:
            table = models[0].table(board)
            self._compiled = (np.ascontiguousarray(table.cdf), np.ascontiguousarray(table.succ),
                              self._sensor.cdf)
        self.pacman = np.full(b, board.pacman_start, dtype=np.int64)
        self.ghosts = np.tile(self._starts, (b, 1))
        self.turn = np.zeros(b, dtype=np.int64)
        self.readings = np.zeros((b, g), dtype=np.int64)
        self.game_seeds: list[int | None] = [None] * b
        self._seeders: list[np.random.Generator | None] = [None] * b
        self._needs_reset = np.zeros(b, dtype=bool)
        #: The games that started afresh in the last ``reset`` or ``step`` (for wrappers).
        self.restarted = np.ones(b, dtype=bool)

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
        self._sense()
        self._needs_reset[:] = False
        self.restarted = np.ones(self.num_envs, dtype=bool)
        return self._observation(), {}

    def step(self, actions: Any) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray,
                                          np.ndarray, dict]:
        actions = np.asarray(actions, dtype=np.int64).reshape(self.num_envs)
        if actions.min() < 0 or actions.max() > 4:
            raise GhostbustersError("actions must be moves 0..4")
        restart = self._needs_reset
        if self._compiled is not None:
            rewards, terminated, truncated = self._compiled_turn(actions)
        else:
            self.turn += 1
            # Pacman moves (a move into a wall is Stop), and catches a ghost on his new cell.
            target = self._neighbours[self.pacman, actions]
            self.pacman = np.where(target >= 0, target, self.pacman)
            caught = self._capture()
            # Every living ghost moves, then Pacman catches those that came to him.
            self._move_ghosts()
            caught += self._capture()
            self._sense()
            living = (self.ghosts >= 0).sum(axis=1)
            rewards = (CAPTURE_POINTS * caught - TURN_COST).astype(np.float64)
            terminated = living == 0
            truncated = (self.turn >= self.max_moves) & ~terminated
        if restart.any():  # Gymnasium's next-step autoreset: these games start again
            rows = np.flatnonzero(restart)
            self._start_games(rows, [None] * rows.size)
            self._sense(rows)
            rewards[rows] = 0.0
            terminated[rows] = False
            truncated[rows] = False
        self._needs_reset = terminated | truncated
        self.restarted = restart
        return self._observation(), rewards, terminated, truncated, {}

    # -- one turn's parts, for all games ------------------------------------------------------

    def _start_games(self, rows: np.ndarray, seeds: Sequence[int | None]) -> None:
        """New games in ``rows``: seed ``s`` plays game ``s``; None draws the next game's seed
        from that env's seeding generator, as ``HuntEnv.reset()`` does."""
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
            self.uniforms.restart(b, world_stream(game_seed))
        self.pacman[rows] = self.board.pacman_start
        self.ghosts[rows] = self._starts
        self.turn[rows] = 0

    def _compiled_turn(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The same turn by :func:`kernels.hunt_step` (one cell-only model): one pass per game;
        returns the rewards, ``terminated`` and ``truncated``."""
        buf = self.uniforms
        if buf.cursor.max() > buf.block - 2 * self.num_ghosts:  # the turn reads up to 2 G each
            buf._refill(np.flatnonzero(buf.cursor > buf.block - 2 * self.num_ghosts))
        move_cdf, succ, sensor_cdf = self._compiled
        b = self.num_envs
        rewards = np.empty(b)
        terminated = np.empty(b, dtype=bool)
        truncated = np.empty(b, dtype=bool)
        kernels.hunt_step(self.pacman, self.ghosts, actions, self._neighbours, buf.buffer,
                          buf.cursor, move_cdf, succ, sensor_cdf, self._sensor.lo, self._xy,
                          self.captured_code, self.readings, self.turn, self.max_moves, rewards,
                          terminated, truncated, CAPTURE_POINTS, TURN_COST)
        return rewards, terminated, truncated

    def _capture(self) -> np.ndarray:
        """Catch the ghosts on Pacman's cell; (B,) how many each game caught."""
        hit = self.ghosts == self.pacman[:, None]  # a captured ghost (-1) is never hit
        self.ghosts = np.where(hit, -1, self.ghosts)
        return hit.sum(axis=1)

    def _move_ghosts(self) -> None:
        before = self.ghosts
        alive = before >= 0
        if len(self._groups) == 1:
            u = self.uniforms.take(alive)
        else:
            u = np.empty(alive.shape)
            u[:, self._draw_order] = self.uniforms.take(alive[:, self._draw_order])
        after = np.empty_like(before)
        whole = len(self._groups) == 1
        for model, rows in self._groups:
            if model.uses_context:
                after[:, rows] = self._move_with_context(model, rows, before, u)
                continue
            living = alive if whole else alive[:, rows]
            cells = np.maximum(before if whole else before[:, rows], 0)
            sampler, succ = self._movers[id(model)]
            # GhostModel.sample's draw from the model's Transition table, for every game.
            moves = sampler.draw(cells, u if whole else u[:, rows])
            after[:, rows] = np.where(living, succ[cells * 5 + moves], -1)
        self.ghosts = after

    def _move_with_context(self, model: GhostModel, rows: np.ndarray, before: np.ndarray,
                           u: np.ndarray) -> np.ndarray:
        """Ghosts whose motion depends on the others: their model, game by game."""
        out = before[:, rows].copy()
        for b in np.flatnonzero((before[:, rows] >= 0).any(axis=1)).tolist():
            living = rows[before[b, rows] >= 0]
            cells = before[b, living]
            others = np.stack([np.delete(before[b], k) for k in living])
            probs = model.move_probs(self.board, cells, int(self.pacman[b]), others)
            cdf = np.cumsum(probs, axis=1)  # as sample_moves does
            moves = np.argmax(cdf > (u[b, living] * cdf[:, -1])[:, None], axis=1)
            nxt = self._neighbours[cells, moves]
            out[b, np.searchsorted(rows, living)] = np.where(nxt >= 0, nxt, cells)
        return out

    def _sense(self, rows: np.ndarray | None = None) -> None:
        """New readings for the living ghosts of the games ``rows`` (default all); a captured
        ghost reads the captured code."""
        ghosts = self.ghosts if rows is None else self.ghosts[rows]
        pacman = self.pacman if rows is None else self.pacman[rows]
        alive = ghosts >= 0
        u = self.uniforms.take(alive, rows)
        cells = np.maximum(ghosts, 0)
        if self._manhattan is not None:
            dist = self._manhattan[(pacman * self.board.n)[:, None] + cells]
        else:
            dist = np.abs(self._xy[cells] - self._xy[pacman][:, None, :]).sum(axis=-1)
        # Sensor.sample's draw from the sensor's own cumulative table, for every game.
        readings = np.where(alive, self._sensor.draw(dist, u), self.captured_code)
        if rows is None:
            self.readings = readings
        else:
            self.readings[rows] = readings

    def _observation(self) -> dict[str, np.ndarray]:
        return {"pacman": self._xy[self.pacman], "readings": self.readings.copy()}
