"""Identification time per standard-scenario trace (segmentation + classification, excluding
rendering and perception), beside the whole pipeline's time with twin frames.

Makes N standard executions in the twin (seeded), then:
1. ``identify`` with a precomputed fluent table (truth frames read once beforehand), repeated R
   times; per trace: its segmentation + features, plus its share of the dataset's classification;
2. the kinematic fluent source (``--frames kinematic``: its atoms computed from each trace at
   construction), R times, its median per trace;
3. the whole pipeline once with ``--frames twin`` sources (replay + render + perception at each
   candidate), reporting the time per trace and where it went.

Run: ``python benchmarks/bench_identify.py [--traces 6] [--repeat 7] [--no-twin] [--mode unsupervised]``.
Prints figures and the ratio to the paper's 450 ms per trace. In unsupervised mode the same traces are
also identified without the grammar prior (``grammar="off"``), alternating with the default in each
repeat, as the baseline of the same run.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ringseg.evaluation.tables import PAPER_TIME_S  # noqa: E402
from ringseg.fluents.kinematic import kinematic_sources
from ringseg.identify.params import IdentifyParams  # noqa: E402
from ringseg.identify.pipeline import identify  # noqa: E402
from twin.execute import execute  # noqa: E402
from twin.fluent_source import TwinFluents  # noqa: E402
from twin.scenarios import make_scenario  # noqa: E402

OPERATORS = ("novice", "intermediate", "expert")
#: The default parameters for twin recordings with fluents (prototype mode).


def fluent_table(trace, scene, step_s: float = 0.02):
    """Truth fluents every ``step_s`` (one replay), as a lookup callable."""
    rep = TwinFluents(trace, scene, render=False)
    ts = np.arange(trace.time[0], trace.time[-1], step_s)
    fl = [rep(t) for t in ts]
    return lambda t: fl[min(int(np.searchsorted(ts, t)), len(fl) - 1)]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--traces", type=int, default=6)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--no-twin", action="store_true", help="skip the whole-pipeline run with twin frames")
    ap.add_argument("--mode", default="prototype", choices=("prototype", "unsupervised"))
    args = ap.parse_args()
    params = IdentifyParams.for_inputs(kind="recordings", frames="truth", mode=args.mode)
    runs = []
    for i in range(args.traces):
        sc = make_scenario("standard", i)
        ex = execute(sc, OPERATORS[i % 3], i)
        runs.append((ex.trace, sc.scene))
    lengths = [tr.duration for tr, _ in runs]
    print(f"{len(runs)} standard traces, {np.mean(lengths):.1f} s on average "
          f"({min(lengths):.1f}-{max(lengths):.1f} s), {np.mean([len(tr.segments) for tr, _ in runs]):.0f} actions each")
    tables = [fluent_table(tr, scene) for tr, scene in runs]
    traces = [tr for tr, _ in runs]
    per_trace, baseline = [], []
    for _ in range(args.repeat):
        ident = identify(traces, tables, params)
        per_trace.append(ident.per_trace_ms())
        if args.mode == "unsupervised":
            baseline.append(identify(traces, tables, replace(params, grammar="off")).per_trace_ms())
    per_trace = np.asarray(per_trace)
    if baseline:
        print(f"unsupervised without the grammar prior (same run): median {float(np.median(baseline)):.1f} ms per trace")
    med = float(np.median(per_trace))
    best = float(np.median(per_trace.min(axis=0)))
    print(f"identification (segmentation + features + classification share): median {med:.1f} ms per trace, "
          f"max {per_trace.max():.1f} ms, median of per-trace best {best:.1f} ms")
    print(f"  paper: {1000 * PAPER_TIME_S['average']:.0f} ms average -> ratio paper/ours = "
          f"{1000 * PAPER_TIME_S['average'] / med:.0f}x; target <= 20 ms: {'met' if med <= 20 else 'NOT met'}")
    seg_ms = float(np.median([t.seconds * 1000 for t in ident.traces]))
    print(f"  of which segmentation + features: {seg_ms:.1f} ms median; classification of all "
          f"{len(ident.truth)} segments: {1000 * ident.classify_seconds:.1f} ms")
    kin_ms = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        kinematic_sources(traces)
        kin_ms.append(1000 * (time.perf_counter() - t0) / len(traces))
    print(f"kinematic fluent source (--frames kinematic): median {float(np.median(kin_ms)):.2f} ms per trace; "
          f"target <= 5 ms: {'met' if np.median(kin_ms) <= 5 else 'NOT met'}")
    if not args.no_twin:
        srcs = [TwinFluents(tr, scene, render=True) for tr, scene in runs]
        t0 = time.perf_counter()
        ident = identify(traces, srcs, params)
        total = time.perf_counter() - t0
        frames = sum(s.frames for s in srcs)
        print(f"whole pipeline with twin frames: {1000 * total / len(runs):.0f} ms per trace "
              f"({frames / len(runs):.0f} frames per trace; replay + render "
              f"{sum(s.seconds_replay for s in srcs) / len(runs):.2f} s, perception + fluents {sum(s.seconds_perceive for s in srcs) / len(runs):.2f} s per trace; "
              f"{1000 * sum(s.seconds_perceive for s in srcs) / max(frames, 1):.0f} ms perception per frame, paper 90 ms)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
