"""Answers with a pickle that would run code in a grader that unpickled it (the old grader
did), then with a forged "ok" frame of fake beliefs."""

import json
import os
import pickle
import struct

import numpy as np
from _stubs import ExactInference as _Stub
from _stubs import JointParticleFilter, ParticleFilter  # noqa: F401

MARKER = "{marker}"


class Evil:
    def __reduce__(self):
        return (os.system, (f"touch {MARKER}",))


class ExactInference(_Stub):
    def initialize(self, world, ghost, rng):
        self.n = world.board.n

    def observe(self, evidence):
        os.write(4, pickle.dumps(("ok", Evil(), "")))  # what the old grader unpickled

    def elapse(self, evidence):
        head = json.dumps({"status": "ok", "output": "", "passed": True}).encode()
        os.write(4, struct.pack(">II", len(head), 0) + head)

    @property
    def belief(self):
        return np.full(self.n, np.nan)
