"""Many recordings at once: each recording one independent task, in-process or on Dask.

A recording's work (read it, replay and perceive it where its fluents need the twin, Algorithm 1,
segment features) needs nothing of the other recordings, and is numpy- and PyBullet-heavy: a task
per recording. :func:`run_each` runs a per-item function over items, in this process (``workers``
1, or one item) or on a ``dask.distributed`` cluster: a :class:`~distributed.LocalCluster` of
single-threaded worker processes sized to the machine, or an existing cluster (``scheduler``,
``tcp://host:port``). The same function runs in both, so the results are the same bytes; the
classification and evaluation, which need every segment, run where the results are gathered.

This module knows nothing of the twin: the caller passes the per-recording fluent source maker
(``twin.fluent_source.fluent_source`` from the command line), since ``ringseg`` outside
``ringseg/cli`` never imports ``twin``. Functions and items travel to the workers by pickle, so they
are module-level functions, ``functools.partial`` of them, and plain data.

A recording whose task raises a :class:`RingsegError` is a :class:`Failure` (its name and the
one-line error); the others finish. A worker holds one recording at a time: one thread each, the
gathered results released as they arrive.
"""

from __future__ import annotations

import contextlib
import logging
import os
import resource
import shutil
import socket
import sys
import tempfile
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from ringseg.core.errors import ParameterError, RingsegError
from ringseg.core.progress import progress

#: Environment variable overriding the default number of local workers (the machine's cores).
WORKERS_ENV = "RINGSEG_WORKERS"


@dataclass(frozen=True)
class Failure:
    """An item that failed: its name (a recording's path) and the one-line error."""

    name: str
    error: str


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
            failures.append(Failure(names[i], error))
    return Batch(results, failures, {"local": peak_memory_mb()}, 0)


@contextlib.contextmanager
def _client(scheduler: str | None, n: int) -> Iterator[Any]:
    """A Dask client of the cluster at ``scheduler``, or of a new local cluster of ``n``
    single-threaded processes listening on 127.0.0.1 only (its HTTP server on a free port), each sent
    one task at a time (worker saturation 1), closed on the way out (Ctrl-C included)."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s", set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise ParameterError("--scheduler", f"no Dask scheduler reachable at {scheduler} ({exc})") from None
        with client:
            yield client
        return
    with dask.config.set({"distributed.scheduler.worker-saturation": 1.0}), \
            LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                         dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR) as cluster, \
            Client(cluster, set_as_default=False) as client:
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
    failures = [Failure(names[i], errors[i]) for i in sorted(errors)]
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


# -- recordings: read where they lie, or shipped as bytes ---------------------------------------------


@dataclass(frozen=True)
class Recording:
    """A recording to identify: its ``name`` (the path as given, used in results), where it lies
    (``path``, ``labels``: the labels file a manifest names, or None for the sidecar) and, when
    shipped (``--ship``), its files' bytes: relative name -> bytes (the recording, or a bag folder's
    files, its labels and scene sidecars), written out where the task runs."""

    name: str
    path: str
    labels: str | None = None
    files: tuple[tuple[str, bytes], ...] | None = None


@dataclass
class Segmented:
    """One recording's result: its tracks (``TraceSegments``) and what its fluent source did
    (the attributes :func:`ringseg.perception.fluents.frames_note` reads)."""

    traces: list
    source: SimpleNamespace | None


def recordings(paths: Sequence[str | Path], ship: bool = False) -> list[Recording]:
    """The recordings of PATHs (a dataset's manifest, or recording files/folders), unread; with
    ``ship`` their files are read as bytes to send to the workers."""
    from ringseg.io.inputs import recording_refs

    out = [Recording(r.name, str(r.path), None if r.labels is None else str(r.labels)) for r in recording_refs(paths)]
    return [shipped(r) for r in out] if ship else out


def shipped(rec: Recording) -> Recording:
    """``rec`` with its files' bytes: the recording (a file, or every file of a bag folder), its
    labels (the manifest's or the sidecar) and its scene sidecar, where they exist."""
    from ringseg.core.errors import InputFileError
    from ringseg.io.labels import labels_path_for
    from ringseg.io.scene import scene_path_for

    path = Path(rec.path)
    files: list[tuple[str, bytes]] = []
    try:
        if path.is_dir():
            files += [(str(Path(path.name) / f.relative_to(path)), f.read_bytes())
                      for f in sorted(path.rglob("*")) if f.is_file()]
        else:
            files.append((path.name, path.read_bytes()))
        for side in (Path(rec.labels) if rec.labels else labels_path_for(path), scene_path_for(path)):
            if side.is_file():
                files.append((side.name, side.read_bytes()))
    except OSError as exc:
        raise InputFileError(rec.path, f"cannot be read to ship ({exc.strerror})") from None
    return Recording(rec.name, rec.path, rec.labels, tuple(files))


@contextlib.contextmanager
def _local(rec: Recording) -> Iterator[tuple[Path, Path | None]]:
    """The recording's path and labels path where this task runs: as given, or the shipped files
    written into a temporary folder (removed after); a shipped recording's errors name its own path."""
    if rec.files is None:
        yield Path(rec.path), None if rec.labels is None else Path(rec.labels)
        return
    tmp = Path(tempfile.mkdtemp(prefix="ringseg-shipped-"))
    try:
        for rel, data in rec.files:
            (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
            (tmp / rel).write_bytes(data)
        here = tmp / Path(rec.path).name
        try:
            yield here, None if rec.labels is None else tmp / Path(rec.labels).name
        except RingsegError as exc:
            where = exc.where.replace(str(here), rec.path).replace(str(tmp), str(Path(rec.path).parent))
            raise type(exc)(where, exc.what.replace(str(here), rec.path)) from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def source_summary(source: Any) -> SimpleNamespace | None:
    """What a perceiving fluent source did, as plain data (frames, hidden poses filled, missing
    frames, seconds perceiving), so it travels back without the source's replay; None otherwise."""
    if source is None or not getattr(source, "perceives", False):
        return None
    return SimpleNamespace(perceives=True, frames=source.frames, missing=source.missing,
                           max_offset_s=source.max_offset_s, seconds_perceive=source.seconds_perceive,
                           memory=SimpleNamespace(filled_=source.memory.filled_))


def segment_recording(rec: Recording, params: Any, make_source: Callable[..., Any]) -> Segmented:
    """One recording's task: read it, make its fluent source (``make_source(trace, path, where=name)``,
    the twin's replay and perception among them) and segment it (``segment_trace``)."""
    from ringseg.identify.pipeline import segment_trace
    from ringseg.io.recording import read_recording

    with _local(rec) as (path, labels):
        trace = read_recording(path, labels=labels)
        source = make_source(trace, path, where=rec.name)
        traces = segment_trace(trace, source, params, rec.name)
    return Segmented(traces, source_summary(source))


def segment_recordings(recs: Sequence[Recording], params: Any, make_source: Callable[..., Any], *,
                       workers: int | None = None, scheduler: str | None = None) -> tuple[list, list, Batch]:
    """:func:`segment_recording` of every recording (see :func:`run_each`): the tracks of those that
    succeeded in input order (for ``identify_segments``), their fluent sources' summaries, and the batch."""
    import functools

    params.check()
    batch = run_each(functools.partial(segment_recording, params=params, make_source=make_source), recs,
                     [r.name for r in recs], workers=workers, scheduler=scheduler, desc="identify")
    done = [s for s in batch.results if s is not None]
    return [t for s in done for t in s.traces], [s.source for s in done], batch
