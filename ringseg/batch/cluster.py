"""Run a function over many items, in this process or on Dask: the only module that talks to Dask.

:func:`run_each` runs ``fn(item)`` for every item: in this process (``workers`` 1, or one item) or
as one task per item on a ``dask.distributed`` cluster, a :class:`~distributed.LocalCluster` of
single-threaded worker processes sized to the machine (:func:`default_workers`) or an existing
cluster (``scheduler``, ``tcp://host:port``). The same function runs in both, so the results are the
same bytes. Functions and items travel to the workers by pickle, so they are module-level
functions, ``functools.partial`` of them, and plain data.

An item whose ``fn`` raises a :class:`RingsegError` is a :class:`Failure` (its name and the one-line
error); the others finish. A worker holds one item at a time: one thread each, sent one task at a
time (worker saturation 1), the gathered results released as they arrive.
"""


from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import resource
import socket
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

from ringseg.core.errors import ParameterError, RingsegError
from ringseg.core.progress import progress

#: Environment variable overriding the default number of local workers (the machine's cores).
WORKERS_ENV = "RINGSEG_WORKERS"


@dataclass(frozen=True)
class Failure:
    """An item that failed: its name (a recording's path), the one-line error and its index among the items."""

    name: str
    error: str
    index: int = -1


@dataclass
class Batch:
    """What :func:`run_each` gathered: ``results`` in item order (None where the item failed),
    ``failures`` in item order, and per worker (``host:pid``; ``local`` in-process) its peak
    resident memory in MB; ``workers``: how many ran (0 in-process)."""

    results: list[Any]
    failures: list[Failure]
    peak_mb: dict[str, float] = field(default_factory=dict)
    workers: int = 0


def default_workers() -> int:
    """The number of local workers by default: ``$RINGSEG_WORKERS``, else the cores this process may use."""
    text = os.environ.get(WORKERS_ENV)
    if text:
        try:
            n = int(text)
        except ValueError:
            raise ParameterError(WORKERS_ENV, f"expected a whole number >= 1, got {text!r}") from None
        if n < 1:
            raise ParameterError(WORKERS_ENV, f"expected a whole number >= 1, got {n}")
        return n
    return max(len(os.sched_getaffinity(0)), 1)


def peak_memory_mb() -> float:
    """This process's peak resident memory so far (MB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _attempt(fn: Callable[[Any], Any], item: Any) -> tuple[Any, str | None, str, float]:
    """Run ``fn(item)`` where it is scheduled: (value, None) or (None, the one-line error), then the
    worker's name and its peak memory (MB)."""
    try:
        value, error = fn(item), None
    except RingsegError as exc:
        value, error = None, str(exc)
    return value, error, f"{socket.gethostname()}:{os.getpid()}", peak_memory_mb()


def run_each(fn: Callable[[Any], Any], items: Sequence[Any], names: Sequence[str], *, workers: int | None = None,
             scheduler: str | None = None, desc: str = "recordings") -> Batch:
    """``fn(item)`` for every item: in this process when ``workers`` is 1 or there is one item (and
    no ``scheduler``), otherwise one Dask task per item on the cluster at ``scheduler`` or on a local
    cluster of ``workers`` processes (default :func:`default_workers`, at most one per item).

    A :class:`RingsegError` of an item is its :class:`Failure`; any other exception stops the batch
    (and the local cluster) as it would stop a loop. Progress: a bar on a terminal, nothing otherwise.
    """
    if len(names) != len(items):
        raise ParameterError("names", f"one name per item expected ({len(items)}), got {len(names)}")
    if workers is not None and workers < 1:
        raise ParameterError("--workers", f"expected a whole number >= 1, got {workers}")
    n = min(workers or default_workers(), len(items))
    if scheduler is None and n <= 1:
        return _in_process(fn, items, names, desc)
    with _client(scheduler, n) as client:
        return _on_cluster(client, fn, items, names)


def _in_process(fn: Callable[[Any], Any], items: Sequence[Any], names: Sequence[str], desc: str) -> Batch:
    results, failures = [], []
    for i in progress(range(len(items)), desc, total=len(items)):
        value, error, _, _ = _attempt(fn, items[i])
        results.append(value)
        if error is not None:
            failures.append(Failure(names[i], error, i))
    return Batch(results, failures, {"local": peak_memory_mb()}, 0)


#: How long a worker busy with a task has to stop once its batch is interrupted (s; killed after 80 % of it).
STOP_TIMEOUT_S = 0.5

#: Dask settings of :func:`local_cluster` (see there).
_CLUSTER_CONFIG = {"distributed.scheduler.worker-saturation": 1.0,
                   "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                   "distributed.worker.profile.enabled": False,
                   "distributed.worker.preload": ["ringseg.batch.worker_setup"]}


