"""The golden summary of ``ringseg evaluate --json``: what identification gives on fixed inputs.

``python3 tests/golden/golden.py write`` regenerates ``evaluate_golden.json``; the test suite
(``tests/test_golden.py``) recomputes the same summary and compares it number for number.

Cases: the twin's Test A, B and C at seed 0 with ``--frames truth`` and ``--frames twin`` in both
modes; the authors' pre-cut segments (``../shared/data/ring_transfer_segments``) in both modes; and
JIGSAWS Knot_Tying (``../shared/data/jigsaws/Knot_Tying``) in both modes. Timing fields and notes are
left out: only numbers that identification decides are compared.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "data"
GOLDEN = Path(__file__).with_name("evaluate_golden.json")

#: The evaluate keys kept in the summary (timing_ms, labels_used and frames are left out).
KEYS = ("matching_score", "classification", "classification_exclusive", "segments", "edit_score", "f1_at",
        "boundary", "k", "mode", "short_segments")
DATASETS = ("test-a", "test-b", "test-c")
FRAMES = ("truth", "twin")
MODES = ("prototype", "unsupervised")


def summary(evaluation: dict) -> dict:
    """The compared part of one ``ringseg evaluate`` object."""
    return {k: evaluation.get(k) for k in KEYS}


def _evaluate(paths: list[str], extra: list[str], out: Path) -> dict:
    sys.path.insert(0, str(ROOT))
    from ringseg.cli import main

    rc = main(["evaluate", *paths, *extra, "--json", str(out)])
    if rc != 0:
        raise RuntimeError(f"ringseg evaluate {' '.join(paths + extra)} exited {rc}")
    return summary(json.loads(out.read_text()))


def make_datasets(folder: Path, kinds=DATASETS) -> dict[str, Path]:
    """The twin datasets at seed 0, made by ``ringseg dataset``."""
    sys.path.insert(0, str(ROOT))
    from ringseg.cli import main

    out = {}
    for kind in kinds:
        d = folder / kind
        if not (d / "manifest.json").is_file():
            if main(["dataset", kind, "--seed", "0", "--out", str(d)]) != 0:
                raise RuntimeError(f"ringseg dataset {kind} failed")
        out[kind] = d
    return out


def cases() -> list[tuple[str, str, tuple[str, ...]]]:
    """(name, input, extra arguments) of every golden case; input is a dataset kind or a shared path."""
    out = []
    for kind in DATASETS:
        for frames in FRAMES:
            for mode in MODES:
                out.append((f"{kind}/{frames}/{mode}", kind, ("--frames", frames, "--mode", mode)))
    for mode in MODES:
        out.append((f"authors/{mode}", "ring_transfer_segments", ("--mode", mode)))
        out.append((f"jigsaws-knot-tying/{mode}", "jigsaws/Knot_Tying", ("--frames", "none", "--mode", mode)))
    return out


def compute(folder: Path, names: list[str] | None = None) -> dict[str, dict]:
    """The summary of every case (or of ``names``), datasets made in ``folder``."""
    datasets = make_datasets(folder)
    out = {}
    for name, src, extra in cases():
        if names is not None and name not in names:
            continue
        if src in datasets:
            paths = [str(datasets[src])]
        elif src == "ring_transfer_segments":
            paths = [str(SHARED / src / "full"), str(SHARED / src / "blue_red")]
        else:
            paths = [str(SHARED / src)]
        out[name] = _evaluate(paths, list(extra), folder / (name.replace("/", "_") + ".json"))
    return out


def compute_group(folder: Path, group: str) -> dict[str, dict]:
    """The summaries of one group of cases (a dataset with both frame sources, the authors' segments,
    or JIGSAWS) by library calls: one segmentation serves both modes where their parameters agree (the
    jaw-event kinds the reference confirms apply in prototype mode only), as in ``ringseg demo``, and the
    truth reads the twin's replay (:meth:`twin.fluent_source.TwinFluents.truth_source`). The
    numbers are those of ``ringseg evaluate`` on the same input (the golden file is made that way)."""
    import dataclasses

    sys.path.insert(0, str(ROOT))
    from ringseg.evaluation.evaluate import evaluate, order_keys
    from ringseg.identify.confirmed_events import confirm_events
    from ringseg.identify.params import IdentifyParams
    from ringseg.identify.pipeline import (
        class_list,
        identify_authors,
        identify_segments,
        segment_trace,
    )
    from ringseg.io.authors import read_authors_segments
    from ringseg.io.inputs import load_inputs
    from twin.fluent_source import fluent_sources

    out = {}
    if group == "authors":
        root = SHARED / "ring_transfer_segments"
        params = IdentifyParams.for_inputs(kind="authors")
        for mode in MODES:
            ident = identify_authors([read_authors_segments(root / n) for n in ("full", "blue_red")], dataclasses.replace(params, mode=mode))
            out[f"authors/{mode}"] = summary(order_keys(evaluate(ident)))
        return out

    def run(name: str, frames: str, sources: list) -> None:
        params = IdentifyParams.for_inputs(kind=inputs.kind, frames=frames, n_classes=n_classes)
        segmented: dict = {}  # segmentation parameters -> the tracks
        for mode in MODES:  # each mode's jaw-event kinds as identify confirms them
            mine = confirm_events(dataclasses.replace(params, mode=mode), inputs.traces[params.reference])
            if mine.segmentation not in segmented:
                segmented[mine.segmentation] = [t for trace, src, trace_name in zip(inputs.traces, sources, inputs.names)
                                                for t in segment_trace(trace, src, mine, trace_name)]
            ident = identify_segments(segmented[mine.segmentation], mine)
            out[f"{name}/{mode}"] = summary(order_keys(evaluate(ident)))

    if group == "jigsaws-knot-tying":
        inputs = load_inputs([SHARED / "jigsaws" / "Knot_Tying"])
        n_classes = len(class_list([s.action for t in inputs.traces for s in (t.segments or ())]))
        run(group, "none", [None] * len(inputs.traces))
        return out
    inputs, n_classes = load_inputs([make_datasets(folder, (group,))[group]]), None
    twin = fluent_sources(inputs, "twin")
    run(f"{group}/twin", "twin", twin)
    run(f"{group}/truth", "truth", [s.truth_source() for s in twin])
    return out


#: a dataset's group holds both frame sources (the truth from the twin's replay)
GROUPS = DATASETS + ("authors", "jigsaws-knot-tying")


if __name__ == "__main__":
    if sys.argv[1:] != ["write"]:
        sys.exit("usage: python3 tests/golden/golden.py write")
    with tempfile.TemporaryDirectory() as d:
        result = compute(Path(d))
    GOLDEN.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    print(f"{GOLDEN}: {len(result)} cases")
