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

from collections.abc import Sequence

import numpy as np

from ghostbusters.evidence import Evidence, GhostEvidence
from ghostbusters.inference.base import GhostInference, InferenceModule
from ghostbusters.world import World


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

    def initialize(self, world: World, ghost: int, rng: np.random.Generator) -> None:
        super().initialize(world, ghost, rng)
        self.particles = spread(self.num_particles, np.arange(self.board.n))

    def _respread(self, away_from: Sequence[int]) -> None:
        self.count_reset()
        cells = np.setdiff1d(np.arange(self.board.n), list(away_from))
        self.particles = spread(self.num_particles, cells)

    def observe(self, evidence: GhostEvidence) -> None:
        weights = evidence.likelihood_at(self.particles)
        if weights.sum() <= 0:
            self._respread([] if evidence.pacman is None else [evidence.pacman])
        else:
            self.particles = self.particles[draw(weights, self.num_particles, self.rng)]

    def elapse(self, evidence: GhostEvidence) -> None:
        kept = self.particles[~np.isin(self.particles, list(evidence.ruled_out_before))]
        if kept.size == 0:
            self._respread(evidence.ruled_out_before)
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

    def initialize(self, world: World, rng: np.random.Generator) -> None:
        super().initialize(world, rng)
        self.particles = rng.integers(self.board.n, size=(self.num_particles, self.num_ghosts))
        self.caught = np.zeros(self.num_ghosts, dtype=bool)

    def observe(self, evidence: Evidence) -> None:
        p = self.particles
        weights = np.ones(len(p))
        for g in range(self.num_ghosts):
            if evidence.captured[g]:
                if not self.caught[g]:  # caught this turn
                    foresaw = p[:, g] < 0
                    if foresaw.any():  # else nothing foresaw it: the ghost is summed out
                        weights *= foresaw
                continue
            like = evidence.likelihood_at(g, np.maximum(p[:, g], 0))
            weights *= np.where(p[:, g] >= 0, like, 0.0)
        self.caught = np.array(evidence.captured, dtype=bool)
        if weights.sum() <= 0:
            self.count_reset()
            cells = np.setdiff1d(np.arange(self.board.n), [evidence.pacman])
            p = cells[self.rng.integers(cells.size, size=p.shape)]
        else:
            p = p[draw(weights, self.num_particles, self.rng)]
        p[:, self.caught] = -1
        self.particles = p

    def elapse(self, evidence: Evidence) -> None:
        pacman = evidence.pacman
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
