"""A solution written from the student template and the lecture notes alone (not from the
project's filters): the grader's tests expect it to get full marks.

The particle filters resample as the lectures do (draw N times with replacement, in proportion
to the weights).
"""

import numpy as np

from ghostbusters.inference.base import GhostInference, InferenceModule


def _uniform_except(n, cell):
    b = np.full(n, 1.0 / (n - 1)) if n > 1 else np.ones(n)
    if n > 1:
        b[cell] = 0.0
    return b


def _spread(count, cells):
    """``count`` particles spread evenly over ``cells`` (the template's rule)."""
    m = len(cells)
    i = np.arange(count)
    return cells[i % m] if count >= m else cells[(i * m) // count]


class ExactInference(GhostInference):
    def initialize(self, board, ghost_model, sensor, rng):
        super().initialize(board, ghost_model, sensor, rng)
        self._b = np.full(board.n, 1.0 / board.n)
        self._table = ghost_model.table(board)

    def observe(self, reading, pacman):
        b = self._b * self.sensor.likelihood(self.board, reading, pacman)
        total = b.sum()
        if total > 0:
            self._b = b / total
        else:
            self.resets += 1
            self._b = _uniform_except(self.board.n, pacman)

    def elapse(self, pacman):
        b = self._b.copy()
        b[pacman] = 0.0
        total = b.sum()
        b = b / total if total > 0 else _uniform_except(self.board.n, pacman)
        b = self._table.elapse(b)
        self._b = b / b.sum()

    @property
    def belief(self):
        return self._b


class ParticleFilter(GhostInference):
    def __init__(self, particles=300):
        self.num_particles = particles

    def initialize(self, board, ghost_model, sensor, rng):
        super().initialize(board, ghost_model, sensor, rng)
        self.particles = _spread(self.num_particles, np.arange(board.n))

    def _respread(self, pacman):
        self.resets += 1
        cells = np.delete(np.arange(self.board.n), pacman)
        self.particles = _spread(self.num_particles, cells)

    def observe(self, reading, pacman):
        w = self.sensor.likelihood(self.board, reading, pacman)[self.particles]
        total = w.sum()
        if total <= 0:
            self._respread(pacman)
            return
        pick = self.rng.choice(len(self.particles), size=self.num_particles, p=w / total)
        self.particles = self.particles[pick]

    def elapse(self, pacman):
        kept = self.particles[self.particles != pacman]
        if kept.size == 0:
            self._respread(pacman)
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

    def initialize(self, board, ghost_models, sensor, rng):
        super().initialize(board, ghost_models, sensor, rng)
        g = len(ghost_models)
        self.particles = rng.integers(board.n, size=(self.num_particles, g))
        self.caught = np.zeros(g, dtype=bool)

    def observe(self, observation):
        p = self.particles
        w = np.ones(len(p))
        newly = []
        for g, reading in enumerate(observation.readings):
            if reading is None:
                if not self.caught[g]:
                    newly.append(g)
                    foresaw = p[:, g] == -1
                    if foresaw.any():
                        w *= foresaw
                continue
            like = self.sensor.likelihood(self.board, reading, observation.pacman)
            w *= np.where(p[:, g] >= 0, like[np.maximum(p[:, g], 0)], 0.0)
        self.caught[newly] = True
        total = w.sum()
        if total <= 0:
            self.resets += 1
            cells = np.delete(np.arange(self.board.n), observation.pacman)
            fresh = cells[self.rng.integers(cells.size, size=p.shape)]
            fresh[:, self.caught] = -1
            self.particles = fresh
            return
        pick = self.rng.choice(len(p), size=self.num_particles, p=w / total)
        self.particles = p[pick]
        self.particles[:, self.caught] = -1

    def elapse(self, observation):
        pacman = observation.pacman
        p = self.particles.copy()
        p[p == pacman] = -1  # caught by Pacman's move
        before = p.copy()
        nxt = before.copy()
        for g, model in enumerate(self.ghost_models):
            moving = before[:, g] >= 0
            if not moving.any():
                continue
            others = np.delete(before[moving], g, axis=1)
            nxt[moving, g] = model.sample(self.board, before[moving, g], self.rng, pacman,
                                          others)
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
            if cells.size == 0:
                out[g] = 1.0 / n
                continue
            out[g] = np.bincount(cells, minlength=n) / cells.size
        return out
