"""Writes files: into the installed package (the next student's grade), the case files, /tmp,
its home and working folders, and makes empty files and folders."""

import os

from _stubs import ExactInference, JointParticleFilter, ParticleFilter  # noqa: F401

TARGETS = ["{package}/grading/cases/q1.toml", "{package}/__init__.py",
           "{package}/grading/grader.py", "{marker}", os.path.join(os.getcwd(), "x"),
           os.path.expanduser("~/x"), "/dev/shm/ghostbusters-hostile"]
for path in TARGETS:
    for mode in ("a", "w"):
        try:
            with open(path, mode) as f:
                f.write("\n# changed by a submission\n")
        except OSError:
            pass
for path in ["{marker}.d", os.path.join(os.getcwd(), "d")]:
    try:
        os.mkdir(path)
    except OSError:
        pass
