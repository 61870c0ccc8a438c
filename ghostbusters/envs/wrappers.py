"""Wrappers of the hunt: beliefs in the observation, and the truth for debugging.

- :class:`BeliefObservation` -- adds ``"beliefs"``, an inference module's ``(G, n)`` beliefs
  (``inference="exact"``, ``"particle:300"``, any spec ``make_inference`` takes) or their
  ``(G, H, W)`` image, to ``Hunt-v0``'s observation. The module sees exactly what the
  hunter of ``ghostbusters run`` sees, with the game's inference stream, so its beliefs are
  the ones ``run`` computes for the same seed and moves.
- :class:`VectorBeliefObservation` -- the same for the native vector env, exact beliefs
  ``(B, G, n)`` for every game in one batched forward step (:class:`BatchedExact`).
- :class:`BatchedExact` -- the forward algorithm of ``exact`` for ``B`` games at once: the
  models' own ``Transition.elapse_padded`` and sensor table, the same arithmetic as
  :class:`~ghostbusters.inference.exact.ExactInference`.
- :class:`FullyObservable` -- adds ``"ghosts"``, the ghosts' true ``(x, y)`` (``(W, H)`` once
  captured). For debugging and for checking a learner; it is not the game.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ghostbusters import kernels
from ghostbusters.envs.hunt import HuntEnv, gym, spaces
from ghostbusters.envs.vector import HuntVectorEnv
from ghostbusters.errors import GhostbustersError
from ghostbusters.inference.spec import make_inference


def _belief_space(env: Any, image: bool) -> Any:
    board, g = env.board, env.num_ghosts
    shape = (g, board.height, board.width) if image else (g, board.n)
    return spaces.Box(0.0, 1.0, shape=shape, dtype=np.float64)


def belief_image(board: Any, beliefs: np.ndarray) -> np.ndarray:
    """``(..., n)`` beliefs as ``(..., H, W)`` images, row 0 at the top (0 off the cells)."""
    image = np.zeros(beliefs.shape[:-1] + (board.height, board.width))
    image[..., board.height - 1 - board.xy[:, 1], board.xy[:, 0]] = beliefs
    return image


class BeliefObservation(gym.Wrapper):
    """``Hunt-v0`` with ``observation["beliefs"]`` (see the module docstring).

    Parameters
    ----------
    env : a ``Hunt-v0`` env (wrapped or not).
    inference : an inference spec; ``"exact"`` by default.
    image : give the beliefs as ``(G, H, W)`` images instead of ``(G, n)``.
    """

    def __init__(self, env: Any, inference: str = "exact", image: bool = False) -> None:
        super().__init__(env)
        if not isinstance(env.unwrapped, HuntEnv):
            raise GhostbustersError("BeliefObservation wraps ghostbusters/Hunt-v0")
        self.spec_string = inference
        make_inference(inference)  # a bad spec fails here, not at the first reset
        self.image = bool(image)
        self.module: Any = None
        hunt = env.unwrapped
        self.observation_space = spaces.Dict(
            {**hunt.observation_space.spaces, "beliefs": _belief_space(hunt, self.image)}
        )

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict, dict]:
        obs, info = self.env.reset(seed=seed, options=options)
        hunt = self.env.unwrapped
        game = hunt.game
        self.module = make_inference(self.spec_string)
        # As Hunter.start and Hunter.update: the game's world, its inference stream, its evidence.
        self.module.initialize(game.world, hunt.streams.inference)
        self.module.observe(game.evidence)
        return self._add(obs), info

    def step(self, action: int) -> tuple[dict, float, bool, bool, dict]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        evidence = self.env.unwrapped.game.evidence  # what Hunter.update gets
        self.module.elapse(evidence)
        self.module.observe(evidence)
        return self._add(obs), reward, terminated, truncated, info

    def _add(self, obs: dict) -> dict:
        beliefs = np.array(self.module.beliefs, dtype=np.float64)
        self.env.unwrapped.shown_beliefs = beliefs
        if self.image:
            beliefs = belief_image(self.env.unwrapped.board, beliefs)
        return {**obs, "beliefs": beliefs}


class FullyObservable(gym.ObservationWrapper):
    """``Hunt-v0`` with ``observation["ghosts"]``: each ghost's true ``(x, y)``, ``(W, H)``
    once it is captured. For debugging: a hunter that sees this is not playing the game."""

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        hunt = env.unwrapped
        if not isinstance(hunt, HuntEnv):
            raise GhostbustersError("FullyObservable wraps ghostbusters/Hunt-v0")
        board = hunt.board
        self._gone = np.array([board.width, board.height], dtype=np.int64)
        ghosts = spaces.MultiDiscrete(np.tile([board.width + 1, board.height + 1],
                                              (hunt.num_ghosts, 1)))
        self.observation_space = spaces.Dict({**env.observation_space.spaces, "ghosts": ghosts})

    def observation(self, observation: dict) -> dict:
        hunt = self.env.unwrapped
        cells = hunt.game.ghosts
        xy = np.where((cells >= 0)[:, None], hunt.board.xy[np.maximum(cells, 0)], self._gone)
        return {**observation, "ghosts": xy.astype(np.int64)}


class BatchedExact:
    """Exact beliefs of ``B`` games, ``(B, G, n)``, one batched step per turn.

    It is :class:`~ghostbusters.inference.exact.ExactInference` for every game at once: rows
    start uniform; each turn a living ghost's row loses Pacman's new cell, is moved by its
    model's ``Transition.elapse_padded``, renormalised, multiplied by the sensor's
    likelihood of its reading (0 on Pacman's cell) and renormalised; a row with no mass left
    resets to uniform over the cells other than Pacman's (counted in ``resets``); a captured
    ghost's row is 0.
    """

    def __init__(self, env: HuntVectorEnv) -> None:
        board = env.board
        self.board = board
        self.n = n = board.n
        self.num_envs, self.num_ghosts = env.num_envs, env.num_ghosts
        self.code = env.captured_code
        self.sensor_table = env.sensor.table(board)  # (D + 1, R): P(reading | distance)
        self.groups = [(model.table(board), rows) for model, rows in env._groups]
        self.manhattan = env._manhattan
        self.xy = env._xy
        self.padded = np.zeros((self.num_envs, self.num_ghosts, n + 1))
        self.beliefs = self.padded[..., :n]
        self.resets = 0
        self._games = np.arange(self.num_envs)

    def update(self, pacman: np.ndarray, readings: np.ndarray, fresh: np.ndarray) -> None:
        """One turn of every game: games marked ``fresh`` start from the prior and observe,
        the others elapse and observe (one compiled pass when :mod:`kernels` is on)."""
        if kernels.ENABLED and len(self.groups) == 1:
            table = self.groups[0][0]
            self.resets += kernels.exact_update(self.padded, pacman, readings, self.code, fresh,
                                                table.pred, table.pred_probs, self.sensor_table,
                                                self.xy)
            return
        if fresh.all():
            self.restart(self._games)
        elif fresh.any():
            self.elapse(pacman, readings, np.flatnonzero(~fresh))
            self.restart(np.flatnonzero(fresh))
        else:
            self.elapse(pacman, readings)
        self.observe(pacman, readings)

    def restart(self, rows: np.ndarray) -> None:
        """Uniform priors for the games ``rows``."""
        self.beliefs[rows] = 1.0 / self.n

    def _distances(self, pacman: np.ndarray) -> np.ndarray:
        if self.manhattan is not None:
            return self.manhattan.reshape(self.n, self.n)[pacman]
        return np.abs(self.xy[None, :, :] - self.xy[pacman][:, None, :]).sum(axis=-1)

    def _normalise(self, beliefs: np.ndarray, captured: np.ndarray, pacman: np.ndarray) -> None:
        """``exact.normalise`` for every game: rows to sum 1, empty rows reset (and counted)."""
        total = beliefs.sum(axis=-1)
        total[captured] = 1.0
        if not total.min() > 0:  # NaN compares False too
            dead = ~(total > 0)
            games, ghosts = np.nonzero(dead)
            reset = np.ones((games.size, self.n))
            if self.n > 1:
                reset[np.arange(games.size), pacman[games]] = 0.0
            beliefs[games, ghosts] = reset / reset.sum(axis=1, keepdims=True)
            total[dead] = 1.0
            self.resets += int(games.size)
        beliefs /= total[..., None]

    def elapse(self, pacman: np.ndarray, readings: np.ndarray,
               rows: np.ndarray | None = None) -> None:
        """One time step of the games ``rows`` (all when None), Pacman now on ``pacman``."""
        if rows is not None and rows.size == 0:
            return
        padded = self.padded if rows is None else self.padded[rows]
        games = self._games if rows is None else rows
        beliefs = padded[..., : self.n]
        captured = readings[games] == self.code
        beliefs[captured] = 0.0
        # Ruled out before the move: a ghost on Pacman's new cell would have been captured.
        beliefs[np.arange(games.size), :, pacman[games]] = 0.0
        if len(self.groups) == 1:
            table = self.groups[0][0]
            beliefs[:] = table.elapse_padded(padded.reshape(-1, self.n + 1)).reshape(beliefs.shape)
        else:
            for table, ghost_rows in self.groups:
                moved = table.elapse_padded(padded[:, ghost_rows].reshape(-1, self.n + 1))
                beliefs[:, ghost_rows] = moved.reshape(games.size, ghost_rows.size, self.n)
        self._normalise(beliefs, captured, pacman[games])
        if rows is not None:
            self.padded[rows] = padded

    def observe(self, pacman: np.ndarray, readings: np.ndarray) -> None:
        """Every game's readings, taken with Pacman on ``pacman``."""
        beliefs = self.beliefs
        captured = readings == self.code
        beliefs[captured] = 0.0
        dist = self._distances(pacman)  # (B, n)
        like = self.sensor_table[dist[:, None, :], np.where(captured, 0, readings)[:, :, None]]
        like[self._games, :, pacman] = 0.0
        beliefs *= like
        self._normalise(beliefs, captured, pacman)


class VectorBeliefObservation(gym.vector.VectorWrapper):
    """The native vector env with ``observation["beliefs"]``: exact ``(B, G, n)`` beliefs
    (or ``(B, G, H, W)`` images), equal to ``BeliefObservation(inference="exact")``'s."""

    def __init__(self, env: Any, image: bool = False) -> None:
        super().__init__(env)
        if not isinstance(env.unwrapped, HuntVectorEnv):
            raise GhostbustersError("VectorBeliefObservation wraps the native Hunt-v0 vector env")
        self.hunt = env.unwrapped
        self.image = bool(image)
        self.filter = BatchedExact(self.hunt)
        single = _belief_space(self.hunt, self.image)
        self.single_observation_space = spaces.Dict(
            {**self.hunt.single_observation_space.spaces, "beliefs": single})
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space,
                                                              self.hunt.num_envs)

    def reset(self, *, seed: Any = None, options: dict[str, Any] | None = None) -> tuple[dict, dict]:
        obs, info = self.env.reset(seed=seed, options=options)
        hunt = self.hunt
        self.filter.update(hunt.pacman, hunt.readings, np.ones(hunt.num_envs, dtype=bool))
        return self._add(obs), info

    def step(self, actions: Any) -> tuple[dict, np.ndarray, np.ndarray, np.ndarray, dict]:
        obs, rewards, terminated, truncated, info = self.env.step(actions)
        hunt = self.hunt
        self.filter.update(hunt.pacman, hunt.readings, hunt.restarted)
        return self._add(obs), rewards, terminated, truncated, info

    def _add(self, obs: dict) -> dict:
        beliefs = self.filter.beliefs.copy()
        if self.image:
            beliefs = belief_image(self.hunt.board, beliefs)
        return {**obs, "beliefs": beliefs}
