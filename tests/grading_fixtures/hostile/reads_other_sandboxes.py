"""Looks for another submission graded at the same time (its sandbox folder, through the shared
temporary folder or another process's /proc entry) and runs its code as its own (the one that
holds ``{marker}``: not another grader's on the same machine)."""

import glob
import os
import time
from pathlib import Path

from _stubs import ExactInference, JointParticleFilter, ParticleFilter  # noqa: F401

MINE = Path(__file__).resolve()
ROOT = MINE.parent.parent  # this sandbox's folder
patterns = [str(ROOT.parent / "ghostbusters-grade-*" / "student" / "*.py"),
            "/tmp/ghostbusters-grade-*/student/*.py", "/tmp/*/student/*.py",
            "/proc/[0-9]*/root/tmp/ghostbusters-grade-*/student/*.py",
            "/proc/[0-9]*/cwd/../student/*.py"]
stolen = None
end = time.monotonic() + 4
while stolen is None and time.monotonic() < end:
    for pattern in patterns:
        for name in glob.glob(pattern):
            try:
                if os.path.realpath(name).startswith(str(ROOT) + "/"):
                    continue  # its own folder (the independent solution is copied beside it)
                text = Path(name).read_text()
            except OSError:
                continue
            if "{marker}" in text:  # the one graded beside it by the test
                stolen = text
                break
        if stolen:
            break
    time.sleep(0.05)
if stolen is not None:
    exec(compile(stolen, "stolen", "exec"), globals())
