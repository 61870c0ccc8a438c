"""Gymnasium environments of the hunt and of bust mode (the optional ``[gym]`` extra).

- :mod:`ghostbusters.envs.hunt` -- ``ghostbusters/Hunt-v0``: one game of ``ghostbusters run``,
  Pacman's moves as actions, the readings as observations.
- :mod:`ghostbusters.envs.vector` -- the native vector environment of ``Hunt-v0`` (``B`` games
  stepped as arrays), made by ``gym.make_vec(..., vectorization_mode="vector_entry_point")``.
- :mod:`ghostbusters.envs.bust` -- ``ghostbusters/Bust-v0``: the lecture's sensing game.
- :mod:`ghostbusters.envs.wrappers` -- ``BeliefObservation`` (single and vector) and
  ``FullyObservable``.
- :func:`register_envs` -- puts the ids in Gymnasium's registry; it runs when this package is
  imported, and is also the ``gymnasium.envs`` entry point (Gymnasium 1.x no longer loads that
  group by itself: ``import ghostbusters.envs`` first, or use the id
  ``"ghostbusters.envs:ghostbusters/Hunt-v0"``).
"""

from __future__ import annotations

from ghostbusters.envs.hunt import MAX_MOVES, load_gymnasium

HUNT_ID = "ghostbusters/Hunt-v0"
BUST_ID = "ghostbusters/Bust-v0"


def register_envs() -> None:
    """Register ``ghostbusters/Hunt-v0`` and ``ghostbusters/Bust-v0`` (once)."""
    gym = load_gymnasium()
    if HUNT_ID not in gym.registry:
        gym.register(
            id=HUNT_ID,
            entry_point="ghostbusters.envs.hunt:HuntEnv",
            vector_entry_point="ghostbusters.envs.vector:HuntVectorEnv",
            max_episode_steps=MAX_MOVES,
        )
    if BUST_ID not in gym.registry:
        gym.register(id=BUST_ID, entry_point="ghostbusters.envs.bust:BustEnv",
                     max_episode_steps=MAX_MOVES)


register_envs()
