"""Identification over many seeds of the twin's Test A, B and C: how much of a figure is the seed.

One seed of a test is 4 to 10 executions, and prototype mode learns from one of them, so a single
seed's F1 moves by 10 points or more from seed to seed. This makes each test for every seed given
(``ringseg dataset test-x --seed S``, in a temporary folder), evaluates it (prototype mode, the
default parameters, ``--frames truth`` unless told otherwise) and prints, per test, every seed's
matching score and average F1 (ours and the f1-only baseline), then their mean and standard
deviation beside the paper's figures. ``--preset paper`` runs the paper's literal reading instead
(see :data:`ringseg.identify.params.PRESETS`).

Run: ``python benchmarks/eval_seeds.py [--seeds 0-7] [--tests test-a,test-b,test-c] [--frames truth|twin|kinematic]
[--mode prototype|unsupervised] [--grammar search|off] [--preset default|paper] [--tracks auto|joint|apart] [--operator autonomous]
[--json out.json] [--plot seeds.png] [--workers N | --scheduler tcp://host:port]``. ``--plot``: every seed's
F1 (ours and f1-only) and matching score per test beside the paper's. Each (test, seed) is one task
(:mod:`ringseg.batch`): on a local cluster of one process per core by default, in this process with
``--workers 1``; the table is the same either way.
"""

from __future__ import annotations

import argparse
import functools
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ringseg.batch import mapper  # noqa: E402
from ringseg.core.atomic import write_json, write_with  # noqa: E402
from ringseg.evaluation.evaluate import evaluate  # noqa: E402
from ringseg.evaluation.tables import PAPER_CLASSIFICATION, PAPER_MATCHING, PAPER_TESTS  # noqa: E402
from ringseg.identify.classify import GRAMMARS
from ringseg.identify.params import MODES, PRESETS, IdentifyParams  # noqa: E402
from ringseg.identify.pipeline import identify  # noqa: E402
from ringseg.identify.segmentation import TRACKS  # noqa: E402
from ringseg.io import write_recording  # noqa: E402
from ringseg.io.inputs import load_inputs  # noqa: E402
from twin.dataset import DEFAULT_BC_OPERATOR, make_dataset  # noqa: E402
from twin.fluent_source import fluent_sources  # noqa: E402


def seed_list(text: str) -> list[int]:
    """``"0-7"`` or ``"0,3,5"`` -> seeds."""
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def evaluate_seed(test: str, seed: int, frames: str, root: Path, mode: str = "prototype",
                  tracks: str = "auto", operator: str | None = None, preset: str = "default",
                  grammar: str | None = None) -> dict:
    """Make ``test`` with ``seed`` under ``root`` (Test B and C by ``operator``, default the
    dataset's) and evaluate it in ``mode`` with ``preset`` (and unsupervised mode's ``grammar``, None:
    the default): the figures of one row."""
    folder = root / f"{test}-{seed}"
    make_dataset(test, seed, folder, write_recording, operator=None if test == "test-a" else operator)
    inputs = load_inputs([folder])
    params = IdentifyParams.for_inputs(kind=inputs.kind, frames=frames, preset=preset, mode=mode, tracks=tracks,
                                       grammar=grammar)
    ev = evaluate(identify(inputs.traces, fluent_sources(inputs, frames), params, inputs.names))
    cls = ev["classification"]
    return {"test": test, "seed": seed, "matching": ev["matching_score"]["average"],
            "f1": cls["ours"]["average"]["f1"], "f1_only": cls["f1_only"]["average"]["f1"],
            "found": ev["segments"]["found"], "true": ev["segments"]["true"],
            "boundary_recall": ev["boundary"]["recall"], "boundary_precision": ev["boundary"]["precision"]}


