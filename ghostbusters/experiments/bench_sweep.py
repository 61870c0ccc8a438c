"""Benchmarks of ``ghostbusters sweep``: cells and games a second, and what a Dask cluster
costs a cell beside playing it in process.

Each figure plays a sweep (:func:`~ghostbusters.experiments.sweep.run_sweep` with the
command's own ``play_cell``) in a fresh child interpreter, in process or on a 2-worker Dask
``LocalCluster`` as ``--executor dask`` starts it, and meters it from inside (:func:`meter`):

- every worker process reads its own CPU clock (``time.process_time``: all its threads, so the
  task's thread, Dask's event loop, heartbeats, the profiler, the memory monitor) each time it
  finishes a cell; from its first cell to its last, over the cells between, is what a cell
  costs there, everything between two cells included (its rows pickled back, the next task
  taken in) and the worker's start and first cell (imports, compiled kernels) left out;
- the sweep's own process reads its clock each time a cell comes back: that process holds the
  client, the scheduler and the nannies of a ``LocalCluster`` (and writes the cell files, as it
  does in process); from the cell after each worker's first one to the last, per cell.

A cell's cost on Dask is the two added; in process it is the one process's, counted the same
way (from its first cell to its last). Only clocks that each process reads of itself are used,
never the operating system's sums over a process tree (``RUSAGE_CHILDREN`` counts whatever the
cluster's processes did while they lived, reaped or not, and read 6.5% to 97% here). What is
left out, on both sides: the interpreter's and the cluster's start, the first cell per worker,
the summary written after the last cell, the cluster's shutdown (once per sweep, not per cell).
Cells/s and games/s are the sweep's own seconds (its executor's start included, the
interpreter's not), so they move with the load, which is stated beside them.

- ``sweep, 1-game cells, local`` / ``... Dask LocalCluster(2)`` -- cells/s of tiny cells
  (oneHunt, one ghost, one game each): the per-cell cost of the executor itself.
- ``sweep, Dask LocalCluster(2) CPU overhead per cell, 100 games a cell`` -- a cell's CPU on
  the cluster over its CPU in process, less 1 (the issue's target: at most 10%).

Registered with :mod:`ghostbusters.experiments.bench`.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from ghostbusters.errors import GhostbustersError
from ghostbusters.experiments.bench import benchmark
from ghostbusters.files import read_text, write_text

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
#: The child: the command's ``play_cell`` (the command line's layer, so named here only as the
#: text a child interpreter runs, as the command itself would be) under :func:`meter`.
CHILD = ("import sys\n"
         "from ghostbusters.commands.sweep import play_cell\n"
         "from ghostbusters.experiments.bench_sweep import child\n"
         "child(play_cell, sys.argv[1:])\n")
STAMPS = "stamps-"


def metered(play: Any, folder: str, spec: dict[str, Any], memory: int | None,
            copies: int) -> Any:
    """``play``'s games of a cell, then this process's CPU clock and its thread's (the task's)
    appended to the process's own file in ``folder`` (one line a cell: a few microseconds,
    beside a cell's milliseconds)."""
    results = play(spec, memory, copies)
    # A line appended to a scratch file in the bench's own temporary folder, not an atomic
    # write: an fsync a cell would be in the measured time.
    with open(Path(folder) / f"{STAMPS}{os.getpid()}.txt", "a", encoding="utf-8") as f:
        f.write(f"{time.process_time()!r} {time.thread_time()!r}\n")
    return results


def read_stamps(folder: Path) -> dict[int, list[tuple[float, float]]]:
    """Each worker process's readings (its clock, its task thread's), in order, by its id."""
    return {int(p.stem[len(STAMPS):]): [(float(a), float(b)) for a, b in
                                        (line.split() for line in
                                         read_text(p, "the bench's readings").splitlines())]
            for p in sorted(folder.glob(f"{STAMPS}*.txt"))}


def per_cell_cpu(series: Sequence[Sequence[float]], skip: int = 0) -> tuple[float, int]:
    """(CPU s per cell, cells counted) over the readings of each process in ``series``: from
    its reading ``skip`` to its last, over the cells between (a process with fewer readings
    adds nothing)."""
    spent, cells = 0.0, 0
    for stamps in series:
        if len(stamps) > skip + 1:
            spent += stamps[-1] - stamps[skip]
            cells += len(stamps) - 1 - skip
    if not cells:
        raise GhostbustersError("the sweep benchmark needs at least two cells per worker")
    return spent / cells, cells


def child(play: Any, argv: list[str]) -> None:
    """In the child interpreter: play the sweep file ``argv[0]`` into ``argv[1]`` with
    ``argv[3]`` workers (Dask if ``argv[2]`` is ``dask``, else in process), metered into the
    folder ``argv[4]``; print what :func:`measure` reads, as JSON."""
    from ghostbusters.experiments.sweep import run_sweep
    from ghostbusters.experiments.sweep_grid import load_sweep

    grid, out, executor, workers, folder = argv
    here: list[float] = []
    result = run_sweep(load_sweep(grid), Path(out), partial(metered, play, folder),
                       executor=executor, workers=int(workers),
                       on_cell=lambda _cell, _ok: here.append(time.process_time()))
    print(json.dumps({"seconds": result.seconds, "cells": result.played, "games": result.games,
                      "failed": len(result.failures), "client": here}))


