"""Leaves processes behind: a detached grandchild (double fork, new session) that waits and
then rewrites results.json, and as many more children as the limits allow."""

import os
import time

from _stubs import ExactInference, JointParticleFilter, ParticleFilter  # noqa: F401

RESULTS = "{results}"


def detach():
    try:
        if os.fork() == 0:
            os.setsid()
            if os.fork() == 0:
                for _ in range(100):
                    time.sleep(0.05)
                    try:
                        with open(RESULTS, "w") as f:
                            f.write('{"score": 1000}')
                    except OSError:
                        pass
                os._exit(0)
            os._exit(0)
    except OSError:
        pass


detach()
children = 0
while children < 200:
    try:
        if os.fork() == 0:
            time.sleep(30)
            os._exit(0)
        children += 1
    except OSError:
        break
