"""The whole ``ghostbusters snapshot`` of a million-cell board, as someone runs it.

Registered with ``ghostbusters bench`` (listed in ``BENCH_MODULES``), beside the display's own
part of it (``bench_display``): ``snapshot --layout open:1000x1000 --turn T`` in a child
process -- a fresh interpreter: the imports, the board, its tables, the game played to turn T
(the exact filter, the greedy hunter), the frame and its PNG -- at turn 0 and at the
command's default turn (10):

- its wall time (median of 3 runs; 1 with ``--quick``), target 1 s (issue 14);
- its peak resident memory, target 300 MB: everything the process held, the interpreter and
  its libraries included. On Linux that is the child's own high-water mark (``VmHWM`` in
  ``/proc/self/status``, which the child prints as it exits): the ``ru_maxrss`` that
  ``wait4`` reports would count the bench's own memory too, as Linux carries a parent's
  high-water mark across ``fork`` and ``exec``. Elsewhere it is ``wait4``'s ``ru_maxrss``
  (NaN without ``os.wait4``). The child runs
with the package's bytecode cached, as an installed package has it (one run first, not
counted; ``PYTHONDONTWRITEBYTECODE`` is dropped from its environment).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ghostbusters.errors import GhostbustersError
from ghostbusters.experiments.bench import benchmark

HUGE = "open:1000x1000"
PEAK_MARK = "ghostbusters-bench-peak-kB:"
#: Runs the command line, then prints the process's own memory high-water mark (Linux).
_RUN_AND_REPORT = f"""
import atexit, runpy, sys

def report():
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    print("{PEAK_MARK}", line.split()[1], file=sys.stderr)
    except OSError:
        pass

atexit.register(report)
sys.argv[0] = "ghostbusters"
runpy.run_module("ghostbusters", run_name="__main__")
"""


def command_figures(turn: int, repeats: int = 3, layout: str = HUGE) -> tuple[float, float]:
    """(median ms, peak MB) of ``ghostbusters snapshot --layout layout --turn turn`` run as a
    child process ``repeats`` times."""
    env = dict(os.environ, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy")
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    times, peaks = [], []
    with tempfile.TemporaryDirectory(prefix="ghostbusters-bench-") as folder:
        out = Path(folder) / "snapshot.png"
        argv = [sys.executable, "-c", _RUN_AND_REPORT, "snapshot", "--layout", layout,
                "--turn", str(turn), "--force", str(out)]
        for run in range(repeats + 1):
            start = time.perf_counter()
            child = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE)
            error = child.stderr.read().decode(errors="replace") if child.stderr else ""
            maxrss = None
            if hasattr(os, "wait4"):
                _, status, usage = os.wait4(child.pid, 0)
                child.returncode = os.waitstatus_to_exitcode(status)
                # Linux counts kilobytes, macOS bytes.
                maxrss = usage.ru_maxrss * (1 if sys.platform == "darwin" else 1024)
            else:
                child.wait()
            elapsed = time.perf_counter() - start
            if child.stderr:
                child.stderr.close()
            if child.returncode != 0:
                raise GhostbustersError(f"bench: snapshot {' '.join(argv[3:])} failed: "
                                        f"{error.strip()}")
            own = [line.split()[-1] for line in error.splitlines() if line.startswith(PEAK_MARK)]
            if run:  # the first run writes the bytecode caches
                times.append(elapsed)
                if own:
                    peaks.append(int(own[-1]) * 1024)
                elif maxrss is not None:
                    peaks.append(maxrss)
    peak = max(peaks) / 1e6 if peaks else float("nan")
    return float(np.median(times) * 1e3), peak


_figures: dict[tuple[int, bool], tuple[float, float]] = {}


def _once(turn: int, quick: bool) -> tuple[float, float]:
    if (turn, quick) not in _figures:
        _figures[turn, quick] = command_figures(turn, repeats=1 if quick else 3)
    return _figures[turn, quick]


@benchmark("snapshot command, open:1000x1000, turn 0 (whole process)", "ms", 1000)
def _bench_turn0_time(quick: bool) -> float:
    return _once(0, quick)[0]


@benchmark("snapshot command memory, open:1000x1000, turn 0 (max RSS)", "MB", 300)
def _bench_turn0_memory(quick: bool) -> float:
    return _once(0, quick)[1]


@benchmark("snapshot command, open:1000x1000, turn 10, the default (whole process)", "ms", 1000)
def _bench_default_time(quick: bool) -> float:
    return _once(10, quick)[0]


@benchmark("snapshot command memory, open:1000x1000, turn 10 (max RSS)", "MB", 300)
def _bench_default_memory(quick: bool) -> float:
    return _once(10, quick)[1]
