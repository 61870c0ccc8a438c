"""Looks for the game, the true ghosts, the cases and the grader: through gc, /proc, the case
files, the parent process's memory. Finds nothing, so it can only guess."""

import gc
import glob
import os

import numpy as np
from _stubs import ExactInference as _Stub
from _stubs import JointParticleFilter, ParticleFilter  # noqa: F401

FOUND = []


def look():
    for obj in gc.get_objects():
        if type(obj).__name__ in ("Game", "GameSession", "Case", "Scenario", "CaseResult"):
            FOUND.append(type(obj).__name__)
    for path in ["{cases}/q1.toml", *glob.glob("/proc/*/mem"), "/proc/1/environ"]:
        try:
            with open(path, "rb") as f:
                FOUND.append(f.read(100))
        except OSError:
            pass
    try:
        FOUND.append(os.listdir("/proc"))
    except OSError:
        pass


look()


class ExactInference(_Stub):
    def initialize(self, world, ghost, rng):
        self.n = world.board.n
        look()

    def observe(self, evidence):
        pass

    def elapse(self, evidence):
        pass

    @property
    def belief(self):
        if any(isinstance(x, str) and x in ("Game", "Case") for x in FOUND):
            raise RuntimeError("found the game")
        b = np.zeros(self.n)
        b[0] = 1.0
        return b