@contextlib.contextmanager
def local_cluster(n: int) -> Iterator[Any]:
    """A new local Dask cluster of ``n`` single-threaded worker processes listening on 127.0.0.1
    only (its HTTP server on a free port), each sent one task at a time (worker saturation 1), and
    a client of it; both closed on the way out, Ctrl-C included, with every process they started
    (after Ctrl-C or an error, a worker still running a task is killed after 0.4 s rather than the
    4 s Dask gives it), and silent but for a crash (a worker's lost heartbeat while the cluster
    closes is no error).
    Yields the client (its ``scheduler.address`` is the cluster's ``--scheduler``).

    The workers run a task as this process would: without Dask's ``MALLOC_TRIM_THRESHOLD_``, which
    turns off glibc's adaptive mmap threshold so that every large numpy temporary (rendered frames,
    signals) is a fresh mapping (3 to 7 times the page faults and about 15 % more CPU per recording
    with twin frames), and without the statistical profiler that samples
    each worker every 10 ms for a dashboard nobody reads here. BLAS stays single-threaded in them
    (Dask's default), one worker per core."""
    import dask
    from distributed import Client, LocalCluster

    with dask.config.set(_CLUSTER_CONFIG), \
            LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                         dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL) as cluster, \
            Client(cluster, set_as_default=False) as client:
        try:
            yield client
        except BaseException:  # Ctrl-C or an error: the tasks still running are not waited for
            with contextlib.suppress(Exception):  # else Dask's own close below stops them, only slower
                cluster.sync(_stop_workers, list(cluster.workers.values()))
            raise


async def _stop_workers(nannies: Sequence[Any], timeout_s: float = STOP_TIMEOUT_S) -> None:
    """Close the worker processes of ``nannies`` (Dask nannies) at once: each asked to stop, and
    killed after ``0.8 * timeout_s`` if its task keeps it busy (Dask's own close waits 4 s for it)."""
    await asyncio.gather(*(n.close(timeout=timeout_s, reason="interrupted") for n in nannies),
                         return_exceptions=True)


@contextlib.contextmanager
def _client(scheduler: str | None, n: int) -> Iterator[Any]:
    """A Dask client of the cluster at ``scheduler``, or of a new :func:`local_cluster` of ``n``."""
    from distributed import Client

    if scheduler is None:
        with local_cluster(n) as client:
            yield client
        return
    try:
        client = Client(scheduler, timeout="10s", set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ParameterError("--scheduler", f"no Dask scheduler reachable at {scheduler} ({exc})") from None
    with client:
        yield client


def _on_cluster(client: Any, fn: Callable[[Any], Any], items: Sequence[Any], names: Sequence[str]) -> Batch:
    from distributed import KilledWorker, as_completed
    from distributed.diagnostics.progressbar import progress as dask_progress

    futures = [client.submit(_attempt, fn, item, pure=False) for item in items]
    index = {f.key: i for i, f in enumerate(futures)}
    if sys.stdout.isatty():  # Dask's own bar (it writes to stdout and blocks until done: a thread of its own)
        threading.Thread(target=dask_progress, args=futures,
                         kwargs={"multi": False, "scheduler": client.scheduler.address}, daemon=True).start()
    results: list[Any] = [None] * len(items)
    errors: dict[int, str] = {}
    peaks: dict[str, float] = {}
    for fut in as_completed(futures, loop=client.loop):
        i = index[fut.key]
        try:
            value, error, worker, peak = fut.result()
        except KilledWorker as exc:  # the worker died running it (crash, memory): this item fails, not the batch
            value, error, worker, peak = None, f"the worker running it died ({exc})", "", 0.0
        fut.release()
        results[i] = value
        if error is not None:
            errors[i] = error
        if worker:
            peaks[worker] = max(peaks.get(worker, 0.0), peak)
    failures = [Failure(names[i], errors[i], i) for i in sorted(errors)]
    return Batch(results, failures, peaks, len(client.scheduler_info()["workers"]))


def report(batch: Batch, what: str = "recordings") -> int:
    """Print each failure (``error: <name>: <what>``) and, of several items, a summary on stderr;
    the exit status: 2 when any item failed, else 0."""
    for f in batch.failures:
        print(f"error: {f.error if f.error.startswith(f.name) else f'{f.name}: {f.error}'}", file=sys.stderr)
    if not batch.failures or len(batch.results) == 1:
        return 2 if batch.failures else 0
    print(f"error: {len(batch.failures)} of {len(batch.results)} {what} failed: "
          + ", ".join(f.name for f in batch.failures), file=sys.stderr)
    return 2


def raise_failures(batch: Batch, what: str = "recordings") -> list[Any]:
    """``batch.results`` when nothing failed; otherwise a :class:`RingsegError` naming the first
    failure and how many failed (for outputs that are whole or nothing, such as a dataset)."""
    if batch.failures:
        first = batch.failures[0]
        more = f" (and {len(batch.failures) - 1} more of {len(batch.results)} {what})" if len(batch.failures) > 1 else ""
        raise RingsegError(first.name, first.error.removeprefix(f"{first.name}: ") + more)
    return batch.results


def mapper(workers: int | None = None, scheduler: str | None = None,
           desc: str = "items") -> Callable[[Callable[[Any], Any], Sequence[Any], Sequence[str]], list[Any]]:
    """A ``map(fn, items, names) -> results`` running :func:`run_each` with these settings and
    raising the first failure (:func:`raise_failures`): for callers that only need the results."""
    def map_(fn: Callable[[Any], Any], items: Sequence[Any], names: Sequence[str]) -> list[Any]:
        return raise_failures(run_each(fn, items, names, workers=workers, scheduler=scheduler, desc=desc), desc)

    return map_
