"""Wrappers of the hunt: beliefs in the observation, and the truth for debugging.

- :class:`BeliefObservation` -- adds ``"beliefs"``, an inference module's ``(G, n)`` beliefs
  (``inference="exact"``, ``"particle:300"``, any spec ``make_inference`` takes) or their
  ``(G, H, W)`` image, to ``Hunt-v0``'s observation. The module sees exactly what the
  hunter of ``ghostbusters run`` sees, with the game's inference stream, so its beliefs are
  the ones ``run`` computes for the same seed and moves.
- :class:`VectorBeliefObservation` -- the same for the native vector env, exact beliefs
  ``(B, G, n)`` for every game in one batched forward step: the one exact filter,
  :class:`~ghostbusters.inference.exact.ExactFilter`, of which ``exact`` is the batch of one.
- :class:`FullyObservable` -- adds ``"ghosts"``, the ghosts' true ``(x, y)`` (``(W, H)`` once
  captured). For debugging and for checking a learner; it is not the game.

The single-env wrappers record their arguments (``gymnasium.utils.RecordConstructorArgs``),
so a wrapped env's ``spec`` rebuilds it: ``gym.make(env.spec)``, ``check_env`` and
``gym.make_vec(..., wrappers=[...])`` in the ``sync`` and ``async`` modes. The native
``vector_entry_point`` mode takes no single-env wrappers (Gymnasium refuses them): wrap the
vector env in :class:`VectorBeliefObservation` instead.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ghostbusters.envs.hunt import HuntEnv, gym, spaces
from ghostbusters.envs.vector import HuntVectorEnv
from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import NO_READING, HuntTurns
from ghostbusters.inference.exact import ExactFilter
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


class BeliefObservation(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """``Hunt-v0`` with ``observation["beliefs"]`` (see the module docstring).

    Parameters
    ----------
    env : a ``Hunt-v0`` env (wrapped or not).
    inference : an inference spec; ``"exact"`` by default.
    image : give the beliefs as ``(G, H, W)`` images instead of ``(G, n)``.
    """

    def __init__(self, env: Any, inference: str = "exact", image: bool = False) -> None:
        # Recorded first, as Gymnasium's own wrappers do: the env's spec then lists this
        # wrapper with its arguments, and gym.make(spec) / make_vec(spec) rebuild it.
        gym.utils.RecordConstructorArgs.__init__(self, inference=inference, image=image)
        gym.Wrapper.__init__(self, env)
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
        self.module.update(game.evidence)
        return self._add(obs), info

    def step(self, action: int) -> tuple[dict, float, bool, bool, dict]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        evidence = self.env.unwrapped.game.evidence  # what Hunter.update gets
        self.module.update(evidence)
        return self._add(obs), reward, terminated, truncated, info

    def _add(self, obs: dict) -> dict:
        beliefs = np.array(self.module.beliefs, dtype=np.float64)
        self.env.unwrapped.shown_beliefs = beliefs
        if self.image:
            beliefs = belief_image(self.env.unwrapped.board, beliefs)
        return {**obs, "beliefs": beliefs}


class FullyObservable(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """``Hunt-v0`` with ``observation["ghosts"]``: each ghost's true ``(x, y)``, ``(W, H)``
    once it is captured. For debugging: a hunter that sees this is not playing the game."""

    def __init__(self, env: Any) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)  # rebuildable from the spec, as above
        gym.ObservationWrapper.__init__(self, env)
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


class VectorBeliefObservation(gym.vector.VectorWrapper):
    """The native vector env with ``observation["beliefs"]``: exact ``(B, G, n)`` beliefs
    (or ``(B, G, H, W)`` images), equal to ``BeliefObservation(inference="exact")``'s."""

    def __init__(self, env: Any, image: bool = False) -> None:
        super().__init__(env)
        if not isinstance(env.unwrapped, HuntVectorEnv):
            raise GhostbustersError("VectorBeliefObservation wraps the native Hunt-v0 vector env")
        self.hunt = env.unwrapped
        self.image = bool(image)
        self.filter = ExactFilter(self.hunt.world, self.hunt.num_envs)
        single = _belief_space(self.hunt, self.image)
        self.single_observation_space = spaces.Dict(
            {**self.hunt.single_observation_space.spaces, "beliefs": single})
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space,
                                                              self.hunt.num_envs)

    def reset(self, *, seed: Any = None, options: dict[str, Any] | None = None) -> tuple[dict, dict]:
        obs, info = self.env.reset(seed=seed, options=options)
        self.filter.update_hunt(self._turns(), np.ones(self.hunt.num_envs, dtype=bool))
        return self._add(obs), info

    def step(self, actions: Any) -> tuple[dict, np.ndarray, np.ndarray, np.ndarray, dict]:
        obs, rewards, terminated, truncated, info = self.env.step(actions)
        self.filter.update_hunt(self._turns(), self.hunt.restarted)
        return self._add(obs), rewards, terminated, truncated, info

    def _turns(self) -> HuntTurns:
        """The turn's evidence of every game, from the env's arrays."""
        hunt = self.hunt
        captured = hunt.readings == hunt.captured_code
        readings = np.where(captured, NO_READING, hunt.readings)
        return HuntTurns(hunt.board, hunt.sensor, hunt.pacman, readings, captured, hunt.turn)

    def _add(self, obs: dict) -> dict:
        beliefs = self.filter.beliefs.copy()
        if self.image:
            beliefs = belief_image(self.hunt.board, beliefs)
        return {**obs, "beliefs": beliefs}
