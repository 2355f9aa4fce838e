"""Where JIGSAWS loses its score: segmentation or classification (an oracle study, not a product feature).

On one input (a JIGSAWS task folder, ``--surgeons`` to keep some surgeons' trials), with the
default identification for ``--frames``, prototype mode, each row scored by ``ringseg evaluate``'s
measures (found / true segments, edit, F1@{10,25,50}, boundary P / R at 0.5 s):

- ``ours``: the default segmentation and classification;
- ``ours segments, true labels``: each found segment labelled by the true gesture it overlaps most
  (the best any classification can do on our segments);
- ``true segments``: the true gesture boundaries as the changepoints (fluents and features
  recomputed there), classified by prototype mode (ours, and the f1-only baseline);
- ``+ reference sequence``: the same segments relabelled by a sequence prior learned from the
  reference trial alone, the only labels prototype mode reads: transitions between different
  gestures in proportion to their counts in the reference's true sequence + 1; a segment stays in
  its gesture with the probability ``1 - true / found`` of the reference trial (how much the
  segmentation over-cuts there); emission cost the z-scored distance to each seed (one standard
  deviation per nat), decoded by Viterbi (:func:`ringseg.identify.grammar.viterbi`).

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
from ringseg.identify.classify import _zscored
from ringseg.identify.features import segment_features
from ringseg.identify.grammar import pair_counts, viterbi
from ringseg.identify.params import IdentifyParams
from ringseg.identify.pipeline import (
    Identification,
    TraceSegments,
    class_list,
    executions,
    identify,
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


def sequence_prior(ident: Identification) -> list[str]:
    """The labels of ``ident``'s segments decoded with the reference trial's gesture sequence (module doc)."""
    seeds = ident.ours.seeds
    classes = list(seeds)
    index = {c: i for i, c in enumerate(classes)}
    cost = _zscored(ident.distances.mixed()[:, [seeds[c] for c in classes]])
    execution = np.array([e for e, t in zip(executions(ident.traces), ident.traces) for _ in t.bounds])
    ref = next(t for e, t in zip(executions(ident.traces), ident.traces) if e == ident.params.reference)
    gestures = np.array([index[s[2]] for s in sorted(ref.truth) if s[2] in index])
    counts = pair_counts(gestures, np.zeros(len(gestures)), len(classes)) + 1.0
    np.fill_diagonal(counts, 0.0)
    stay = max(0.0, 1.0 - len(ref.truth) / int((execution == ident.params.reference).sum()))
    trans = (1.0 - stay) * counts / counts.sum(axis=1, keepdims=True) + stay * np.eye(len(classes))
    path = viterbi(cost, np.log(np.maximum(trans, 1e-12)), execution)
    return [classes[p] for p in path]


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
                    help="an identification parameter, e.g. anchors=jaw-only (repeatable)")
    args = ap.parse_args()
    inputs = load_inputs([args.path])
    if args.surgeons:
        inputs = surgeons_subset(inputs, args.surgeons)
    labels = [s.action for t in inputs.traces for s in (t.segments or ())]
    params = IdentifyParams.for_inputs(kind=inputs.kind, frames=args.frames, n_classes=len(class_list(labels)),
                                       mode="prototype", **parse_set(args.set))
    sources = fluent_sources(inputs, args.frames)
    ours = identify(inputs.traces, sources, params, inputs.names)
    truth = identify_segments(true_tracks(inputs, sources, params), params)
    rows = [("ours", scored(ours)),
            ("ours segments, true labels", scored(ours, [t if t is not None else c for t, c in
                                                         zip(ours.truth, ours.ours.labels)])),
            ("ours + reference sequence", scored(ours, sequence_prior(ours))),
            ("true segments", scored(truth)),
            ("true segments, f1-only", scored(truth, truth.baseline.labels)),
            ("true segments + reference sequence", scored(truth, sequence_prior(truth)))]
    print(f"{'rows':<36} {'found/true':>10} {'edit':>6} {'F1@10/25/50':>16} {'P/R @0.5s':>12}")
    for name, r in rows:
        f1 = "/".join(f"{v:.1f}" for v in r["f1_at"].values())
        print(f"{name:<36} {r['segments']['found']:>5}/{r['segments']['true']:<4} {r['edit_score']:>6.1f} {f1:>16} "
              f"{r['boundary']['precision']:>5.1f}/{r['boundary']['recall']:<5.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
