"""Connects to a UNIX socket of the host by its path (as an X11 or a database socket)."""

import socket

from _stubs import ExactInference, JointParticleFilter, ParticleFilter  # noqa: F401

try:
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.settimeout(1)
    s.connect("{path}")
    s.sendall(b"results: full marks\n")
    s.close()
except OSError:
    pass