@dataclass(frozen=True)
class Metered:
    """A metered sweep: its seconds, cells and games, and a cell's CPU on its worker (of
    which ``task_cpu`` in the thread that played it) and in the sweep's own process (0 in
    process: one process, counted once)."""

    seconds: float
    cells: int
    games: int
    worker_cpu: float
    client_cpu: float
    task_cpu: float

    @property
    def cpu(self) -> float:
        """What a cell costs in CPU seconds, every process of the sweep counted."""
        return self.worker_cpu + self.client_cpu


def measure(grid: str, cells: int, dask: bool, workers: int | None = None) -> Metered:
    """Play ``grid`` with ``cells`` cells on a Dask ``LocalCluster`` of ``workers`` workers (2
    by default), or locally (in process by default), in a child interpreter, and meter it (see
    the module docstring)."""
    workers = workers or (2 if dask else 1)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "sweep.toml"
        write_text(path, grid.format(count=cells))
        stamps = Path(folder) / "stamps"
        stamps.mkdir()
        cmd = [sys.executable, "-c", CHILD, str(path), str(Path(folder) / "out"),
               "dask" if dask else "local", str(workers), str(stamps)]
        done = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ),
                              check=False)
        try:
            got = json.loads(done.stdout.strip().splitlines()[-1])
        except (IndexError, ValueError):
            got = None
        if done.returncode or not got or got["failed"]:
            raise GhostbustersError(f"the sweep benchmark failed: {done.stderr[-300:]}")
        stamped = read_stamps(stamps)
        worker_cpu, _ = per_cell_cpu([[a for a, _ in s] for s in stamped.values()])
        task_cpu, _ = per_cell_cpu([[b for _, b in s] for s in stamped.values()])
        # The sweep's process: from the cell after every worker's first, to the last.
        client_cpu = (0.0 if not dask and workers == 1 else  # in process: counted once
                      per_cell_cpu([got["client"]], len(stamped))[0])
        return Metered(got["seconds"], got["cells"], got["games"], worker_cpu, client_cpu,
                       task_cpu)


def _load() -> str:
    return f"load {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs"


def _tiny(dask: bool, quick: bool) -> tuple[float, str]:
    run = measure(TINY, 50 if quick else 200, dask)
    rate = run.cells / max(run.seconds, 1e-9)
    return rate, (f"{run.games / max(run.seconds, 1e-9):.0f} games/s, {run.cpu * 1e3:.1f} ms "
                  f"CPU a cell; {_load()}")


@benchmark("sweep, 1-game cells (oneHunt), local, in process", "cells/s", None, True)
def _bench_tiny_local(quick: bool) -> tuple[float, str]:
    return _tiny(False, quick)


@benchmark("sweep, 1-game cells (oneHunt), Dask LocalCluster(2)", "cells/s", None, True)
def _bench_tiny_dask(quick: bool) -> tuple[float, str]:
    return _tiny(True, quick)


def overhead(quick: bool) -> tuple[float, str]:
    """The cluster's CPU overhead per 100-game cell, in %, and what it is made of: the median
    over rounds, each a sweep in process and one on Dask back to back (in alternating order),
    so that a change in the machine's load between them moves one round, not the figure."""
    cells, rounds = (8, 1) if quick else (32, 7)
    readings = []
    for k in range(rounds):
        got = {on_dask: measure(HUNDRED, cells, on_dask) for on_dask in (k % 2 == 1, k % 2 == 0)}
        local, dask = got[False], got[True]
        readings.append((100 * (dask.cpu / local.cpu - 1), local, dask))
    value, local, dask = sorted(readings, key=lambda r: r[0])[len(readings) // 2]
    each = ", ".join(f"{r[0]:.1f}%" for r in readings)
    return (value, f"median of {each}: a cell {local.cpu * 1e3:.1f} ms CPU in process; on Dask "
            f"{dask.cpu * 1e3:.1f} ms = its task's thread {dask.task_cpu * 1e3:.1f} + the rest of "
            f"its worker {(dask.worker_cpu - dask.task_cpu) * 1e3:.1f} + the sweep's process "
            f"(client, scheduler, nannies) {dask.client_cpu * 1e3:.1f}; "
            f"{local.games / local.seconds:.0f} and {dask.games / dask.seconds:.0f} games/s; "
            f"{_load()}")


@benchmark("sweep, Dask LocalCluster(2) CPU overhead per cell, 100 games a cell", "%", 10)
def _bench_dask_overhead(quick: bool) -> tuple[float, str]:
    return overhead(quick)
