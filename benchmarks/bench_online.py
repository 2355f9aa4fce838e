"""Online identification against the offline result and the truth, its delay, CPU and memory.

    python3 benchmarks/bench_online.py [--dataset DIR] [--frames truth,twin] [--hour]

DIR: a dataset folder (default: Test C seed 0, made in /tmp when missing). Per frame source: the
offline identification of every execution (prototype mode, reference execution 0), and the online
identifier fitted on execution 0 alone, each execution streamed through it in chunks of 0.25 s.
Printed: the decision delay (decided_at minus the true end nearest the segment's end; the last
segment of each execution, closed by the stream's end, left out) median and p95; F1@25 between the
online and the offline segmentations (per recording and track) and the action agreement on matched
segments (each online segment and the offline one of its track overlapping it most, IoU >= 0.5);
F1@25, matching and exclusive F1 of each against the truth; CPU per second of stream; with
``--hour``, the RSS after 1 minute and after 1 hour of a synthetic stream.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ringseg.evaluation.metrics import exclusive_scores, f1_from_counts, matching_score, overlap_counts  # noqa: E402
from ringseg.identify.params import IdentifyParams  # noqa: E402
from ringseg.identify.pipeline import identify, overlap_labels  # noqa: E402
from ringseg.io.inputs import load_inputs  # noqa: E402
from ringseg.online.identifier import OnlineIdentifier, run_trace  # noqa: E402

CHUNK = 25  # samples per push: 0.25 s at 100 Hz, the identifier's hop


class _Timed:
    """A fluent source timed apart (the twin's replay and perception are not the identifier's CPU)."""

    def __init__(self, source):
        self.source, self.seconds = source, 0.0

    def __call__(self, t: float):
        t0 = time.process_time()
        try:
            return self.source(t)
        finally:
            self.seconds += time.process_time() - t0


class _Recorder:
    """A fluent source that records the times asked and has no frame (the changepoint is kept)."""

    def __init__(self):
        self.times: list[float] = []

    def __call__(self, t: float):
        self.times.append(float(t))
        return None


def _truth(trace, track):
    return [(s.start, s.end, s.action) for s in (trace.segments or []) if track is None or s.arm == track]


def _iou(a, b):
    inter = max(0.0, min(a[1], b[1]) - max(a[0], b[0]))
    union = max(a[1], b[1]) - min(a[0], b[0])
    return inter / union if union > 0 else 0.0


def run(dataset: Path, frames: str) -> dict:
    from twin.fluent_source import fluent_sources

    inp = load_inputs([dataset])
    params = IdentifyParams.for_inputs(kind=inp.kind, frames=frames)
    off = identify(inp.traces, fluent_sources(inp, frames), params, inp.names)
    k = 0
    offline: dict = {}
    for tr in off.traces:
        n = len(tr.bounds)
        offline[(tr.name, tr.track)] = [(a, b, lab) for (a, b), lab in zip(tr.bounds, off.ours.labels[k:k + n])]
        k += n
    oi = OnlineIdentifier(params).fit(inp.traces[0], [fluent_sources(inp, frames)[0]])
    online: dict = {}
    delays, cpu, stream_s = [], 0.0, 0.0
    for trace, name, src in zip(inp.traces, inp.names, fluent_sources(inp, frames)):
        if frames == "twin":  # frames are rendered at the changepoints the spacing decides (fluent-free)
            rec = _Recorder()
            run_trace(oi, trace, rec, CHUNK)
            src.prefetch([float(trace.time[0]), *rec.times])
        timed = _Timed(src)
        t0 = time.process_time()
        segs = run_trace(oi, trace, timed, CHUNK)
        cpu += time.process_time() - t0 - timed.seconds
        stream_s += float(trace.time[-1] - trace.time[0])
        ends = np.array(sorted({s.end for s in trace.segments or []}))
        last = max(s.end for s in segs)
        for s in segs:
            online.setdefault((name, s.track), []).append((s.start, s.end, s.action))
            if s.end < last and len(ends):
                true_end = ends[np.argmin(np.abs(ends - s.end))]
                delays.append(s.decided_at - true_end)
    keys = sorted(set(offline) | set(online), key=str)
    on_off = np.zeros(3, dtype=int)
    agree = matched = 0
    for key in keys:
        o, f = sorted(online.get(key, [])), sorted(offline.get(key, []))
        on_off += overlap_counts(o, f, 0.25)
        for seg in o:
            best = max(f, key=lambda g: _iou(seg, g), default=None)
            if best is not None and _iou(seg, best) >= 0.5:
                matched += 1
                agree += seg[2] == best[2]
    by_name = {n: t for n, t in zip(inp.names, inp.traces)}

    def vs_truth(result: dict) -> dict:
        counts = np.zeros(3, dtype=int)
        labels_true, labels_pred = [], []
        for (name, track), segs in result.items():
            truth = _truth(by_name[name], track)
            counts += overlap_counts(sorted(segs), truth, 0.25)
            labels_true += overlap_labels([(a, b) for a, b, _ in segs], truth)
            labels_pred += [lab for _, _, lab in segs]
        ms = []
        for (name, track), segs in result.items():
            ms.append(matching_score(_truth(by_name[name], track), [(a, b) for a, b, _ in segs]))
        keep = [i for i, t in enumerate(labels_true) if t is not None]
        excl = exclusive_scores([labels_true[i] for i in keep], [labels_pred[i] for i in keep],
                                sorted({labels_true[i] for i in keep}))
        return {"f1_at_25": f1_from_counts(*counts), "segments": sum(len(s) for s in result.values()),
                "exclusive_f1": excl["average"]["f1"],
                "matching": float(np.mean([m["average"] for m in ms]))}

    d = np.asarray(delays)
    return {"frames": frames, "delay_median": float(np.median(d)), "delay_p95": float(np.percentile(d, 95)),
            "f1_at_25_online_vs_offline": f1_from_counts(*on_off),
            "action_agreement": 100.0 * agree / max(matched, 1), "matched": matched,
            "online": vs_truth(online), "offline": vs_truth(offline),
            "cpu_ms_per_s": 1000.0 * cpu / stream_s, "stream_s": stream_s}


def rss_mb() -> float:
    """The resident set size now (MB), from /proc."""
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) / 1024.0


def hour_stream(dataset: Path) -> dict:
    """A synthetic 1-hour stream: the reference execution played over and over, clock continuing;
    RSS after 1 minute and after 1 hour, CPU per second."""
    inp = load_inputs([dataset])
    params = IdentifyParams.for_inputs(kind=inp.kind, frames="none")
    oi = OnlineIdentifier(params).fit(inp.traces[0]).start(None)
    sig = inp.traces[0].signature(allow_missing=True)
    period = float(sig.time[-1] - sig.time[0]) + 0.01
    t_stream, rss_1min, n_segments = 0.0, None, 0
    cpu0 = time.process_time()
    lap = 0
    while t_stream < 3600.0:
        for i in range(0, len(sig.time), CHUNK):
            t = sig.time[i:i + CHUNK] + lap * period
            n_segments += len(oi.push(t, sig.values[i:i + CHUNK]))
            t_stream = float(t[-1])
            if rss_1min is None and t_stream >= 60.0:
                rss_1min = rss_mb()
            if t_stream >= 3600.0:
                break
        lap += 1
    cpu = time.process_time() - cpu0
    return {"rss_1min_mb": rss_1min, "rss_1h_mb": rss_mb(), "segments": n_segments,
            "cpu_ms_per_s": 1000.0 * cpu / t_stream, "buffers_kb": oi.segmenter_.nbytes() / 1024}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", type=Path, default=Path("/tmp/ringseg-bench-online/test-c-0"))
    ap.add_argument("--frames", default="truth,twin")
    ap.add_argument("--hour", action="store_true")
    args = ap.parse_args()
    if not (args.dataset / "manifest.json").exists():
        subprocess.run([sys.executable, "-m", "ringseg", "dataset", "test-c", "--seed", "0", "--out",
                        str(args.dataset)], check=True)
    for frames in args.frames.split(","):
        r = run(args.dataset, frames)
        print(f"frames {frames}: delay median {r['delay_median']:.2f} s, p95 {r['delay_p95']:.2f} s; "
              f"online vs offline F1@25 {r['f1_at_25_online_vs_offline']:.1f} %, action agreement "
              f"{r['action_agreement']:.1f} % of {r['matched']} matched; CPU {r['cpu_ms_per_s']:.2f} ms per s "
              f"of stream ({r['stream_s']:.0f} s)")
        for who in ("online", "offline"):
            v = r[who]
            print(f"  {who:8s} vs truth: F1@25 {v['f1_at_25']:.1f}, matching {v['matching']:.1f}, "
                  f"exclusive F1 {v['exclusive_f1']:.1f}, {v['segments']} segments")
    if args.hour:
        h = hour_stream(args.dataset)
        print(f"1-hour stream: RSS {h['rss_1min_mb']:.1f} MB after 1 min, {h['rss_1h_mb']:.1f} MB after 1 h "
              f"({100 * (h['rss_1h_mb'] / h['rss_1min_mb'] - 1):+.1f} %), {h['segments']} segments, "
              f"CPU {h['cpu_ms_per_s']:.2f} ms per s, buffers {h['buffers_kb']:.0f} kB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
