"""Reading speed and memory: ``read_recording`` vs a plain ``rosbags`` deserialisation loop, same run.

Generates a two-arm, 10-minute, 100 Hz recording with ``write_recording`` (ROS 1 bag and MCAP), then
for each: the time of ``read_recording`` beside the time of ``for c, t, raw in reader.messages(...):
reader.deserialize(raw, c.msgtype)`` over the same messages, and the peak traced memory of
``read_recording`` (tracemalloc) beside the size of the arrays it returns. Also prints the write time.

Targets: ours <= 1.5x the loop; peak memory <= 3x the arrays.  ``python benchmarks/bench_read.py``

``--hours H`` measures memory on a long recording instead: a two-arm 100 Hz trace of H hours written
as CSV and as a ROS 1 bag, then for each the peak resident memory (``VmHWM`` of a fresh process,
reset after start-up through ``/proc/self/clear_refs``) of writing it (beyond the trace, generated
before the reset), of reading it, and of reading it then identifying it (unsupervised, kinematics
only: ``identify --mode unsupervised --frames none``), beside the size of the trace's arrays.
Targets: reading, and reading then identifying, within 2x the arrays (10 h: CSV read 1.18x, bag read
1.48x; read + identify: 1 h 2.27x CSV and bag, 2,881 segments; 10 h 1.80x CSV and bag, 28,801
segments; docs/io.md has where the peak is). ``--steps`` picks some of write, read, identify (write
is always run first: it makes the file).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rosbags.highlevel import AnyReader  # noqa: E402

from twin.example import example_trace  # noqa: E402
from ringseg.io import read_recording, write_recording  # noqa: E402


def plain_loop(path: Path, topics: set[str]) -> int:
    """The baseline: deserialise every message of ``topics`` with rosbags, nothing else."""
    n = 0
    with AnyReader([path]) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, _, raw in reader.messages(connections=conns):
            reader.deserialize(raw, conn.msgtype)
            n += 1
    return n


def array_bytes(trace) -> int:
    total = trace.time.nbytes
    for a in trace.arms.values():
        for f in ("joints", "jaw", "position", "orientation", "local_position", "local_orientation"):
            v = getattr(a, f)
            total += 0 if v is None else v.nbytes
    return total


def best_of(k: int, fn):
    times, out = [], None
    for _ in range(k):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    minutes, rate = 10.0, 100.0
    t0 = time.perf_counter()
    trace, _ = example_trace(seconds=60 * minutes, rate_hz=rate, frames_hz=0)
    trace = type(trace)(time=trace.time, arms=trace.arms)
    print(f"generated a two-arm {minutes:.0f}-minute {rate:.0f} Hz trace: {len(trace.time)} samples "
          f"({time.perf_counter() - t0:.2f} s)")
    with tempfile.TemporaryDirectory(prefix="ringseg-bench-") as d:
        for name in ("bench.bag", "bench.mcap"):
            path = Path(d) / name
            tw, _ = best_of(1, lambda: write_recording(trace, path))
            size = path.stat().st_size / 1e6
            t_ours, tr = best_of(2, lambda: read_recording(path))
            topics = set(tr.source.used_topics.values())
            t_loop, n_msgs = best_of(2, lambda: plain_loop(path, topics))
            tracemalloc.start()
            tr = read_recording(path)
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            arrays = array_bytes(tr)
            print(f"\n{name}: {size:.1f} MB, {n_msgs} messages on {len(topics)} topics; written in {tw:.2f} s")
            print(f"  read_recording          {t_ours:7.3f} s")
            print(f"  plain rosbags loop      {t_loop:7.3f} s   ratio ours/loop = {t_ours / t_loop:.2f} (target <= 1.5)")
            print(f"  peak traced memory      {peak / 1e6:7.1f} MB  arrays {arrays / 1e6:.1f} MB   "
                  f"ratio = {peak / arrays:.2f} (target <= 3)")


def _status_kb(key: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1])
    raise KeyError(key)


def _reset_peak() -> int:
    """Reset this process's peak resident memory to the current one; the current one (bytes)."""
    Path("/proc/self/clear_refs").write_text("5")
    return _status_kb("VmRSS") * 1024


def _long_trace(hours: float):
    trace, _ = example_trace(seconds=3600 * hours, rate_hz=100.0, frames_hz=0)
    return type(trace)(time=trace.time, arms=trace.arms)


def one_step(step: str, path: Path, hours: float) -> None:
    """In this (fresh) process: ``write`` or ``read`` ``path``; print the peak resident memory added (bytes)
    and the arrays' size."""
    from ringseg.identify.params import IdentifyParams
    from ringseg.identify.pipeline import identify
    from ringseg.io import read_recording, write_csv, write_recording

    if step == "write":
        trace = _long_trace(hours)
        before = _reset_peak()
        (write_csv if path.suffix == ".csv" else write_recording)(trace, path)
    else:
        params = IdentifyParams.for_inputs(kind="recordings", frames="none", mode="unsupervised")
        before = _reset_peak()
        trace = read_recording(path, labels=False)
        if step == "identify":
            ident = identify([trace], [None], params, [path.name])
            print(f"{sum(len(t.bounds) for t in ident.traces)} segments", file=sys.stderr)
    print(_status_kb("VmHWM") * 1024 - before, array_bytes(trace))


STEPS = ("write", "read", "identify")


def memory(hours: float, steps: tuple[str, ...] = STEPS, names: tuple[str, ...] = ("long.csv", "long.bag")) -> None:
    """Peak resident memory of writing, reading, and reading then identifying an ``hours``-long
    trace as CSV and as a bag, each step in a fresh process."""
    print(f"two-arm 100 Hz trace of {hours:g} h ({int(hours * 360000)} samples); ratio = peak RSS / arrays "
          "(write: added to the trace held; read, identify: target <= 2)")
    with tempfile.TemporaryDirectory(prefix="ringseg-bench-") as d:
        for name in names:
            path = Path(d) / name
            for step in ("write",) + tuple(s for s in steps if s != "write"):
                t0 = time.perf_counter()
                out = subprocess.run([sys.executable, __file__, "--step", step, "--path", str(path), "--hours", str(hours)],
                                     capture_output=True, text=True)
                if out.returncode:
                    raise SystemExit(f"{name} {step}: exit {out.returncode}\n{out.stderr.strip()[-2000:]}")
                peak, arrays = map(int, out.stdout.split())
                note = out.stderr.strip().splitlines()[-1] if out.stderr.strip() else ""
                print(f"  {name:9s} {step:8s} {time.perf_counter() - t0:7.1f} s  peak RSS +{peak / 1e6:8.1f} MB   "
                      f"arrays {arrays / 1e6:7.1f} MB   ratio {peak / arrays:5.2f}   file {path.stat().st_size / 1e6:8.1f} MB"
                      f"  {note}", flush=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--hours", type=float, default=None, help="measure memory on a recording this long")
    ap.add_argument("--steps", default=",".join(STEPS), help="with --hours: steps to measure (default: all)")
    ap.add_argument("--formats", default="csv,bag", help="with --hours: csv, bag or both (default: both)")
    ap.add_argument("--step", choices=STEPS, help=argparse.SUPPRESS)
    ap.add_argument("--path", type=Path, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.step:
        one_step(a.step, a.path, a.hours)
    elif a.hours is not None:
        memory(a.hours, tuple(a.steps.split(",")), tuple(f"long.{f}" for f in a.formats.split(",")))
    else:
        main()
