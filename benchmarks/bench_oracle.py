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

Run: ``python benchmarks/bench_oracle.py /work/shared/data/jigsaws/Knot_Tying [--surgeons BCDE]
[--frames kinematic] [--set NAME=VALUE]``.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_segmenters import parse_set, surgeons_subset

from ringseg.evaluation.evaluate import evaluate
from ringseg.identify.features import segment_features
from ringseg.identify.params import IdentifyParams
from ringseg.identify.pipeline import (
    Identification,
    TraceSegments,
    class_list,
    identify_segments,
    segment_trace,
)
from ringseg.io.inputs import load_inputs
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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("path")
    ap.add_argument("--surgeons", default=None)
    ap.add_argument("--frames", default="kinematic")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="an identification parameter, e.g. alpha=0.3 (repeatable)")
    args = ap.parse_args()
    inputs = load_inputs([args.path])
    if args.surgeons:
        inputs = surgeons_subset(inputs, args.surgeons)
    labels = [s.action for t in inputs.traces for s in (t.segments or ())]
    params = IdentifyParams.for_inputs(kind=inputs.kind, frames=args.frames, n_classes=len(class_list(labels)),
                                       mode="prototype", **parse_set(args.set))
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
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
