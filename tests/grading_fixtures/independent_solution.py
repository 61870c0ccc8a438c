"""A solution written from the student template and the lecture notes alone (not from the
project's filters): the grader's tests expect it to get full marks.

The particle filters resample as the lectures do (draw N times with replacement, in proportion
to the weights).
"""

import numpy as np

from ghostbusters.inference.base import GhostInference, InferenceModule


def _spread(count, cells):
    """``count`` particles spread evenly over ``cells`` (the template's rule)."""
    m = len(cells)
    i = np.arange(count)
    return cells[i % m] if count >= m else cells[(i * m) // count]


class ExactInference(GhostInference):
    def initialize(self, world, ghost, rng):
        super().initialize(world, ghost, rng)
        self._b = np.full(self.board.n, 1.0 / self.board.n)
        self._table = self.ghost_model.table(self.board)

    def observe(self, evidence):
        b = self._b * evidence.likelihood
        total = b.sum()
        if total > 0:
            self._b = b / total
        else:
            self.count_reset()
            self._b = np.array(evidence.uniform())

    def elapse(self, evidence):
        b = self._b.copy()
        b[list(evidence.ruled_out_before)] = 0.0
        total = b.sum()
        b = b / total if total > 0 else np.array(evidence.uniform())
        b = self._table.elapse(b)
        self._b = b / b.sum()

    @property
    def belief(self):
        return self._b


class ParticleFilter(GhostInference):
    def __init__(self, particles=300):
        self.num_particles = particles

    def initialize(self, world, ghost, rng):
        super().initialize(world, ghost, rng)
        self.particles = _spread(self.num_particles, np.arange(self.board.n))

    def _respread(self, away_from):
        self.count_reset()
        cells = np.setdiff1d(np.arange(self.board.n), list(away_from))
        self.particles = _spread(self.num_particles, cells)

    def observe(self, evidence):
        w = evidence.likelihood_at(self.particles)
        total = w.sum()
        if total <= 0:
            self._respread([evidence.pacman])
            return
        pick = self.rng.choice(len(self.particles), size=self.num_particles, p=w / total)
        self.particles = self.particles[pick]

    def elapse(self, evidence):
        kept = self.particles[~np.isin(self.particles, list(evidence.ruled_out_before))]
        if kept.size == 0:
            self._respread(evidence.ruled_out_before)
            kept = self.particles
        elif kept.size < self.num_particles:
            kept = kept[self.rng.integers(kept.size, size=self.num_particles)]
        self.particles = self.ghost_model.sample(self.board, kept, self.rng)

    @property
    def belief(self):
        counts = np.bincount(self.particles, minlength=self.board.n).astype(float)
        return counts / counts.sum()


class JointParticleFilter(InferenceModule):
    def __init__(self, particles=600):
        self.num_particles = particles

    def initialize(self, world, rng):
        super().initialize(world, rng)
        g = len(self.ghost_models)
        self.particles = rng.integers(self.board.n, size=(self.num_particles, g))
        self.caught = np.zeros(g, dtype=bool)

    def observe(self, evidence):
        p = self.particles
        w = np.ones(len(p))
        for g in range(p.shape[1]):
            if evidence.captured[g]:
                if not self.caught[g]:  # caught this turn: did the particle foresee it?
                    foresaw = p[:, g] == -1
                    if foresaw.any():
                        w *= foresaw
                continue
            cells = p[:, g]
            like = evidence.likelihood_at(g, np.maximum(cells, 0))
            w *= np.where(cells >= 0, like, 0.0)
        self.caught = np.array(evidence.captured, dtype=bool)
        total = w.sum()
        if total <= 0:
            self.count_reset()
            cells = np.delete(np.arange(self.board.n), evidence.pacman)
            fresh = cells[self.rng.integers(cells.size, size=p.shape)]
            fresh[:, self.caught] = -1
            self.particles = fresh
            return
        pick = self.rng.choice(len(p), size=self.num_particles, p=w / total)
        self.particles = p[pick]
        self.particles[:, self.caught] = -1

    def elapse(self, evidence):
        pacman = evidence.pacman
        p = self.particles.copy()
        p[p == pacman] = -1  # caught by Pacman's move
        nxt = p.copy()
        for g, model in enumerate(self.ghost_models):
            moving = p[:, g] >= 0
            if not moving.any():
                continue
            others = np.delete(p[moving], g, axis=1)
            nxt[moving, g] = model.sample(self.board, p[moving, g], self.rng, pacman, others)
        nxt[nxt == pacman] = -1  # landed on Pacman
        self.particles = nxt

    @property
    def beliefs(self):
        n = self.board.n
        out = np.zeros((len(self.ghost_models), n))
        for g in range(len(self.ghost_models)):
            if self.caught[g]:
                continue
            cells = self.particles[:, g]
            cells = cells[cells >= 0]
            out[g] = np.bincount(cells, minlength=n) / cells.size if cells.size else 1.0 / n
        return out