def seed_row(job: tuple[str, int], frames: str, mode: str, tracks: str, operator: str | None,
             preset: str, grammar: str | None = None) -> dict:
    """One (test, seed) row of the table, its dataset made in a temporary folder of its own: one task
    of :func:`ringseg.batch.run_each` (a worker holds one dataset at a time)."""
    test, seed = job
    with tempfile.TemporaryDirectory(prefix="ringseg-seeds-") as tmp:
        return evaluate_seed(test, seed, frames, Path(tmp), mode, tracks, operator, preset, grammar)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-7", help="seeds, e.g. 0-7 or 0,2,5")
    ap.add_argument("--frames", default="truth", choices=("truth", "twin", "kinematic"))
    ap.add_argument("--mode", default="prototype", choices=MODES)
    ap.add_argument("--preset", default="default", choices=tuple(PRESETS))
    ap.add_argument("--grammar", default=None, choices=GRAMMARS,
                    help="unsupervised mode's prior on the groups' sequence (default: the parameters' default)")
    ap.add_argument("--tests", default=",".join(PAPER_TESTS), help="tests, comma-separated (default all three)")
    ap.add_argument("--tracks", default="auto", choices=TRACKS, help="segmentation tracks (default auto)")
    ap.add_argument("--operator", default=None, help="who performs test-b/test-c (default: the dataset's, intermediate)")
    ap.add_argument("--json", type=Path, help="also write every row and the summary here")
    ap.add_argument("--plot", type=Path, help="also draw every seed's figures beside the paper's (PNG)")
    ap.add_argument("--workers", type=int, default=None,
                    help="local worker processes, one dataset each at a time (default: one per core; 1: here)")
    ap.add_argument("--scheduler", default=None, help="run on the Dask cluster at this address instead")
    args = ap.parse_args()
    if args.workers is not None and args.workers < 1:
        ap.error(f"--workers: expected a whole number >= 1, got {args.workers}")
    seeds = seed_list(args.seeds)
    tests = [t for t in PAPER_TESTS if t in args.tests.split(",")]
    if not tests:
        ap.error(f"--tests: expected some of {', '.join(PAPER_TESTS)}, got {args.tests!r}")
    t0 = time.perf_counter()
    jobs = [(t, s) for s in seeds for t in tests]
    row = functools.partial(seed_row, frames=args.frames, mode=args.mode, tracks=args.tracks, operator=args.operator,
                            preset=args.preset, grammar=args.grammar)
    rows = mapper(args.workers, args.scheduler, "datasets")(row, jobs, [f"{t} seed {s}" for t, s in jobs])
    print(f"frames {args.frames}, {args.mode} mode{f', grammar {args.grammar}' if args.grammar else ''}, preset {args.preset}, tracks {args.tracks}, seeds {args.seeds}, "
          f"test-b/c by {args.operator or DEFAULT_BC_OPERATOR} "
          f"({time.perf_counter() - t0:.0f} s)")
    print(f"{'test':<7} {'seed':>4} {'matching':>9} {'F1 ours':>8} {'F1 f1-only':>11} {'found/true':>11} {'bound. R/P':>11}")
    for r in rows:
        print(f"{r['test']:<7} {r['seed']:>4} {r['matching']:>9.2f} {r['f1']:>8.2f} {r['f1_only']:>11.2f} "
              f"{r['found']:>5}/{r['true']:<5} {r['boundary_recall']:>5.1f}/{r['boundary_precision']:<5.1f}")
    summary = {}
    print(f"\n{'test':<7} {'matching mean+-sd (paper)':>27} {'F1 mean+-sd (paper)':>24} {'f1-only (paper)':>17} "
          f"{'ours > f1-only':>15}")
    for test in tests:
        sel = [r for r in rows if r["test"] == test]
        m, f, b = (np.array([r[k] for r in sel]) for k in ("matching", "f1", "f1_only"))
        paper_m = PAPER_MATCHING[test]["average"]
        paper_f = PAPER_CLASSIFICATION[test]["ours"]["average"]["f1"]
        paper_b = PAPER_CLASSIFICATION[test]["f1_only"]["average"]["f1"]
        summary[test] = {"matching_mean": float(m.mean()), "matching_sd": float(m.std()), "f1_mean": float(f.mean()),
                         "f1_sd": float(f.std()), "f1_only_mean": float(b.mean()), "seeds": len(sel),
                         "ours_beats_f1_only": int((f > b).sum())}
        print(f"{test:<7} {m.mean():>11.2f} +- {m.std():<5.2f} ({paper_m:.2f}) {f.mean():>8.2f} +- {f.std():<5.2f} "
              f"({paper_f:.2f}) {b.mean():>7.2f} ({paper_b:.2f}) {int((f > b).sum()):>9} of {len(sel)}")
    if args.json:
        write_json(args.json, {"frames": args.frames, "mode": args.mode, "preset": args.preset, "tracks": args.tracks,
                               "operator": args.operator or DEFAULT_BC_OPERATOR, "rows": rows,
                               "summary": summary})
    if args.plot:
        plot_seeds(rows, args.plot, f"{args.mode} mode, {args.preset} preset, {args.frames} frames", tests)
        print(f"plot -> {args.plot}")
    return 0


def plot_seeds(rows: list[dict], path: Path, title: str, tests: tuple[str, ...] | list[str] = PAPER_TESTS) -> Path:
    """One panel per measure (average F1 ours, f1-only, matching): each seed a dot per test, the mean a
    bar, the paper's figure a line. PNG, written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("f1", "average F1 ours (%)", lambda t: PAPER_CLASSIFICATION[t]["ours"]["average"]["f1"]),
              ("f1_only", "average F1 f1-only (%)", lambda t: PAPER_CLASSIFICATION[t]["f1_only"]["average"]["f1"]),
              ("matching", "average matching (%)", lambda t: PAPER_MATCHING[t]["average"])]
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for ax, (key, label, paper) in zip(axes, panels):
        for i, test in enumerate(tests):
            vals = np.array([r[key] for r in rows if r["test"] == test])
            ax.bar(i, vals.mean(), 0.6, color="0.85", edgecolor="0.5")
            ax.plot(np.full(len(vals), i) + np.linspace(-0.2, 0.2, len(vals)), vals, "o", ms=4)
            ax.hlines(paper(test), i - 0.35, i + 0.35, colors="red", label="paper" if i == 0 else None)
        ax.set_xticks(range(len(tests)), tests)
        ax.set_ylabel(label)
        ax.set_ylim(0, 100)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{title}: every seed (dots), their mean (bars), the paper (red)")
    fig.tight_layout()
    write_with(path, lambda tmp: fig.savefig(tmp, dpi=110))
    plt.close(fig)
    return path


if __name__ == "__main__":
    raise SystemExit(main())
