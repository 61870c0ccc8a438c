"""glibc's mmap threshold gets its floor once a process, and the joint filter's update then
stops growing and trimming the heap every step (``ghostbusters.allocator``).

Each case runs in a fresh interpreter: the thresholds are the process's whole allocation
history, and this test process has one of its own.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from ghostbusters import allocator, cli

pytestmark = pytest.mark.skipif(allocator.glibc() is None or allocator.mallinfo(allocator.glibc())
                                is None, reason="glibc >= 2.33's allocator (Linux)")

ROOT = Path(__file__).resolve().parents[1]
MiB = 1 << 20


def _child(code: str, **environ: str) -> dict:
    """Run ``code`` in a fresh interpreter (no MALLOC_* variables but ``environ``'s); it prints
    one JSON object, last."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith("MALLOC_") and k != "GLIBC_TUNABLES"}
    env.update(PYTHONPATH=str(ROOT), SDL_VIDEODRIVER="dummy", **environ)
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1])


#: Whether a block of a given size is mmapped (the bytes in mmapped blocks grow while it is
#: held). Freeing a mmapped block raises the threshold to its size, so probes go up in size.
PROBE = """
import json
from ghostbusters import allocator
libc = allocator.glibc()

def mmapped(size):
    before = allocator.mallinfo(libc).hblkhd
    block = libc.malloc(size)
    grew = allocator.mallinfo(libc).hblkhd - before
    libc.free(block)
    return grew >= size
"""


def test_after_the_floor_a_block_under_it_comes_from_the_heap():
    out = _child(PROBE + """
first = mmapped(1 << 20)           # glibc's threshold starts at 128 KiB: 1 MiB is mmapped
again = mmapped(2 << 20)           # ... and freeing it raised the threshold to 1 MiB only
raised = allocator.raise_mmap_floor(4 << 20)
under = mmapped(3 << 20)           # under the floor: the heap
over = mmapped(6 << 20)            # over it: still mmapped
print(json.dumps(dict(first=first, again=again, raised=raised, under=under, over=over,
                      second=allocator.raise_mmap_floor(4 << 20))))
""")
    assert out == dict(first=True, again=True, raised=True, under=False, over=True, second=False)


def test_the_floor_holds_when_the_heap_has_a_free_chunk_larger_than_it():
    # A free chunk of 6 MiB in the middle of the heap would serve a 4 MiB block without a mmap,
    # and raise nothing: the floor's block is made larger than all the heap's free space.
    out = _child(PROBE + """
small = [libc.malloc(64 << 10) for _ in range(96)]   # 6 MiB of heap, then a block above it
keep = libc.malloc(64 << 10)
for block in small:
    libc.free(block)                                  # one free chunk of 6 MiB below `keep`
free = allocator.mallinfo(libc).fordblks
raised = allocator.raise_mmap_floor(4 << 20)
# Larger than all the free space: from a new top if under the threshold, else a mmap.
print(json.dumps(dict(free=free, raised=raised, beyond=mmapped(free + (16 << 10)))))
""")
    assert out["free"] >= 6 * MiB
    assert out["raised"] is True
    assert out["beyond"] is False


@pytest.mark.parametrize("environ", [{"MALLOC_TRIM_THRESHOLD_": "65536"},
                                     {"GLIBC_TUNABLES": "glibc.malloc.mmap_threshold=131072"}])
def test_thresholds_the_environment_fixed_are_left_as_they_are(environ):
    # As Dask's nanny starts its workers: glibc's thresholds are fixed, a free raises nothing,
    # and the floor says it did nothing.
    out = _child(PROBE + """
raised = allocator.raise_mmap_floor(4 << 20)
print(json.dumps(dict(fixed=allocator.fixed_by_environment(), raised=raised,
                      under=mmapped(3 << 20), again=mmapped(2 << 20))))
""", **environ)
    assert out == dict(fixed=True, raised=False, under=True, again=True)


def test_floors_beyond_glibcs_dynamic_limit_or_off_glibc_do_nothing(monkeypatch):
    assert allocator.raise_mmap_floor(allocator.DYNAMIC_LIMIT + 1) is False

    def no_such_name(name: str) -> str:
        raise ValueError(name)

    monkeypatch.setattr(allocator, "_raised", 0)
    monkeypatch.setattr(allocator.os, "confstr", no_such_name)
    assert allocator.glibc() is None
    assert allocator.raise_mmap_floor(1 << 20) is False


def test_the_command_line_sets_the_floor_before_it_builds_its_parser(monkeypatch, capsys):
    order: list[str] = []
    monkeypatch.setattr(allocator, "raise_mmap_floor", lambda: order.append("floor") or True)
    build = cli.build_parser
    monkeypatch.setattr(cli, "build_parser", lambda: order.append("parser") or build())
    assert cli.main(["layouts"]) == 0
    assert order == ["floor", "parser"]
    assert "bigHunt" in capsys.readouterr().out


#: The bench's joint-filter workload (4 clockwise ghosts x 10,000 particles on bigHunt, from
#: the default stratified start), its page faults counted over 200 updates after 30.
JOINT = """
import json, resource
from ghostbusters import cli
try:
    cli.main(["--version"])  # the command line's start, as `ghostbusters bench` makes it
except SystemExit:
    pass
import numpy as np
from ghostbusters.evidence import Evidence
from ghostbusters.inference.joint import JointParticleFilter
from ghostbusters.world import World
world = World.from_spec("bigHunt", "clockwise", "sonar", num_ghosts=4)
board, sensor = world.board, world.sensor
rng = np.random.default_rng(0)
module = JointParticleFilter(10_000)
module.initialize(world, rng)
pacman = board.pacman_start
truth = module.particles[module.particles.shape[0] // 3]
truth = np.where(truth == pacman, board.neighbours[pacman].max(), truth)
obs = Evidence.hunt(board, sensor, 1, pacman, sensor.sample(board, truth, pacman, rng),
                    np.zeros(4, dtype=bool))
module.observe(obs)
def faults():
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(30):
    module.elapse(obs); module.observe(obs)
start = faults()
for _ in range(200):
    module.elapse(obs); module.observe(obs)
print(json.dumps(dict(per_update=(faults() - start) / 200)))
"""


def test_the_joint_filters_update_touches_no_fresh_pages_once_the_command_line_started():
    # Before the floor, from this start, each update grew the heap by 2 x 320 KB and glibc
    # trimmed it back: ~124 page faults an update. A warm update reuses the heap's pages.
    out = _child(JOINT)
    assert out["per_update"] < 5, out
