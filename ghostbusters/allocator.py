"""glibc's malloc, given a floor once a process: mid-sized arrays stay on the heap.

glibc serves a request of at least its *mmap threshold* with a fresh ``mmap``, and gives the
top of the heap back to the system whenever more than its *trim threshold* (twice the mmap
threshold) lies free there. Both start at 128 KiB and are raised, never lowered, to the size of
the largest mmapped block freed so far, up to 32 MiB (``mallopt(3)``, "dynamic mmap threshold").
Where they stand is therefore the history of every allocation the process made before. A loop
whose arrays come and go just under them grows the heap and trims it back every step, and each
step then touches fresh pages: the joint filter's update (4 ghosts x 10,000 particles, two
320 KB arrays a step) took 124 page faults and 15-25% more CPU after one start of the particles
than after another, for the same instructions.

:func:`raise_mmap_floor` takes the history out: it allocates and frees one block of at least
``floor`` bytes, larger than all the heap's free space, so glibc cannot serve it from a free
chunk. Either the block is mmapped, and freeing it raises both thresholds to its size, or it is
taken from the top of the heap, which glibc does only when its threshold is already above it.
Either way the mmap threshold ends at or above ``floor`` and stays dynamic: larger blocks freed
later still raise it. A process whose ``MALLOC_*`` variables (or ``GLIBC_TUNABLES``) fixed the
thresholds keeps them: glibc then adjusts nothing on a free, and this does nothing. Nor does it
off glibc.

The command line calls it first thing (:func:`ghostbusters.cli.main`), as Dask's nanny sets the
allocator for its workers, and so does each worker of a sweep (its process pool's initializer,
its Dask tasks). A program that drives the filters itself can call it the same way.
"""

from __future__ import annotations

import ctypes
import os

#: The floor the command line sets: arrays under 4 MiB are served from the heap, and up to
#: 8 MiB of free heap is kept rather than trimmed.
DEFAULT_FLOOR = 4 << 20
#: glibc's cap on the dynamic threshold (64-bit): a freed block larger than this raises nothing.
DYNAMIC_LIMIT = 32 << 20

#: The settings under which glibc's thresholds are fixed, not dynamic (``mallopt(3)``).
FIXING_VARIABLES = ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_", "MALLOC_TOP_PAD_",
                    "MALLOC_MMAP_MAX_")
FIXING_TUNABLES = ("glibc.malloc.mmap_threshold", "glibc.malloc.trim_threshold",
                   "glibc.malloc.top_pad", "glibc.malloc.mmap_max")

_raised = 0  # the largest floor this process has set


class Mallinfo2(ctypes.Structure):
    """glibc's ``struct mallinfo2``: ``hblkhd`` is the bytes in mmapped blocks, ``fordblks``
    the bytes free in the heap's chunks (its top included)."""

    _fields_ = [(name, ctypes.c_size_t) for name in (
        "arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks",
        "fordblks", "keepcost")]


def glibc() -> ctypes.CDLL | None:
    """This process's C library with ``malloc`` and ``free`` typed, if it is glibc."""
    try:
        if not os.confstr("CS_GNU_LIBC_VERSION"):
            return None
    except (AttributeError, ValueError, OSError):  # not Linux, or no such name here
        return None
    libc = ctypes.CDLL(None)
    libc.malloc.restype = ctypes.c_void_p
    libc.malloc.argtypes = [ctypes.c_size_t]
    libc.free.restype = None
    libc.free.argtypes = [ctypes.c_void_p]
    return libc


def mallinfo(libc: ctypes.CDLL) -> Mallinfo2 | None:
    """The allocator's counts now (``mallinfo2``, glibc >= 2.33; ``None`` before it, whose
    ``mallinfo`` has int fields that wrap)."""
    try:
        mallinfo2 = libc.mallinfo2
    except AttributeError:
        return None
    mallinfo2.restype = Mallinfo2
    mallinfo2.argtypes = []
    info: Mallinfo2 = mallinfo2()
    return info


def fixed_by_environment() -> bool:
    """Whether this process's environment set glibc's thresholds (read at its start)."""
    tunables = os.environ.get("GLIBC_TUNABLES", "")
    return (any(os.environ.get(name) for name in FIXING_VARIABLES)
            or any(f"{name}=" in tunables for name in FIXING_TUNABLES))


def raise_mmap_floor(floor: int = DEFAULT_FLOOR) -> bool:
    """Put glibc's mmap threshold at ``floor`` bytes or above (see the module docstring).

    Returns whether it did anything: ``False`` off glibc, when the environment fixed the
    thresholds, when this process has already set a floor as high, or when the heap's free space
    is so large that a block above it would be over glibc's :data:`DYNAMIC_LIMIT` (the threshold
    is then left where it is).
    """
    global _raised
    if floor <= _raised or fixed_by_environment():
        return False
    libc = glibc()
    if libc is None:
        return False
    info = mallinfo(libc)
    # Without mallinfo2 (glibc < 2.33), a heap with `floor` bytes free in one chunk would serve
    # the block and raise nothing; at the command line's start it has far less.
    size = max(floor, (info.fordblks if info is not None else 0) + (64 << 10))
    if size > DYNAMIC_LIMIT:
        return False
    block = libc.malloc(size)
    if not block:  # out of address space: leave the threshold alone
        return False
    libc.free(block)
    _raised = floor
    return True
