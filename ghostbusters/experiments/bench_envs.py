"""Benchmarks of the Gymnasium environments, registered with ``ghostbusters bench`` on import.

- ``Hunt-v0 single env`` -- steps per second of ``gym.make("ghostbusters/Hunt-v0")`` (with
  Gymnasium's usual wrappers) on smallHunt, random actions, resets included.
- ``Hunt-v0 vector env`` -- steps per second (games x steps) of the native vector env, 1,024
  games, without and with exact beliefs in the observation (``VectorBeliefObservation``).

Each figure is printed beside the single env's and beside MiniGrid's ``MiniGrid-Empty-8x8-v0``
(random actions, measured the same way in the same run) when ``minigrid`` is installed. The
envs need the ``[gym]`` extra; without it the figures say so.
"""

from __future__ import annotations

import importlib.util
import time
from typing import Any, cast

import numpy as np

from ghostbusters.experiments.bench import benchmark

BATCH = 1024
_measured: dict[str, float] = {}


def _have_gymnasium() -> bool:
    return importlib.util.find_spec("gymnasium") is not None


def _single_env_rate(env: Any, actions: int, quick: bool) -> float:
    """Steps per second of ``env`` under random actions, resets included."""
    steps = 3_000 if quick else 20_000
    moves = np.random.default_rng(0).integers(actions, size=steps).tolist()
    env.reset(seed=0)
    start = time.perf_counter()
    for move in moves:
        _, _, terminated, truncated, _ = env.step(move)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def _hunt_single(quick: bool) -> float:
    if "single" not in _measured:
        import gymnasium as gym

        import ghostbusters.envs  # noqa: F401  (registers the ids)

        _measured["single"] = _single_env_rate(gym.make("ghostbusters/Hunt-v0"), 5, quick)
    return _measured["single"]


def _minigrid(quick: bool) -> float | None:
    if "minigrid" not in _measured:
        if importlib.util.find_spec("minigrid") is None:
            return None
        import gymnasium as gym
        import minigrid  # noqa: F401  (registers its ids)

        env = gym.make("MiniGrid-Empty-8x8-v0")
        moves = cast(gym.spaces.Discrete, env.action_space).n  # MiniGrid's actions
        _measured["minigrid"] = _single_env_rate(env, int(moves), quick)
    return _measured["minigrid"]


def _beside(value: float, quick: bool, single: bool = True) -> str:
    notes = []
    if single:
        rate = _hunt_single(quick)
        notes.append(f"{value / rate:,.0f}x the single env ({rate:,.0f} steps/s)")
    grid = _minigrid(quick)
    notes.append(f"MiniGrid-Empty-8x8-v0 {grid:,.0f} steps/s" if grid is not None
                 else "MiniGrid not installed")
    return "; ".join(notes)


def _vector_rate(beliefs: bool, quick: bool) -> float:
    import gymnasium as gym

    import ghostbusters.envs  # noqa: F401
    from ghostbusters.envs.wrappers import VectorBeliefObservation

    env = gym.make_vec("ghostbusters/Hunt-v0", num_envs=BATCH,
                       vectorization_mode="vector_entry_point")
    if beliefs:
        env = VectorBeliefObservation(env)
    steps = (20 if quick else 100) if beliefs else (100 if quick else 600)
    moves = np.random.default_rng(0).integers(5, size=(steps, BATCH))
    env.reset(seed=0)
    for k in range(min(20, steps)):  # warm: tables built, games under way
        env.step(moves[k])
    start = time.perf_counter()
    for k in range(steps):
        env.step(moves[k])
    return steps * BATCH / (time.perf_counter() - start)


_MISSING = (float("nan"), "needs gymnasium: pip install 'ghostbusters[gym]'")


@benchmark("Hunt-v0 single env, smallHunt, random actions", "steps/s", 20_000, True)
def _bench_single(quick: bool) -> tuple[float, str]:
    if not _have_gymnasium():
        return _MISSING
    value = _hunt_single(quick)
    return value, _beside(value, quick, single=False)


@benchmark(f"Hunt-v0 vector env, B = {BATCH:,}, smallHunt, no beliefs", "steps/s", 2_000_000,
           True)
def _bench_vector(quick: bool) -> tuple[float, str]:
    if not _have_gymnasium():
        return _MISSING
    value = _vector_rate(False, quick)
    return value, _beside(value, quick)


@benchmark(f"Hunt-v0 vector env, B = {BATCH:,}, smallHunt, exact beliefs", "steps/s", 300_000,
           True)
def _bench_vector_beliefs(quick: bool) -> tuple[float, str]:
    if not _have_gymnasium():
        return _MISSING
    value = _vector_rate(True, quick)
    return value, _beside(value, quick)
