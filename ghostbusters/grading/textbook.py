"""The lecture's particle filters, exactly as the student template describes them: what the
grader's ``tv`` bounds are calibrated with (``grade --calibrate``).

A bound must let every correct filter pass, so it is set by the noisiest filter the template
allows: every particle moved by its own independent draw from the ghost model, N particles
drawn with replacement in proportion to their weights (the lectures' resampling), particles
on Pacman's cell dropped and the rest redrawn to N. The project's own filters
(:mod:`ghostbusters.inference.particle`, :mod:`~ghostbusters.inference.joint`) add less noise
(lower-variance resampling and moves), so bounds taken from them fail a textbook filter.

These modules live in the grader only: the worker's stub package does not have them.

- :class:`TextbookParticleFilter` -- one ghost (``GhostInference``; questions q5-q7).
- :class:`TextbookJointFilter` -- every ghost at once, captures conditioned on as the template
  says (``InferenceModule``; q8-q9).
"""

from __future__ import annotations

import numpy as np

from ghostbusters.inference.base import GhostInference, InferenceModule, Observation


def spread(count: int, cells: np.ndarray) -> np.ndarray:
    """``count`` particles spread evenly over ``cells`` (the template's rule)."""
    m = len(cells)
    i = np.arange(count)
    return cells[i % m] if count >= m else cells[(i * m) // count]


def draw(weights: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` indices drawn with replacement in proportion to ``weights`` (sum > 0)."""
    return rng.choice(weights.size, size=count, p=weights / weights.sum())


class TextbookParticleFilter(GhostInference):
    """The lecture's particle filter for one ghost."""

    name = "textbook-particle"

    def __init__(self, particles: int = 300) -> None:
        self.num_particles = int(particles)

    def initialize(self, board, ghost_model, sensor, rng) -> None:  # noqa: ANN001
        super().initialize(board, ghost_model, sensor, rng)
        self.particles = spread(self.num_particles, np.arange(board.n))

    def _respread(self, pacman: int) -> None:
        self.resets += 1
        self.particles = spread(self.num_particles, np.delete(np.arange(self.board.n), pacman))

    def observe(self, reading: int, pacman: int) -> None:
        weights = self.sensor.likelihood(self.board, reading, pacman)[self.particles]
        if weights.sum() <= 0:
            self._respread(pacman)
        else:
            self.particles = self.particles[draw(weights, self.num_particles, self.rng)]

    def elapse(self, pacman: int) -> None:
        kept = self.particles[self.particles != pacman]
        if kept.size == 0:
            self._respread(pacman)
            kept = self.particles
        elif kept.size < self.num_particles:
            kept = kept[self.rng.integers(kept.size, size=self.num_particles)]
        self.particles = self.ghost_model.sample(self.board, kept, self.rng)

    @property
    def belief(self) -> np.ndarray:
        counts = np.bincount(self.particles, minlength=self.board.n)
        return counts / counts.sum()


class TextbookJointFilter(InferenceModule):
    """The lecture's joint (DBN) particle filter; ``-1`` marks a caught ghost."""

    name = "textbook-joint"

    def __init__(self, particles: int = 600) -> None:
        self.num_particles = int(particles)

    def initialize(self, board, ghost_models, sensor, rng) -> None:  # noqa: ANN001
        super().initialize(board, ghost_models, sensor, rng)
        self.particles = rng.integers(board.n, size=(self.num_particles, len(ghost_models)))
        self.caught = np.zeros(len(ghost_models), dtype=bool)

    def observe(self, observation: Observation) -> None:
        p = self.particles
        weights = np.ones(len(p))
        newly = []
        for g, reading in enumerate(observation.readings):
            if reading is None:
                if not self.caught[g]:
                    newly.append(g)
                    foresaw = p[:, g] < 0
                    if foresaw.any():  # else nothing foresaw it: the ghost is summed out
                        weights *= foresaw
                continue
            like = self.sensor.likelihood(self.board, reading, observation.pacman)
            weights *= np.where(p[:, g] >= 0, like[np.maximum(p[:, g], 0)], 0.0)
        self.caught[newly] = True
        if weights.sum() <= 0:
            self.resets += 1
            cells = np.delete(np.arange(self.board.n), observation.pacman)
            p = cells[self.rng.integers(cells.size, size=p.shape)]
        else:
            p = p[draw(weights, self.num_particles, self.rng)]
        p[:, self.caught] = -1
        self.particles = p

    def elapse(self, observation: Observation) -> None:
        pacman = observation.pacman
        before = np.where(self.particles == pacman, -1, self.particles)  # caught by his move
        after = before.copy()
        for g, model in enumerate(self.ghost_models):
            moving = before[:, g] >= 0
            if moving.any():
                others = np.delete(before[moving], g, axis=1)
                after[moving, g] = model.sample(self.board, before[moving, g], self.rng,
                                                pacman, others)
        after[after == pacman] = -1  # landed on Pacman
        self.particles = after

    @property
    def beliefs(self) -> np.ndarray:
        n = self.board.n
        out = np.zeros((self.num_ghosts, n))
        for g in np.flatnonzero(~self.caught):
            cells = self.particles[:, g]
            cells = cells[cells >= 0]
            out[g] = np.bincount(cells, minlength=n) / cells.size if cells.size else 1.0 / n
        return out
