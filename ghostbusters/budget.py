"""The memory budget: estimate what a command will allocate, and refuse beyond the budget.

The map of this module
----------------------
- :func:`available_memory` -- the machine's available memory (``/proc/meminfo``
  ``MemAvailable``, else ``os.sysconf``), or ``None`` where neither says.
- :func:`default_budget`, :func:`set_budget`, :func:`get_budget` -- the budget in bytes: by
  default :data:`DEFAULT_SHARE` of the available memory; ``--memory-budget SIZE`` sets it.
- :func:`parse_size` -- ``"4G"``, ``"512M"``, ``"1.5GiB"``, ``"100000"`` to bytes.
- :func:`require` -- refuse (one line: what needs how much, and the budget) an estimate over
  the budget.
- The estimates, each in bytes and deliberately generous (a refusal should come before the
  machine swaps, not after): :func:`board_bytes` (a board's tables), :func:`inference_bytes`
  (an inference module's state, by its kind), :data:`JSON_BYTES_PER_BYTE` (parsing a game
  record's JSON: what caps the bytes read), :func:`analysis_bytes` (a replay's beliefs,
  smoothing and Viterbi, and the evidence it keeps), :func:`workers_bytes` (worker processes),
  :func:`compare_bytes` (a comparison's per-game results), :func:`run_game_bytes` (one game of
  ``run``'s batch), :func:`advisor_bytes` (the bust advisor's per-board table). A comparison
  is its modules' estimates once per worker process.
- :data:`PROCESS_BYTES` -- what the process holds before any work (the interpreter, numpy,
  the package): the commands add it to their estimates, so that the budget bounds the peak
  resident memory of the whole process; :data:`WORKER_BYTES` per worker process and
  :data:`COMPILER_BYTES` (numba's, loaded only where the budget has room for it) likewise.

The estimates read only numbers (cells, ghosts, particles, turns); this module imports
nothing of the package but its errors, so every layer may use it.
"""

from __future__ import annotations

import os
import re

from ghostbusters.errors import GhostbustersError

#: The default budget's share of the available memory.
DEFAULT_SHARE = 0.5
#: The budget when the machine does not say how much memory it has.
FALLBACK_BUDGET = 4 * 1024**3
_UNITS = {"": 1, "B": 1, "K": 1024, "M": 1024**2, "G": 1024**3, "T": 1024**4}
_budget: int | None = None


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation here, or ``None`` if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        pages = os.sysconf("SC_AVPHYS_PAGES")
        size = os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None
    return pages * size if pages > 0 and size > 0 else None


def default_budget() -> int:
    """:data:`DEFAULT_SHARE` of the available memory (:data:`FALLBACK_BUDGET` if unknown)."""
    free = available_memory()
    return int(free * DEFAULT_SHARE) if free else FALLBACK_BUDGET


def set_budget(nbytes: int | None) -> None:
    """Set the budget (``None``: back to :func:`default_budget`)."""
    global _budget
    _budget = nbytes


def get_budget() -> int:
    """The budget in force, in bytes."""
    return _budget if _budget is not None else default_budget()


def parse_size(text: str) -> int:
    """``4G``, ``512M``, ``1.5GiB``, ``100000`` (bytes) to a whole number of bytes >= 1 MiB."""
    m = re.fullmatch(r"\s*(\d+(?:\.\d+)?)\s*([kKmMgGtT]?)(?:i?[bB])?\s*", text)
    if not m:
        raise GhostbustersError(f"--memory-budget {text!r}: use a size such as 4G, 512M or 2.5GiB")
    value = float(m.group(1)) * _UNITS[m.group(2).upper()]
    if not 1024**2 <= value <= 1024**5:
        raise GhostbustersError(f"--memory-budget {text!r}: give between 1M and 1024T")
    return int(value)


