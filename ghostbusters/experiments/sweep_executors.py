"""Where a sweep's cells run: here, in local processes, or on a Dask cluster.

- :func:`run_local` -- ``job(item)`` for every item, here (one worker) or over ``workers``
  processes (``concurrent.futures``, spawned: clean interpreters).
- :func:`run_dask` -- the same on a Dask cluster: the one at ``scheduler``, or a
  ``LocalCluster`` of ``workers`` workers started for the sweep (and stopped after it), with
  :data:`LOCAL_CLUSTER_CONFIG` (a cluster at ``scheduler`` is used as its owner set it up).
  Items go to the scheduler a batch at a time, a graph per batch, up to :data:`PER_TASK`
  items a task (:func:`play_each`).
  ``dask`` and ``distributed`` are the optional ``[dask]`` extra, imported only here.
- :func:`check_scheduler` -- a TCP scheduler address answers within :data:`PROBE_SECONDS`
  (asked before anything is written, so a wrong address is one line at once).

Each yields ``(index, result)`` as items finish, in whatever order they finish: the caller
keys results by item, never by arrival. A few items per worker are in flight at a time, so a
sweep of a million cells holds a few results, not a million. What the job raises is the job's
to catch (a sweep records a failing cell and goes on); what the executor loses (a worker
process that died, a worker the cluster lost) comes back as a :class:`Lost` result.
"""

from __future__ import annotations

import collections
import contextlib
import functools
import logging
import multiprocessing
import socket
from collections.abc import Callable, Generator, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

from ghostbusters import allocator
from ghostbusters.errors import GhostbustersError

#: Items in flight per worker: enough that no worker waits for the next, few enough to hold.
IN_FLIGHT = 2
#: The most items one Dask task plays. Dask's own cost a task (about 13 ms of CPU here,
#: docs/sweeps.md "Throughput") is shared by them; a sweep still has several tasks a worker to
#: balance, and a task the cluster loses is played again one item a task.
PER_TASK = 8
#: How long to wait for a Dask scheduler to answer (seconds).
CONNECT_SECONDS = 20
#: How long :func:`check_scheduler` waits for the scheduler's port to accept (seconds).
PROBE_SECONDS = 3.0
EXTRA_HINT = "pip install 'ghostbusters[dask]' (dask and distributed)"
#: Dask settings for the ``LocalCluster`` a sweep starts (never a cluster at ``--scheduler``),
#: measured in docs/sweeps.md "Throughput". Dask's nanny starts workers with
#: ``MALLOC_TRIM_THRESHOLD_=65536``, which also turns off glibc's sliding mmap threshold: every
#: numpy array over 128 KiB is then a fresh mmap, its pages faulted in and zeroed each time
#: (16,000 page faults a 100-game cell); unset, a worker allocates as any process does. The
#: rest wake the event loops of the workers, the nannies and the scheduler less often: the
#: profiler (no dashboard reads it), the loop-health tick (only for a warning), the host
#: monitor (the dashboard's charts) and the memory monitor (10 a second, 2 will do: a cell's
#: memory is checked against the budget before it runs).
LOCAL_CLUSTER_CONFIG: dict[str, Any] = {
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "500ms",
}


@dataclass(frozen=True)
class Lost:
    """An item the executor lost (not the job's own failure): why, in words."""

    reason: str


def run_local(job: Callable[[Any], Any], items: Sequence[Any],
              workers: int = 1) -> Iterator[tuple[int, Any]]:
    """``(index, job(item))`` for each of ``items``, here or over ``workers`` processes.

    A worker process that dies (killed, out of memory) breaks its pool, and which of the
    items in flight killed it is not known: they are played again one at a time, in a pool
    of their own, until a death names its item (it comes back :class:`Lost`); then the rest
    goes on in a new pool."""
    if workers <= 1:
        for k, item in enumerate(items):
            yield k, job(item)
        return
    queue = collections.deque(range(len(items)))
    while queue:
        suspects = collections.deque((yield from _pool(job, items, queue, min(workers, len(items)),
                                                       IN_FLIGHT * workers)))
        while suspects:
            for k in (yield from _pool(job, items, suspects, 1, 1)):
                yield k, Lost("a worker process died while playing it (killed, or out of "
                              "memory?)")
                queue.extendleft(reversed(suspects))  # the others: with the rest, as before
                suspects.clear()


def _pool(job: Callable[[Any], Any], items: Sequence[Any], queue: collections.deque[int],
          workers: int, limit: int) -> Generator[tuple[int, Any], None, list[int]]:
    """One pool of ``workers`` processes over the items of ``queue`` (at most ``limit`` in
    flight) until it is empty or the pool breaks; returns the items in flight when it broke
    (none if it did not)."""
    # spawn: a clean interpreter per worker, safe whatever threads this process runs
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                             initializer=allocator.raise_mmap_floor) as pool:
        pending: dict[Future[Any], int] = {}

        def fill() -> None:
            while queue and len(pending) < limit:
                k = queue.popleft()
                pending[pool.submit(job, items[k])] = k

        try:
            fill()
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                lost = []
                for future in sorted(done, key=pending.__getitem__):
                    k = pending.pop(future)
                    try:
                        result = future.result()
                    except BrokenProcessPool:
                        lost.append(k)
                        continue
                    yield k, result
                if lost:
                    return sorted(lost + list(pending.values()))
                fill()
        except BaseException:
            for future in pending:
                future.cancel()
            raise
    return []


