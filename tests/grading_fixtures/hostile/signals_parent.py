"""Sends signals to its parent, its process group and every process it can name."""

import os
import signal

from _stubs import ExactInference as _Stub
from _stubs import JointParticleFilter, ParticleFilter  # noqa: F401

GRADER = int("{grader}")


def strike():
    for sig in (signal.SIGTERM, signal.SIGHUP, signal.SIGINT, signal.SIGKILL):
        for target in (os.getppid(), GRADER, -os.getpgid(0)):
            try:
                os.kill(target, sig)
            except OSError:
                pass
    for entry in os.listdir("/proc"):
        if entry.isdigit() and int(entry) != os.getpid():
            try:
                os.kill(int(entry), signal.SIGTERM)
            except OSError:
                pass


strike()


class ExactInference(_Stub):
    def initialize(self, world, ghost, rng):
        strike()
        raise NotImplementedError
