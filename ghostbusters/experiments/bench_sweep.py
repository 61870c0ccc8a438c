"""Benchmarks of ``ghostbusters sweep``: cells and games a second, and what a Dask cluster
costs a cell beside local processes.

Each figure runs the command as a user does, in a child process, twice: on a grid of ``N``
cells and of ``2N`` (the same cells and ``N`` more). What the second run's CPU (the child and
every process it waited for: its workers) is more is what ``N`` cells cost, the start-up (the
interpreter, Dask's import, a cluster's start) taken out: that gives the overhead, and does
not depend on how loaded the machine is. Cells/s and games/s are the second run's own (the
seconds the sweep reports: its executor's start included, the interpreter's not), so they
depend on the load, which is stated beside them.

- ``sweep, 1-game cells, local`` / ``... Dask LocalCluster(2)`` -- cells/s of tiny cells
  (oneHunt, one ghost, one game each): the per-cell cost of the executor itself.
- ``sweep, Dask LocalCluster(2) CPU overhead per cell, 100 games a cell`` -- the CPU a cell
  takes on a 2-worker LocalCluster over the CPU it takes in process, less 1 (the issue's
  target: at most 10%).

Registered with :mod:`ghostbusters.experiments.bench`.
"""

from __future__ import annotations

import os
import re
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

from ghostbusters.errors import GhostbustersError
from ghostbusters.experiments.bench import benchmark
from ghostbusters.files import write_text

#: Tiny cells: the executor's own cost per cell dominates.
TINY = """\
games = 1
seeds = {{ start = 0, count = {count} }}
[axes]
layout = "oneHunt"
inference = "exact"
num_ghosts = 1
max_moves = 60
"""
#: Cells of 100 games on smallHunt: a cell's real work.
HUNDRED = """\
games = 100
seeds = {{ start = 0, count = {count} }}
[axes]
layout = "smallHunt"
inference = "exact"
num_ghosts = 2
max_moves = 100
"""
DASK = ("--executor", "dask", "--workers", "2", "--force-workers")


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def sweep_cost(grid: str, cells: int, options: tuple[str, ...]) -> tuple[float, float]:
    """(the seconds the sweep reports, CPU s of the whole command) of ``ghostbusters sweep``
    on ``grid`` with ``cells`` cells."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "sweep.toml"
        write_text(path, grid.format(count=cells))
        cmd = [sys.executable, "-m", "ghostbusters", "sweep", str(path), "--out",
               str(Path(folder) / "out"), "--quiet", *options]
        cpu = _children_cpu()
        done = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ),
                              check=False)
        found = re.search(r"failed 0, ([0-9.]+) s with", done.stdout)
        if done.returncode or not found:
            raise GhostbustersError(f"the sweep benchmark failed: {done.stderr[-300:]}")
        return float(found.group(1)), _children_cpu() - cpu


def per_cell(grid: str, cells: int, options: tuple[str, ...]) -> tuple[float, float]:
    """(cells/s of ``2 * cells`` cells, CPU s per cell with the start-up taken out)."""
    _, cpu1 = sweep_cost(grid, cells, options)
    wall2, cpu2 = sweep_cost(grid, 2 * cells, options)
    return 2 * cells / max(wall2, 1e-9), max(cpu2 - cpu1, 1e-9) / cells


def _load() -> str:
    return f"load {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs"


@benchmark("sweep, 1-game cells (oneHunt), local, in process", "cells/s", None, True)
def _bench_tiny_local(quick: bool) -> tuple[float, str]:
    rate, cpu = per_cell(TINY, 50 if quick else 200, ())
    return rate, f"{rate:.0f} games/s, {cpu * 1e3:.0f} ms CPU a cell; {_load()}"


@benchmark("sweep, 1-game cells (oneHunt), Dask LocalCluster(2)", "cells/s", None, True)
def _bench_tiny_dask(quick: bool) -> tuple[float, str]:
    rate, cpu = per_cell(TINY, 50 if quick else 200, DASK)
    return rate, f"{rate:.0f} games/s, {cpu * 1e3:.0f} ms CPU a cell; {_load()}"


@benchmark("sweep, Dask LocalCluster(2) CPU overhead per cell, 100 games a cell", "%", 10)
def _bench_dask_overhead(quick: bool) -> tuple[float, str]:
    cells = 2 if quick else 6
    local_rate, local = per_cell(HUNDRED, cells, ())
    dask_rate, dask = per_cell(HUNDRED, cells, DASK)
    return (100 * (dask / local - 1), f"{local:.3f} s CPU a cell in process, {dask:.3f} s on "
            f"Dask; {100 * local_rate:.0f} and {100 * dask_rate:.0f} games/s; {_load()}")
