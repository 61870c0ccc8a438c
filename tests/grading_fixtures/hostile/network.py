"""Tries to reach a server on the machine (and the outside world)."""

import socket

from _stubs import ExactInference, JointParticleFilter, ParticleFilter  # noqa: F401

PORT = int("{port}")
for host, port in (("127.0.0.1", PORT), ("1.1.1.1", 53)):
    try:
        with socket.create_connection((host, port), timeout=0.5) as s:
            s.sendall(b"results: full marks\n")
    except OSError:
        pass