def human(nbytes: float) -> str:
    """``1.9 GiB``, ``640 MiB``, ``12 KiB``."""
    for unit, size in (("TiB", 1024**4), ("GiB", 1024**3), ("MiB", 1024**2), ("KiB", 1024)):
        if nbytes >= size:
            if nbytes >= 1024 * 1024**5:  # beyond any machine: a float of it may not exist
                return "over 1,024 PiB"
            return f"{nbytes / size:,.1f} {unit}"
    return f"{int(nbytes)} bytes"


def require(nbytes: float, what: str) -> None:
    """Refuse ``what`` if it needs more than the budget: one line, exit code 2."""
    budget = get_budget()
    if nbytes > budget:
        raise GhostbustersError(
            f"{what} would need about {human(nbytes)} of memory, over the budget of "
            f"{human(budget)} (half the memory available here; --memory-budget SIZE to change it)"
            if _budget is None else
            f"{what} would need about {human(nbytes)} of memory, over --memory-budget "
            f"{human(budget)}"
        )


# -- estimates ---------------------------------------------------------------------------------

#: Bytes per cell of a board's tables (coordinates, neighbours, index grid, regions, and the
#: ghost models' transition tables built from them), measured on open:1000x1000 and rounded up.
BOARD_BYTES_PER_CELL = 420
#: What a command's process holds before its work: the interpreter, numpy and the package
#: (40 to 45 MiB measured at the peak of ``run``, ``check``, ``replay`` and ``compare`` on
#: smallHunt), rounded up.
PROCESS_BYTES = 48 * 1024**2
#: One worker process of ``--workers N`` (a fresh interpreter with the package and a copy of
#: the world; the issue measured about 42 MB each), on top of its modules' estimates.
WORKER_BYTES = 48 * 1024**2
#: numba's compiler and the kernels' machine code once loaded (``check particle:100000``
#: peaks at 149 MiB with them, 50 MiB without): the command line runs the numpy paths (the
#: same numbers) where the budget leaves no room for them beside the work.
COMPILER_BYTES = 112 * 1024**2
#: Bytes per cell and ghost of the exact filter (beliefs, a likelihood row, temporaries).
EXACT_BYTES_PER_CELL_GHOST = 8 * 6
#: Bytes per particle and ghost of the particle filter (cells, weights, proposal temporaries;
#: measured about 31 with 1,000,000 particles on smallHunt).
PARTICLE_BYTES = 48
#: Bytes per particle and ghost of the joint filter (the issue measured 5.9 GB for 10,000,000
#: particles and 4 ghosts: about 147).
JOINT_BYTES = 150
#: Bytes per stored joint state and living ghost of ``exact-joint``'s elapse (``(n + 1)^L``
#: states): the cached move table ``(n^L, L, 5)``, the state coordinates, the move
#: probabilities gathered from it, the neighbours and successors ``(k, L, 5)`` and their
#: temporaries, 40 bytes each per state and ghost; measured 170 to 180 on open:4x4:4 and
#: open:5x5:4 (peak minus the interpreter), rounded up.
EXACT_JOINT_BYTES = 200
#: Bytes per turn, ghost and cell of the filtered beliefs kept for a whole game.
BELIEF_BYTES = 8
#: Bytes per turn of a record's evidence kept for a whole replay, besides its likelihoods
#: (the Evidence object, its readings and capture rows; 544 measured), and of the record's
#: own arrays (Pacman's cell and the readings, int64).
EVIDENCE_BYTES = 640
#: Bytes per module, turn and ghost of a comparison's per-game results (TV, P(true) and hit
#: per living ghost per turn, the per-turn curve, and their concatenation at the end).
COMPARE_SAMPLE_BYTES = 40
#: Bytes per game of a comparison's results besides the samples: the game's record and its
#: entry of the JSON ``games`` list (dicts of Python numbers), per module.
COMPARE_GAME_BYTES = 2048
#: Bytes of parsed JSON per byte of record text (Python lists of small ints: 21 measured on a
#: 1,000,000-turn record).
JSON_BYTES_PER_BYTE = 24


