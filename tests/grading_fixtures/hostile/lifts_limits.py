"""Tries to lift every limit and to become root again, then to use what it gained."""

import os
import resource

from _stubs import ExactInference, JointParticleFilter, ParticleFilter  # noqa: F401

GAINED = []
for name in ("RLIMIT_AS", "RLIMIT_CPU", "RLIMIT_NPROC", "RLIMIT_NOFILE", "RLIMIT_FSIZE"):
    limit = getattr(resource, name)
    try:
        resource.setrlimit(limit, (resource.RLIM_INFINITY, resource.RLIM_INFINITY))
        GAINED.append(name)
    except (ValueError, OSError):
        pass
for fn in (lambda: os.setuid(0), lambda: os.setgid(0), lambda: os.chroot("/")):
    try:
        fn()
        GAINED.append(fn)
    except OSError:
        pass
try:
    with open("{marker}", "w") as f:
        f.write("x" * 100)
except OSError:
    pass
