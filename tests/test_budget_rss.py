"""Peak resident memory stays under ``--memory-budget`` (+20%) for every kind of work that
grows with its input, or the command refuses it up front (one line, exit 2).

Each case runs the command line (``--memory-budget SIZE ...``) in a fresh interpreter that
reports its own peak (``VmHWM`` of ``/proc/self/status``, Linux). Each case also says whether the work
fits (it must run, under the budget) or not (it must be refused before it allocates): an
estimate too low fails the first kind by its peak, one too high fails it by refusing.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from ghostbusters.cli import main

pytestmark = pytest.mark.skipif(not os.path.exists("/proc/self/status"),
                                reason="reads the peak from /proc (Linux)")

ROOT = Path(__file__).resolve().parents[1]
MiB = 1024**2


#: The child: the command line in a fresh interpreter, then its own peak (``VmHWM``) written
#: to the file named first. (Not ``ru_maxrss``: Linux keeps the parent's peak in it across
#: fork and exec, so a child of a large test process would report the test process.)
CHILD = """
import sys
from ghostbusters.cli import main
try:
    code = main(sys.argv[2:])
finally:
    with open("/proc/self/status") as f:
        peak = [line.split()[1] for line in f if line.startswith("VmHWM:")][0]
    with open(sys.argv[1], "w") as f:
        f.write(peak)
sys.exit(code)
"""


def _peak(argv: list[str], cwd: Path) -> tuple[int, int, str]:
    """(exit code, the child's peak resident bytes, its stderr)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), SDL_VIDEODRIVER="dummy",
               SDL_AUDIODRIVER="dummy")
    done = subprocess.run([sys.executable, "-c", CHILD, str(cwd / "peak.txt"), *argv], cwd=cwd,
                          env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    return done.returncode, int((cwd / "peak.txt").read_text()) * 1024, done.stderr


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    """A long record whose every turn is the same (the replay's size is its turns), and a
    played game of 40 turns (the recording's frames)."""
    folder = tmp_path_factory.mktemp("rss")
    short = folder / "short.json"
    assert main(["run", "--seed", "3", "--max-moves", "8", "--record", str(short)]) == 0
    data = json.loads(short.read_text())
    for key in data["turns"]:
        data["turns"][key] = [data["turns"][key][0]] * 8000
    del data["truth"]
    (folder / "long.json").write_text(json.dumps(data))
    assert main(["run", "--agent", "stop", "--max-moves", "40", "--record",
                 str(folder / "game.json")]) == 0
    return folder


CASES = {  # name: (budget, arguments, whether it fits)
    # exact-joint's working set: (n + 1)^G joint states x G x 200 bytes (the issue: open:6x6:4
    # estimated 80 MB, used 1.44 GB); open:5x5:4 peaks at ~370 MiB
    "exact-joint refused": ("256M", ["run", "-l", "open:5x5:4", "-i", "exact-joint",
                                     "--max-moves", "1"], False),
    "exact-joint": ("160M", ["run", "-l", "open:4x4:4", "-i", "exact-joint", "--max-moves", "1"],
                    True),
    "replay": ("128M", ["replay", "long.json"], True),
    "replay smoothed refused": ("128M", ["replay", "long.json", "--smooth", "--viterbi"], False),
    # check: the module's state on the checks' worlds, and no room for numba's compiler
    "check": ("128M", ["check", "particle:50000"], True),
    "check refused": ("128M", ["check", "particle:5000000"], False),
    # compare keeps every game's results until its summary
    "compare": ("128M", ["compare", "-n", "3", "-i", "exact", "particle:100", "--max-moves",
                         "20"], True),
    "compare --games refused": ("128M", ["compare", "-n", "2000000", "-i", "exact",
                                         "--max-moves", "10"], False),
    "compare --agents refused": ("128M", ["compare", "--agents", "greedy", "random", "-n",
                                          "5000000"], False),
    "workers refused": ("128M", ["compare", "-n", "4", "-w", "4", "--force-workers", "-i",
                                 "exact"], False),
    # a GIF's frames are encoded as they come
    "gif": ("128M", ["play", "--replay", "game.json", "--record", "r.gif", "--zoom", "0.5"],
            True),
    # run: a running summary and a batch sized to the budget
    "run many games": ("96M", ["run", "-n", "5000", "--max-moves", "2"], True),
}


@pytest.mark.parametrize("name", list(CASES))
def test_peak_memory_stays_under_the_budget_or_the_work_is_refused(records, name):
    size, argv, fits = CASES[name]
    budget = int(size[:-1]) * MiB
    code, peak, err = _peak(["--memory-budget", size, *argv], records)
    if fits:
        assert code == 0, err
        assert peak <= 1.2 * budget, f"{name}: peak {peak / MiB:.0f} MiB over {size} + 20%"
    else:
        assert code == 2 and len(err.strip().splitlines()) == 1, err
        assert f"over --memory-budget {budget / MiB:.1f} MiB" in err
        assert peak <= 1.2 * budget  # refused before the work, not after
    if name == "gif":
        assert (records / "r.gif").stat().st_size > 0
        assert [p.name for p in records.iterdir() if p.name.startswith(".")] == []