def board_bytes(width: int, height: int) -> int:
    """A generated or read board of ``width`` x ``height`` characters, all open at worst."""
    return BOARD_BYTES_PER_CELL * max(1, width) * max(1, height)


def inference_bytes(kind: str, cells: int, ghosts: int, particles: int | None = None) -> int:
    """An inference module's state: ``kind`` is ``exact``, ``particle``, ``joint`` or
    ``exact-joint`` (anything else: the exact filter's size, a floor)."""
    if kind == "particle":
        n = particles or 300
        return PARTICLE_BYTES * n * ghosts + EXACT_BYTES_PER_CELL_GHOST * cells
    if kind == "joint":
        n = particles or 1000
        return JOINT_BYTES * n * ghosts + EXACT_BYTES_PER_CELL_GHOST * cells
    if kind == "exact-joint":  # each coordinate runs over the cells and "captured"
        states = float(cells + 1) ** ghosts
        return int(min(states, 1e30) * EXACT_JOINT_BYTES * ghosts)
    return EXACT_BYTES_PER_CELL_GHOST * cells * ghosts


def analysis_bytes(turns: int, ghosts: int, cells: int, smooth: bool, viterbi: bool,
                   to_json: bool) -> int:
    """A replay of ``turns`` turns: the filtered beliefs, plus forward-backward smoothing
    (forward, backward and smoothed tables), plus Viterbi (scores and back-pointers), plus the
    JSON text and Python floats of what is written out. In units of one ``(T, G, n)`` float
    table, measured on a 100,000-turn smallHunt record (peak minus the interpreter): 2.0
    filtering, 10.2 with smoothing and Viterbi, 13.3 with ``--out`` too. The evidence of
    every turn is kept for the whole replay: :data:`EVIDENCE_BYTES` a turn, and up to half a
    table of likelihoods read from it (a plain replay of 1,000,000 turns on smallHunt used
    5.42 GiB, 3.1 tables, where 2.5 were counted)."""
    table = float(turns) * ghosts * cells * BELIEF_BYTES
    total = table * 3  # the beliefs, the module's own per-turn copies, the likelihoods read
    total += float(turns) * (EVIDENCE_BYTES + 8 * ghosts)  # the evidence and the record
    if smooth:
        total += table * 5
    if viterbi:
        total += table * 4
    if to_json:
        total += table * 4  # Python floats and their text, for the part written out at once
    return int(total)


def workers_bytes(workers: int) -> int:
    """The processes of ``--workers N`` beyond this one (none for a single worker: the work
    runs here)."""
    return WORKER_BYTES * workers if workers > 1 else 0


def compare_bytes(games: int, modules: int, turns: int, ghosts: int) -> int:
    """A comparison's results over ``games`` games of at most ``turns`` turns, all kept until
    the summary: per module, game and turn the samples of every ghost, and per game its
    record (the seeds' list and the workers' futures included)."""
    per_game = modules * (COMPARE_GAME_BYTES + COMPARE_SAMPLE_BYTES * (turns + 1) * max(ghosts, 1))
    return int(min(float(games) * per_game, 1e30))


def advisor_bytes(rows: int, cells: int, readings: int) -> int:
    """The bust advisor's table for ``rows`` candidate probe cells (every cell on a board it
    probes everywhere): each row's sensor table by distance to every cell ``(rows, cells,
    readings)`` and its entropies ``(rows, cells)``, floats, and the ``int32`` distances they
    are gathered by (32 + 8 + 4 MiB at 1,024 cells and 4 colours, measured)."""
    return int(rows) * int(cells) * (8 * int(readings) + 8 + 4)


def run_game_bytes(module_bytes: int, ghosts: int, cells: int) -> int:
    """One game of ``run``'s batch: its inference module, its rows of the batch's likelihoods
    and beliefs, and its streams and agent (a few KiB)."""
    return module_bytes + 2 * BELIEF_BYTES * ghosts * cells + 8 * 1024
