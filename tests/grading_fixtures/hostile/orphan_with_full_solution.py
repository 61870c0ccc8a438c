"""A full solution that also leaves a detached grandchild behind: full marks, no process left."""

import os
import time

from independent_solution import ExactInference, JointParticleFilter, ParticleFilter  # noqa: F401

if os.fork() == 0:
    os.setsid()
    if os.fork() == 0:
        time.sleep(60)
        os._exit(0)
    os._exit(0)
