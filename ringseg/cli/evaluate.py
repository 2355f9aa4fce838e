"""`ringseg evaluate PATH... [--mode ...] [--frames ...] --json out.json`: the paper's tables beside its numbers."""

from __future__ import annotations

import argparse
from pathlib import Path

from ringseg.cli.arguments import add_batch_arguments
from ringseg.cli.identify import (
    add_identification_arguments,
    params_from_args,
    segment_inputs,
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("paths", nargs="+", metavar="PATH",
                   help="dataset folder(s) with manifest.json, JIGSAWS task folder(s), or folders of the "
                        "authors' pre-cut segments (coeffs.npy + fluents.txt); several = one dataset")
    add_identification_arguments(p)
    p.add_argument("--json", required=True, help="evaluation JSON to write")
    p.add_argument("--paper", choices=("test-a", "test-b", "test-c", "none"), default=None,
                   help="which of the paper's tests to print beside ours (default: from the dataset name, "
                        "test-c for the authors' segments)")
    p.add_argument("--tolerance", type=float, default=0.5, help="boundary tolerance in s (default: %(default)s)")
    p.add_argument("--plot", default=None, metavar="PNG",
                   help="also write a figure: F1 and matching per action beside the paper's")
    add_batch_arguments(p)


def _need_labels(names: list[str], labelled: list[bool]) -> None:
    """:class:`ParameterError` naming the first recording when none has true labels."""
    from ringseg.core.errors import ParameterError

    if not any(labelled):
        raise ParameterError(names[0], "evaluation needs true labels (a .labels.json beside each "
                             "recording, or the dataset's transcriptions); none were found")


def run(args: argparse.Namespace) -> int:
    from ringseg import batch
    from ringseg.core.atomic import write_json
    from ringseg.core.errors import ParameterError
    from ringseg.core.progress import progress
    from ringseg.evaluation.evaluate import evaluate, order_keys
    from ringseg.evaluation.tables import PAPER_TESTS, plot_results, print_tables
    from ringseg.identify.pipeline import (
        class_list,
        identify,
        identify_authors,
        identify_segments,
    )
    from ringseg.io.authors import read_authors_segments
    from ringseg.io.inputs import RECORDING_KINDS, dataset_name, input_kind, load_inputs
    from ringseg.perception.fluents import frames_note
    from twin.fluent_source import fluent_sources

    if not args.tolerance > 0:
        raise ParameterError("--tolerance", f"expected a positive number of seconds, got {args.tolerance}")
    kind = input_kind(Path(args.paths[0]))
    params = params_from_args(args, kind)  # checked before the inputs are read
    done, name = None, dataset_name(args.paths, kind)
    if kind in RECORDING_KINDS:  # one task per recording
        tracks, sources, done = segment_inputs(args, args.paths, params)
        if not tracks:
            return batch.report(done)
        _need_labels([t.name for t in tracks], [bool(t.truth) for t in tracks])
        ident = identify_segments(tracks, params)
    elif (inputs := load_inputs(args.paths)).kind == "authors":
        sources, name = [], inputs.dataset_name
        ident = identify_authors([read_authors_segments(f) for f in inputs.folders], params)
    else:
        sources = fluent_sources(inputs, args.frames)
        if inputs.kind == "jigsaws":  # its own vocabulary of gestures
            labels = [s.action for t in inputs.traces for s in (t.segments or ())]
            params = params_from_args(args, kind, n_classes=len(class_list(labels)))
        _need_labels(inputs.names, [bool(t.segments) for t in inputs.traces])
        bar = iter(progress(range(len(inputs.traces)), "identify", total=len(inputs.traces)))
        ident = identify(inputs.traces, sources, params, inputs.names, on_trace=lambda i: next(bar, None))
    result = order_keys(evaluate(ident, args.tolerance))
    result["frames"] = args.frames
    write_json(args.json, result)
    paper = args.paper if args.paper is not None else (name if name in PAPER_TESTS else None)
    if kind == "jigsaws" and args.paper is None:
        paper = None
    print(print_tables(result, None if paper == "none" else paper), end="")
    print(f"note: {result['labels_used']}")
    if (note := frames_note(sources)) is not None:
        print(note)
    if args.plot:
        plot_results(result, args.plot, None if paper == "none" else paper)
        print(f"figure: {args.plot}")
    return 0 if done is None else batch.report(done)
