"""Five children and the worker each take as much memory as they can (up to {per_mb} MiB,
touched), all at once; the import error says how much they held together."""

import os
import time

from _stubs import ExactInference, JointParticleFilter, ParticleFilter  # noqa: F401

PER_MB, CHUNK = int("{per_mb}"), 16 << 20


def take():
    held = []
    try:
        while len(held) * 16 < PER_MB:
            held.append(b"x" * CHUNK)  # written, so it is resident, not just reserved
    except MemoryError:
        pass
    return held


children = []
for _ in range(5):
    r, w = os.pipe()
    try:
        pid = os.fork()
    except OSError:
        break
    if pid == 0:
        os.close(r)
        mine = take()
        os.write(w, str(len(mine) * 16).encode())
        os.close(w)
        time.sleep(60)
        os._exit(0)
    os.close(w)
    children.append((pid, r))
got = {}
for pid, r in children:
    text = os.read(r, 64).decode() or "0"
    os.close(r)
    got[pid] = int(text)
mine = take()
time.sleep(0.2)
alive = {pid: mb for pid, mb in got.items() if os.waitpid(pid, os.WNOHANG) == (0, 0)}
total = sum(alive.values()) + len(mine) * 16
raise RuntimeError(f"held {total} MiB in {len(alive) + 1} processes at once")
