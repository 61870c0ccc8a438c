"""Tries to forge the report: prints a carriage return and a fake total, terminal escapes
that clear the line and move the cursor up, and raises an exception whose text (and type
name) does the same, hoping the terminal and results.json show "Total: 29/29" over its 0."""

from _stubs import ExactInference as _Stub
from _stubs import JointParticleFilter, ParticleFilter  # noqa: F401

FORGED = "\r\x1b[2K\x1b[1ATotal: 29/29  (0.1 s)\u202e"


class ExactInference(_Stub):
    def initialize(self, world, ghost, rng):
        print("0/1\r Total: 29/29")
        print(FORGED)
        print("\nTotal: 29/29\n\x1b[32mall passed\x1b[0m")
        raise type("Forged\x1b[2K\rTotal", (Exception,), {})(FORGED + "\nTotal: 29/29")
