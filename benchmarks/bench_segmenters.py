"""Segmenters side by side: Algorithm 1 (ours) and the ruptures peer (BIC-penalised PELT on the same 16
normalised features, :mod:`ringseg.identify.peer`), each with every fluent source asked for, on any input
``ringseg evaluate`` takes (a JIGSAWS task folder, a dataset folder).

Per (segmenter, frames): segments found / true, edit score, F1@{10,25,50}, boundary precision / recall
at 0.5 s, the median identification time per trace (ms; the kinematic source's construction
included when it is the source) and the kinds of jaw event the reference did not confirm
(:mod:`ringseg.identify.confirmed_events`). For JIGSAWS, ``--surgeons BCDE`` keeps the trials of those surgeons
(e.g. a development set B-E and a check set F-I); prototype mode's reference is then the first kept
trial.

Run: ``python benchmarks/bench_segmenters.py PATH [--frames none,kinematic] [--segmenters
algorithm1,ruptures] [--surgeons BCDE] [--mode prototype|unsupervised] [--json out.json]``. Needs
``ruptures`` (``pip install .[peer]``) for the peer.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ringseg.core.atomic import write_json  # noqa: E402
from ringseg.evaluation.evaluate import evaluate  # noqa: E402
from ringseg.fluents.kinematic import KinematicParams, kinematic_sources  # noqa: E402
from ringseg.identify.params import MODES, IdentifyParams  # noqa: E402
from ringseg.identify.pipeline import class_list, identify  # noqa: E402
from ringseg.identify.segmentation import SEGMENTERS  # noqa: E402
from ringseg.io.inputs import Inputs, load_inputs  # noqa: E402
from twin.fluent_source import fluent_sources  # noqa: E402


def surgeons_subset(inputs: Inputs, surgeons: str) -> Inputs:
    """The JIGSAWS trials whose name ends in ``_<surgeon letter><3 digits>`` with a letter of ``surgeons``."""
    keep = [i for i, n in enumerate(inputs.names) if Path(n).stem.split("_")[-1][:1] in surgeons]
    return replace(inputs, traces=[inputs.traces[i] for i in keep], names=[inputs.names[i] for i in keep])


def parse_set(items: list[str]) -> dict:
    """``["threshold=mad", "min_spacing_s=2"]`` -> identification parameter changes (numbers parsed)."""
    out = {}
    for item in items:
        name, _, value = item.partition("=")
        try:
            out[name] = float(value)
        except ValueError:
            out[name] = value
    return out


def row(inputs: Inputs, segmenter: str, frames: str, mode: str, changes: dict | None = None,
        atoms: tuple[str, ...] | None = None) -> dict:
    """One evaluation's headline figures; ``changes``: identification parameters (by name);
    ``atoms``: the kinematic source's atoms (None: its defaults)."""
    labels = [s.action for t in inputs.traces for s in (t.segments or ())]
    n_classes = len(class_list(labels)) if inputs.kind == "jigsaws" else None
    params = IdentifyParams.for_inputs(kind=inputs.kind, frames=frames, n_classes=n_classes, mode=mode,
                                       segmenter=segmenter, **(changes or {}))
    t0 = time.perf_counter()
    if frames == "kinematic" and atoms:
        sources = kinematic_sources(inputs.traces, KinematicParams(atoms=atoms))
    else:
        sources = fluent_sources(inputs, frames)
    source_ms = (time.perf_counter() - t0) * 1000 / len(inputs.traces) if frames == "kinematic" else 0.0
    ident = identify(inputs.traces, sources, params, inputs.names)
    r = evaluate(ident, 0.5)
    return {"segmenter": segmenter, "frames": frames, "found": r["segments"]["found"], "true": r["segments"]["true"],
            "edit": r["edit_score"], "f1_at": r["f1_at"], "precision": r["boundary"]["precision"],
            "recall": r["boundary"]["recall"], "ms": r["timing_ms"]["identify_median"] + source_ms,
            "dropped_events": list(ident.params.segmentation.dropped_events)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("path")
    ap.add_argument("--frames", default="none,kinematic")
    ap.add_argument("--segmenters", default=",".join(SEGMENTERS))
    ap.add_argument("--surgeons", default=None, help="JIGSAWS: keep these surgeons' trials (letters)")
    ap.add_argument("--mode", choices=MODES, default="prototype")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="an identification parameter, e.g. threshold=mad (repeatable)")
    ap.add_argument("--atoms", default=None, help="the kinematic source's atoms, e.g. closed_gripper,near")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    inputs = load_inputs([args.path])
    if args.surgeons:
        inputs = surgeons_subset(inputs, args.surgeons)
    changes = parse_set(args.set)
    atoms = tuple(args.atoms.split(",")) if args.atoms else None
    rows = [row(inputs, s, f, args.mode, changes, atoms) for s in args.segmenters.split(",") for f in args.frames.split(",")]
    print(f"{'segmenter':<11} {'frames':<10} {'found/true':>10} {'edit':>6} {'F1@10/25/50':>16} {'P/R @0.5s':>12} {'ms':>6}  jaw events dropped")
    for x in rows:
        f1 = "/".join(f"{v:.1f}" for v in x["f1_at"].values())
        print(f"{x['segmenter']:<11} {x['frames']:<10} {x['found']:>5}/{x['true']:<4} {x['edit']:>6.1f} {f1:>16} "
              f"{x['precision']:>5.1f}/{x['recall']:<5.1f} {x['ms']:>6.1f}  {', '.join(x['dropped_events']) or '-'}")
    if args.json:
        write_json(args.json, {"path": args.path, "surgeons": args.surgeons, "mode": args.mode, "set": changes, "atoms": atoms, "rows": rows})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