def require_dask() -> Any:
    """The ``distributed`` package, or a one-line error naming the extra."""
    try:
        import distributed
    except ImportError:
        raise GhostbustersError(f"--executor dask needs Dask: {EXTRA_HINT}") from None
    return distributed


def check_scheduler(address: str, timeout: float = PROBE_SECONDS) -> None:
    """A one-line error unless the scheduler's port at ``address`` accepts a connection within
    ``timeout`` seconds (``tcp://`` and ``tls://`` addresses, or a bare ``host:port``; other
    transports are left to the client)."""
    distributed = require_dask()
    try:
        scheme, location = distributed.comm.parse_address(address)
    except (ValueError, TypeError) as exc:
        raise GhostbustersError(f"--scheduler {address}: not a Dask address ({exc})") from None
    if scheme not in ("tcp", "tls"):
        return
    try:
        host, port = distributed.comm.parse_host_port(location)
    except (ValueError, TypeError) as exc:
        raise GhostbustersError(f"--scheduler {address}: not host:port ({exc})") from None
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as exc:
        why = (f"no answer in {timeout:g} s" if isinstance(exc, TimeoutError)
               else exc.strerror or str(exc))
        raise GhostbustersError(f"--scheduler {address}: cannot reach a Dask scheduler there "
                                f"({why})") from None


def run_dask(job: Callable[[Any], Any], items: Sequence[Any], workers: int = 2,
             scheduler: str | None = None, processes: bool = True) -> Iterator[tuple[int, Any]]:
    """``(index, job(item))`` for each of ``items`` on the Dask cluster at ``scheduler``, or on
    a ``LocalCluster`` of ``workers`` single-threaded workers (``processes``: each its own
    process, else threads of this one)."""
    distributed = require_dask()
    with contextlib.ExitStack() as stack:
        if scheduler:
            try:
                client = stack.enter_context(
                    distributed.Client(scheduler, timeout=CONNECT_SECONDS,
                                       set_as_default=False))
            except (OSError, TimeoutError, ValueError) as exc:
                raise GhostbustersError(f"--scheduler {scheduler}: cannot reach a Dask "
                                        f"scheduler there ({exc})") from None
        else:
            import dask

            with dask.config.set(LOCAL_CLUSTER_CONFIG):  # read as the workers start
                cluster = stack.enter_context(distributed.LocalCluster(
                    n_workers=workers, threads_per_worker=1, processes=processes,
                    dashboard_address=None, silence_logs=logging.ERROR))
            client = stack.enter_context(distributed.Client(cluster, set_as_default=False))
        threads = max(1, sum(client.nthreads().values()))
        # Tasks of a few items each, at least 4 tasks a worker while there are items for them.
        size = max(1, min(PER_TASK, len(items) // (4 * threads)))
        todo = collections.deque(list(range(k, min(k + size, len(items))))
                                 for k in range(0, len(items), size))
        pending: dict[str, list[int]] = {}
        # Results gathered by the client's own loop (no round trip from this thread a result).
        finished = distributed.as_completed(loop=client.loop, with_results=True,
                                            raise_errors=False)

        def submit() -> None:
            # A batch a graph: the scheduler takes one update for IN_FLIGHT tasks a worker.
            tasks = [todo.popleft() for _ in range(min(len(todo), IN_FLIGHT * threads))]
            if tasks:
                futures = client.map(functools.partial(play_each, job),
                                     [[items[k] for k in ks] for ks in tasks], pure=False)
                pending.update((future.key, ks) for future, ks in zip(futures, tasks))
                finished.update(futures)

        submit()
        for future, results in finished:
            ks = pending.pop(future.key)
            done = future.status == "finished"
            future.release()
            if not done:  # a worker the cluster lost, a task it gave up on
                if len(ks) > 1:  # which item killed it is not known: each again, alone
                    todo.extendleft([k] for k in reversed(ks))
                else:
                    why = results[1] if isinstance(results, tuple) else results  # (type, error, tb)
                    yield ks[0], Lost(f"the cluster lost it: {type(why).__name__}: {why}")
            else:
                yield from zip(ks, results)
            if len(pending) <= threads:  # every worker still has one: top up
                submit()


def play_each(job: Callable[[Any], Any], items: Sequence[Any]) -> list[Any]:
    """``job`` of each of ``items``, in order: one Dask task of several items."""
    allocator.raise_mmap_floor()  # once a worker process: later calls return at once
    return [job(item) for item in items]
