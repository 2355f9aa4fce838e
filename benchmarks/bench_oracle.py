"""Where JIGSAWS loses its score: segmentation or classification (an oracle study, not a product feature).

On one input (a JIGSAWS task folder, ``--surgeons`` to keep some surgeons' trials), with the
default identification for ``--frames``, prototype mode, each row scored by ``ringseg evaluate``'s
measures (found / true segments, edit, F1@{10,25,50}, boundary P / R at 0.5 s):

- ``ours``: the default segmentation and classification;
- ``ours segments, true labels``: each found segment labelled by the true gesture it overlaps most
  (the best any classification can do on our segments);
- ``true segments``: the true gesture boundaries as the changepoints (fluents and features
  recomputed there), classified by prototype mode (ours, and the f1-only baseline);
- ``nearest seed`` / ``reference sequence``: prototype mode's classification without and with its
  sequence prior (``sequence="off"`` / ``"viterbi"``, :mod:`ringseg.identify.sequence_prior`).

``--errors`` adds where the found boundaries are: each changepoint by what cut it (an arm's jaw
closing or opening, or its motion), the share within 0.5 s of a true boundary and the median signed
offset (found - true, s) of those within 2 s; and each true transition (previous -> next action),
the share a changepoint reaches within 0.5 s and the median distance to the nearest one.

``--events`` reads two rules off the jaw events (each jaw's ``anchors="jaw-only"`` events, an event a
hit within 0.5 s of a true boundary), before any is written into the segmentation: re-grips (a jaw
opens and closes again with its tool under 5, 10 or 20 mm from where it opened), their count and
hit share against all events'; and one change of both jaws' joint state (an event dropped when the
other jaw's next event follows within 1-2.5 s, the later kept), the spaced cuts' count and boundary
P / R (one-to-one, before the fluent filter) against every event's.

Run: ``python benchmarks/bench_oracle.py /work/shared/data/jigsaws/Knot_Tying [--surgeons BCDE]
[--frames kinematic] [--set NAME=VALUE] [--errors] [--events]``.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from itertools import pairwise
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_segmenters import parse_set, surgeons_subset

from ringseg.evaluation.evaluate import evaluate
from ringseg.evaluation.metrics import boundary_counts, true_boundaries
from ringseg.identify.adaptive import jaw_scales, signature_jaw_events
from ringseg.identify.confirmed_events import confirm_events
from ringseg.identify.features import segment_features
from ringseg.identify.params import IdentifyParams
from ringseg.identify.pipeline import (
    Identification,
    TraceSegments,
    class_list,
    identify_segments,
    segment_trace,
)
from ringseg.identify.segmentation import changepoint_features
from ringseg.identify.spacing import space_candidates
from ringseg.io.inputs import Inputs, load_inputs
from twin.fluent_source import fluent_sources


def true_tracks(inputs, sources, params: IdentifyParams) -> list[TraceSegments]:
    """Each trace cut at its true gesture starts (after the first): Algorithm 1's preprocessing,
    the fluents and features recomputed at those changepoints."""
    out = []
    for tr, src, name in zip(inputs.traces, sources, inputs.names):
        ts = segment_trace(tr, src, params, name)[0]
        seg = ts.segmentation
        cuts = np.array([s.start for s in sorted(tr.segments, key=lambda s: s.start)][1:], dtype=float)
        seg = replace(seg, changepoints=cuts)
        bounds = seg.bounds()
        fluents = [src(a) if src is not None else None for a, _ in bounds]
        sig = tr.signature(allow_missing=True)
        feats = segment_features(seg.time, seg.filtered, bounds, fluents, seg.active, params.features,
                                 raw=sig.values, arms=sig.arms)
        out.append(replace(ts, segmentation=seg, bounds=bounds, fluents=fluents, features=feats))
    return out


def scored(ident: Identification, labels: list | None = None) -> dict:
    """``evaluate`` of ``ident`` with its labels replaced by ``labels`` (None: as classified)."""
    if labels is not None:
        ident = replace(ident, ours=replace(ident.ours, labels=list(labels)))
    return evaluate(ident, 0.5)


def cut_kind(ts: TraceSegments, columns: tuple[int, ...], i: int) -> str:
    """What cut a changepoint at sample ``i``: ``"<arm> jaw closes|opens"`` for a jaw column (the
    low-passed jaw's direction over 0.2 s either side), ``"<arm> motion"`` otherwise."""
    seg = ts.segmentation
    jaws = [j for j in columns if j % 8 == 7]
    if not columns:
        return "-"
    j = jaws[0] if jaws else columns[0]
    arm = ts.arms[j // 8]
    if not jaws:
        return f"{arm} motion"
    w = max(1, round(0.2 / float(np.median(np.diff(seg.time)))))
    x = seg.filtered[:, j]
    return f"{arm} jaw {'closes' if x[min(i + w, len(x) - 1)] < x[max(i - w, 0)] else 'opens'}"


def boundary_errors(inputs: Inputs, found: list[TraceSegments], params: IdentifyParams, tolerance: float = 0.5) -> None:
    """Print the found boundaries by what cut them and the true transitions by how often they are
    reached (the module docstring's ``--errors``); one track per trace (a joint timeline)."""
    kinds: dict[str, list[float]] = {}
    moves: dict[str, list[float]] = {}
    for tr, ts in zip(inputs.traces, found):
        seg = ts.segmentation
        true = sorted(tr.segments or (), key=lambda s: s.start)
        tb = np.array(true_boundaries([(s.start, s.end, s.action) for s in true], seg.time[0], seg.time[-1]))
        cps = np.asarray(seg.changepoints, dtype=float)
        for c, cols in zip(cps, changepoint_features(seg, params.segmentation)):
            off = c - tb[np.argmin(np.abs(c - tb))] if len(tb) else np.inf
            kinds.setdefault(cut_kind(ts, cols, int(np.searchsorted(seg.time, c))), []).append(off)
        for a, b in pairwise(true):
            x = 0.5 * (a.end + b.start)
            moves.setdefault(f"{a.action} -> {b.action}", []).append(np.min(np.abs(cps - x)) if len(cps) else np.inf)
    print(f"\n{'cut by':<24} {'n':>4} {'<=0.5 s':>8} {'offset':>7}")
    for k, v in sorted(kinds.items()):
        v = np.asarray(v)
        near = v[np.abs(v) <= 2]
        print(f"{k:<24} {len(v):>4} {100 * np.mean(np.abs(v) <= tolerance):>7.1f}% "
              f"{np.median(near) if len(near) else np.nan:>+7.2f}")
    print(f"\n{'true transition':<24} {'n':>4} {'reached':>8} {'nearest':>7}")
    for k, v in sorted(moves.items(), key=lambda kv: -len(kv[1])):
        v = np.asarray(v)
        print(f"{k:<24} {len(v):>4} {100 * np.mean(v <= tolerance):>7.1f}% {np.median(v):>7.2f}")


def _trace_events(tr, ts: TraceSegments, params: IdentifyParams) -> list[tuple[float, int, bool]]:
    """(time s, slot, closing) of each jaw's events as ``anchors="jaw-only"`` finds them, by time."""
    seg = ts.segmentation
    sig = tr.signature(allow_missing=True)
    out = []
    for j, times, kinds in signature_jaw_events(seg.time, seg.filtered, jaw_scales(sig.values), sig.arms,
                                                params.segmentation.min_spacing_s):
        out.extend((float(x), j // 8, k.endswith("closes")) for x, k in zip(times, kinds))
    return sorted(out)


def event_rules(inputs: Inputs, found: list[TraceSegments], params: IdentifyParams, tolerance: float = 0.5) -> None:
    """Print the module docstring's ``--events`` tables (one track per trace)."""
    regrip = {mm: [0, 0] for mm in (5, 10, 20)}  # events, hits
    every = [0, 0]
    joint = {d: [0, 0, 0] for d in (0.0, 1.0, 1.5, 2.0, 2.5)}  # matched, cuts, true boundaries
    for tr, ts in zip(inputs.traces, found):
        seg = ts.segmentation
        true = sorted(tr.segments or (), key=lambda s: s.start)
        tb = np.array(true_boundaries([(s.start, s.end, s.action) for s in true], seg.time[0], seg.time[-1]))
        events = _trace_events(tr, ts, params)
        hit = [bool(len(tb)) and float(np.min(np.abs(tb - x))) <= tolerance for x, _, _ in events]
        every = [every[0] + len(events), every[1] + sum(hit)]
        raw = tr.signature(allow_missing=True).values
        for mm, acc in regrip.items():
            flagged = set()
            for slot in {s for _, s, _ in events}:
                mine = [(i, x, c) for i, (x, s, c) in enumerate(events) if s == slot]
                for (i, x1, c1), (k, x2, c2) in pairwise(mine):
                    p1, p2 = raw[np.searchsorted(seg.time, [x1, x2]), 8 * slot:8 * slot + 3]
                    if not c1 and c2 and 1000 * np.linalg.norm(p2 - p1) < mm:
                        flagged |= {i, k}
            acc[0] += len(flagged)
            acc[1] += sum(hit[i] for i in flagged)
        times = np.array([x for x, _, _ in events])
        slots = np.array([s for _, s, _ in events])
        for d, acc in joint.items():
            drop = np.r_[(np.diff(times) < d) & (slots[1:] != slots[:-1]), False] if len(times) else np.zeros(0, bool)
            kept = times[~drop]
            cuts = space_candidates(kept, float(seg.time[0]), float(seg.time[-1]), params.segmentation, np.ones(len(kept)))
            acc[:] = [a + b for a, b in zip(acc, boundary_counts(cuts, tb, tolerance))]
    print(f"\njaw events: {every[0]}, {100 * every[1] / max(every[0], 1):.1f} % within {tolerance} s of a true boundary")
    for mm, (n, h) in regrip.items():
        print(f"  re-grips under {mm:>2} mm: {n:>4} events, {100 * h / max(n, 1):5.1f} % within {tolerance} s")
    print(f"\n{'joint state within':<20} {'cuts':>5} {'P/R @0.5s':>12}")
    for d, (m, n_p, n_t) in joint.items():
        print(f"{d:>6.1f} s{'':<12} {n_p:>5} {100 * m / max(n_p, 1):>5.1f}/{100 * m / max(n_t, 1):<5.1f}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("path")
    ap.add_argument("--surgeons", default=None)
    ap.add_argument("--frames", default="kinematic")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="an identification parameter, e.g. alpha=0.3 (repeatable)")
    ap.add_argument("--errors", action="store_true", help="where the found boundaries are (module docstring)")
    ap.add_argument("--events", action="store_true", help="rules read off the jaw events (module docstring)")
    args = ap.parse_args()
    inputs = load_inputs([args.path])
    if args.surgeons:
        inputs = surgeons_subset(inputs, args.surgeons)
    labels = [s.action for t in inputs.traces for s in (t.segments or ())]
    params = IdentifyParams.for_inputs(kind=inputs.kind, frames=args.frames, n_classes=len(class_list(labels)),
                                       mode="prototype", **parse_set(args.set))
    params = confirm_events(params, inputs.traces[params.reference])  # as identify does before segmenting
    sources = fluent_sources(inputs, args.frames)
    found = [t for tr, src, name in zip(inputs.traces, sources, inputs.names)
             for t in segment_trace(tr, src, params, name)]
    true = true_tracks(inputs, sources, params)
    nearest, prior = replace(params, sequence="off"), replace(params, sequence="viterbi")
    ours = identify_segments(found, nearest)
    truth = identify_segments(true, nearest)
    rows = [("ours, nearest seed", scored(ours)),
            ("ours segments, true labels", scored(ours, [t if t is not None else c for t, c in
                                                         zip(ours.truth, ours.ours.labels)])),
            ("ours, reference sequence", scored(identify_segments(found, prior))),
            ("true segments, nearest seed", scored(truth)),
            ("true segments, f1-only", scored(truth, truth.baseline.labels)),
            ("true segments, reference sequence", scored(identify_segments(true, prior)))]
    print(f"{'rows':<36} {'found/true':>10} {'edit':>6} {'F1@10/25/50':>16} {'P/R @0.5s':>12}")
    for name, r in rows:
        f1 = "/".join(f"{v:.1f}" for v in r["f1_at"].values())
        print(f"{name:<36} {r['segments']['found']:>5}/{r['segments']['true']:<4} {r['edit_score']:>6.1f} {f1:>16} "
              f"{r['boundary']['precision']:>5.1f}/{r['boundary']['recall']:<5.1f}")
    one_track = len(found) == len(inputs.traces)
    if args.errors and one_track:
        boundary_errors(inputs, found, params)
    if args.events and one_track:
        event_rules(inputs, found, params)
    if (args.errors or args.events) and not one_track:
        print("--errors, --events: need one timeline per trace (these traces were cut into per-arm tracks)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
