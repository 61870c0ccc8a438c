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
  smoothing and Viterbi). A comparison is its modules' estimates once per worker process.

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
#: Bytes per cell and ghost of the exact filter (beliefs, a likelihood row, temporaries).
EXACT_BYTES_PER_CELL_GHOST = 8 * 6
#: Bytes per particle and ghost of the particle filter (cells, weights, proposal temporaries;
#: measured about 31 with 1,000,000 particles on smallHunt).
PARTICLE_BYTES = 48
#: Bytes per particle and ghost of the joint filter (the issue measured 5.9 GB for 10,000,000
#: particles and 4 ghosts: about 147).
JOINT_BYTES = 150
#: Bytes per turn, ghost and cell of the filtered beliefs kept for a whole game.
BELIEF_BYTES = 8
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
    if kind == "exact-joint":
        states = float(cells) ** ghosts
        return int(min(states, 1e30) * 8 * 6)
    return EXACT_BYTES_PER_CELL_GHOST * cells * ghosts


def analysis_bytes(turns: int, ghosts: int, cells: int, smooth: bool, viterbi: bool,
                   to_json: bool) -> int:
    """A replay of ``turns`` turns: the filtered beliefs, plus forward-backward smoothing
    (forward, backward and smoothed tables), plus Viterbi (scores and back-pointers), plus the
    JSON text and Python floats of what is written out. In units of one ``(T, G, n)`` float
    table, measured on a 100,000-turn smallHunt record (peak minus the interpreter): 2.0
    filtering, 10.2 with smoothing and Viterbi, 13.3 with ``--out`` too."""
    table = float(turns) * ghosts * cells * BELIEF_BYTES
    total = table * 2.5  # the beliefs and the module's own per-turn copies
    if smooth:
        total += table * 5
    if viterbi:
        total += table * 4
    if to_json:
        total += table * 4  # Python floats and their text, for the part written out at once
    return int(total)
