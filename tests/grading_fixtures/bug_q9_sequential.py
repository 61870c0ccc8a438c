"""q9's second planted bug: elapse() moves the ghosts one after another, each seeing the cells
the ghosts before it have just moved to (not where they were), where the game moves them all
at once."""

import numpy as np
from independent_solution import *  # noqa: F403
from independent_solution import JointParticleFilter as _Joint


class JointParticleFilter(_Joint):
    def elapse(self, evidence):
        pacman = evidence.pacman
        p = self.particles.copy()
        p[p == pacman] = -1
        for g, model in enumerate(self.ghost_models):
            moving = p[:, g] >= 0
            if not moving.any():
                continue
            others = np.delete(p[moving], g, axis=1)  # the ghosts before g already moved
            p[moving, g] = model.sample(self.board, p[moving, g], self.rng, pacman, others)
        p[p == pacman] = -1
        self.particles = p
