"""Where a sweep's cells run: here, in local processes, or on a Dask cluster.

- :func:`run_local` -- ``job(item)`` for every item, here (one worker) or over ``workers``
  processes (``concurrent.futures``, spawned: clean interpreters).
- :func:`run_dask` -- the same on a Dask cluster: the one at ``scheduler``, or a
  ``LocalCluster`` of ``workers`` workers started for the sweep (and stopped after it).
  ``dask`` and ``distributed`` are the optional ``[dask]`` extra, imported only here.

Each yields ``(index, result)`` as items finish, in whatever order they finish: the caller
keys results by item, never by arrival. A few items per worker are in flight at a time, so a
sweep of a million cells holds a few results, not a million. What the job raises is the job's
to catch (a sweep records a failing cell and goes on); what the executor loses (a worker
process that died, a worker the cluster lost) comes back as a :class:`Lost` result.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

from ghostbusters.errors import GhostbustersError

#: Items in flight per worker: enough that no worker waits for the next, few enough to hold.
IN_FLIGHT = 2
#: How long to wait for a Dask scheduler to answer (seconds).
CONNECT_SECONDS = 20
EXTRA_HINT = "pip install 'ghostbusters[dask]' (dask and distributed)"


@dataclass(frozen=True)
class Lost:
    """An item the executor lost (not the job's own failure): why, in words."""

    reason: str


def run_local(job: Callable[[Any], Any], items: Sequence[Any],
              workers: int = 1) -> Iterator[tuple[int, Any]]:
    """``(index, job(item))`` for each of ``items``, here or over ``workers`` processes."""
    if workers <= 1:
        for k, item in enumerate(items):
            yield k, job(item)
        return
    todo = iter(range(len(items)))
    while True:  # a pool whose worker died is broken: its items are lost, a new pool goes on
        broken: list[bool] = []
        yield from _pool(job, items, todo, min(workers, len(items)), broken)
        if not broken:
            return


def _pool(job: Callable[[Any], Any], items: Sequence[Any], todo: Iterator[int], workers: int,
          broken: list[bool]) -> Iterator[tuple[int, Any]]:
    """One process pool over the items ``todo`` yields, until they end or the pool breaks
    (then ``broken`` gets an entry, and the items in flight come back :class:`Lost`)."""
    died = Lost("a worker process died (killed, or out of memory?)")
    # spawn: a clean interpreter per worker, safe whatever threads this process runs
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        pending: dict[Future[Any], int] = {}

        def fill() -> None:
            while len(pending) < IN_FLIGHT * workers:
                k = next(todo, None)
                if k is None:
                    return
                pending[pool.submit(job, items[k])] = k

        try:
            fill()
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    k = pending.pop(future)
                    try:
                        result = future.result()
                    except BrokenProcessPool:
                        broken.append(True)
                        result = died
                    yield k, result
                if broken:
                    for k in list(pending.values()):
                        yield k, died
                    pending.clear()
                    return
                fill()
        except BaseException:
            for future in pending:
                future.cancel()
            raise


def _dask() -> Any:
    try:
        import distributed
    except ImportError:
        raise GhostbustersError(f"--executor dask needs Dask: {EXTRA_HINT}") from None
    return distributed


def run_dask(job: Callable[[Any], Any], items: Sequence[Any], workers: int = 2,
             scheduler: str | None = None, processes: bool = True) -> Iterator[tuple[int, Any]]:
    """``(index, job(item))`` for each of ``items`` on the Dask cluster at ``scheduler``, or on
    a ``LocalCluster`` of ``workers`` single-threaded workers (``processes``: each its own
    process, else threads of this one)."""
    distributed = _dask()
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
            cluster = stack.enter_context(distributed.LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=processes,
                dashboard_address=None, silence_logs=logging.ERROR))
            client = stack.enter_context(distributed.Client(cluster, set_as_default=False))
        threads = max(1, sum(client.nthreads().values()))
        todo = iter(range(len(items)))
        pending: dict[str, int] = {}
        finished = distributed.as_completed(loop=client.loop)

        def submit() -> None:
            k = next(todo, None)
            if k is not None:
                future = client.submit(job, items[k], pure=False)
                pending[future.key] = k
                finished.add(future)

        for _ in range(IN_FLIGHT * threads):
            submit()
        for future in finished:
            k = pending.pop(future.key)
            try:
                result = future.result()
            except Exception as exc:  # a worker the cluster lost, a task it gave up on
                result = Lost(f"the cluster lost it: {type(exc).__name__}: {exc}")
            future.release()
            yield k, result
            submit()
