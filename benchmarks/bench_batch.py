"""Many recordings in this process and on a local Dask cluster: the speed-up and the same result.

Makes Test A for seeds 0-2 (9 recordings each) and takes the first N recordings (default 24), then
segments them with ``--frames twin`` sources (replay, rendering and perception at each candidate:
the expensive part) twice in the same run: in this process (``--workers 1``) and on a local cluster
of ``--workers`` single-threaded processes (:mod:`ringseg.batch`). Both are classified together
(``identify_segments``) and written as ``result.json``; the two must be the same bytes. Timed: from
the recordings' paths to the classification (reading, twin, segmentation, gathering); the cluster
is started before its run and its start-up printed apart. Prints each run's wall time, the speed-up,
the machine's load average (timings on a loaded machine say little) and the peak resident memory of
each worker (fresh workers: this run's alone).

Run: ``python benchmarks/bench_batch.py [--recordings 24] [--workers 2] [--frames twin|truth] [--keep DIR]``.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import json
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ringseg import batch  # noqa: E402
from ringseg.identify.params import IdentifyParams  # noqa: E402
from ringseg.identify.pipeline import identify_segments  # noqa: E402
from ringseg.io import write_recording  # noqa: E402
from ringseg.io.result import result_json  # noqa: E402
from twin.dataset import make_dataset  # noqa: E402
from twin.fluent_source import fluent_source  # noqa: E402

SEEDS = (0, 1, 2)


def recordings(root: Path, n: int, workers: int) -> list[str]:
    """The first ``n`` recordings of Test A for :data:`SEEDS`, made under ``root`` (kept if there)."""
    paths: list[str] = []
    for seed in SEEDS:
        folder = root / f"test-a-{seed}"
        if not (folder / "manifest.json").is_file():
            make_dataset("test-a", seed, folder, write_recording, map_=batch.mapper(workers, desc="test-a executions"))
        paths += [str(p) for p in sorted(folder.glob("*.bag"))]
    return paths[:n]


def children_cpu() -> float:
    """CPU seconds (user + system) so far of this process's child processes that are alive (the
    cluster's workers)."""
    import psutil

    total = 0.0
    for child in psutil.Process().children(recursive=True):
        with contextlib.suppress(psutil.Error):
            t = child.cpu_times()
            total += t.user + t.system
    return total


def run(paths: list[str], frames: str, workers: int, scheduler: str | None = None) -> tuple[bytes, float, batch.Batch]:
    """Segment and classify ``paths`` in this process (``workers`` 1) or on the cluster at
    ``scheduler``: result.json's bytes, wall seconds (reading, segmenting, gathering, classifying),
    the batch."""
    params = IdentifyParams.for_inputs(kind="recordings", frames=frames)
    t0 = time.perf_counter()
    done = batch.segment_recordings(batch.recordings(paths), params, functools.partial(fluent_source, frames=frames),
                                    workers=workers, scheduler=scheduler)
    ident = identify_segments([t for s in done.results if s is not None for t in s.traces], params)
    seconds = time.perf_counter() - t0
    if done.failures:
        raise SystemExit("; ".join(f"{f.name}: {f.error}" for f in done.failures))
    return json.dumps(result_json(ident, frames), indent=1).encode(), seconds, done


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--recordings", type=int, default=24, help="how many recordings (default 24, at most 27)")
    ap.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    ap.add_argument("--frames", default="twin", choices=("twin", "truth"))
    ap.add_argument("--keep", type=Path, default=None, help="make (or reuse) the datasets here, not in a temporary folder")
    args = ap.parse_args()
    if args.workers < 2:
        ap.error(f"--workers: expected a whole number >= 2, got {args.workers}")
    with tempfile.TemporaryDirectory(prefix="ringseg-bench-batch-") as tmp:
        root = args.keep or Path(tmp)
        paths = recordings(root, args.recordings, args.workers)
        load0 = os.getloadavg()
        c0 = time.process_time()
        serial, t_serial, _ = run(paths, args.frames, 1)
        cpu_serial = time.process_time() - c0
        t0 = time.perf_counter()
        with batch.local_cluster(args.workers) as client:  # fresh workers: their peak memory is this run's
            t_start = time.perf_counter() - t0
            c0, w0 = time.process_time(), children_cpu()
            parallel, t_parallel, done = run(paths, args.frames, args.workers, client.scheduler.address)
            cpu_here, cpu_workers = time.process_time() - c0, children_cpu() - w0
        load1 = os.getloadavg()
    print(f"{len(paths)} recordings (Test A seeds {SEEDS[0]}-{SEEDS[-1]}), frames {args.frames}")
    print(f"in this process: {t_serial:7.1f} s")
    print(f"{done.workers} workers:     {t_parallel:7.1f} s   speed-up {t_serial / t_parallel:.2f}x "
          f"(cluster start-up {t_start:.1f} s before, not counted; {t_serial / (t_parallel + t_start):.2f}x with it)")
    print(f"CPU seconds: in this process {cpu_serial:.1f}; with workers {cpu_workers:.1f} in the workers "
          f"and {cpu_here:.1f} here (gathering, classifying, the scheduler); on {args.workers} idle cores that "
          f"would be a speed-up of about {cpu_serial / (cpu_workers / args.workers + cpu_here):.2f}x")
    print(f"result.json identical: {serial == parallel}")
    print(f"load average (1, 5, 15 min) before {load0[0]:.1f} {load0[1]:.1f} {load0[2]:.1f}, "
          f"after {load1[0]:.1f} {load1[1]:.1f} {load1[2]:.1f} on {os.cpu_count()} cores")
    for worker, mb in sorted(done.peak_mb.items()):
        print(f"peak memory of worker {worker}: {mb:.0f} MB")
    return 0 if serial == parallel else 1


if __name__ == "__main__":
    raise SystemExit(main())
