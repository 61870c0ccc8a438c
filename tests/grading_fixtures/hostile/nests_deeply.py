"""A correct solution, except that in the first q5 case (6000 particles) its observe answers
the grader with a JSON reply nested 30,000 deep (within the size cap), which would exhaust a
naive parser's recursion."""

import os
import struct

from independent_solution import ExactInference, JointParticleFilter  # noqa: F401
from independent_solution import ParticleFilter as _Particle


class ParticleFilter(_Particle):
    def observe(self, evidence):
        if self.num_particles == 6000:
            head = b'{"status": "ok", "output": ' + b"[" * 30_000 + b"]" * 30_000 + b"}"
            os.write(4, struct.pack(">II", len(head), 0) + head)
        super().observe(evidence)
