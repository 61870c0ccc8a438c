"""Benchmarks of the particle filters, registered with ``ghostbusters bench`` on import.

- ``particle update`` -- one elapse + one observe of the ``particle`` filter, halved (one
  ghost, systematic resampling every reading): 5,000 particles on bigHunt and on a
  1000x1000 room (the time must not depend on the board), and 1,000,000 particles.
- ``joint filter update`` -- the same for the ``joint`` filter, 4 clockwise ghosts x 10,000
  particles. (Dispersing ghosts cost more: their moves are computed from the other ghosts'
  cells by the model for every particle.)

Each measurement alternates elapse and observe with readings drawn from a fixed true ghost
cell, so the particles stay in a realistic state (no resets).
"""

from __future__ import annotations

import numpy as np

from ghostbusters.evidence import Evidence
from ghostbusters.experiments.bench import benchmark, time_call
from ghostbusters.inference.joint import JointParticleFilter
from ghostbusters.inference.particle import ParticleFilter
from ghostbusters.world import World


def _update_seconds(module: ParticleFilter | JointParticleFilter, layout: str, ghost: str, ghosts: int,
                    quick: bool) -> float:
    """Seconds per update (half of one elapse + one observe)."""
    world = World.from_spec(layout, ghost, "sonar", num_ghosts=ghosts)
    board, sensor = world.board, world.sensor
    rng = np.random.default_rng(0)
    module.initialize(world, rng)
    pacman = board.pacman_start
    # True cells that the prior covers, so that the readings are possible for the particles
    # (an impossible reading would time a reset instead of an update).
    particles = module.particles  # (G, N) for particle, (N, G) for joint
    truth = particles[:, particles.shape[1] // 3] if isinstance(module, ParticleFilter) \
        else particles[particles.shape[0] // 3]
    truth = np.where(truth == pacman, board.neighbours[pacman].max(), truth)
    readings = sensor.sample(board, truth, pacman, rng)
    obs = Evidence.hunt(board, sensor, 1, pacman, readings, np.zeros(ghosts, dtype=bool))
    module.observe(obs)

    def step() -> None:
        module.elapse(obs)
        module.observe(obs)

    return time_call(step, 0.2 if quick else 1.0) / 2


@benchmark("particle update, 5,000 particles, bigHunt", "µs", 300)
def _bench_particle_big_hunt(quick: bool) -> float:
    return _update_seconds(ParticleFilter(5000), "bigHunt", "clockwise", 1, quick) * 1e6


@benchmark("particle update, 5,000 particles, open:1000x1000", "µs", 300)
def _bench_particle_open(quick: bool) -> float:
    return _update_seconds(ParticleFilter(5000), "open:1000x1000", "clockwise", 1, quick) * 1e6


@benchmark("particle update, 1,000,000 particles, bigHunt", "ms", 8)
def _bench_particle_million(quick: bool) -> float:
    return _update_seconds(ParticleFilter(1_000_000), "bigHunt", "clockwise", 1, quick) * 1e3


@benchmark("joint filter update, 4 ghosts x 10,000, bigHunt", "ms", 5)
def _bench_joint(quick: bool) -> float:
    return _update_seconds(JointParticleFilter(10_000), "bigHunt", "clockwise", 4, quick) * 1e3
