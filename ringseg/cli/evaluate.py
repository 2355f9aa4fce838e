"""`ringseg evaluate PATH... [--mode ...] [--frames ...] --json out.json`: the paper's tables beside its numbers."""

from __future__ import annotations

import argparse
from pathlib import Path

from ringseg.cli.arguments import add_batch_arguments, add_overwrite
from ringseg.cli.identify import add_identification_arguments, params_from_args, run_identification
from ringseg.cli.options import add_table_arguments, read_options


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("paths", nargs="+", metavar="PATH",
                   help="dataset folder(s) with manifest.json, JIGSAWS task folder(s), or folders of the "
                        "authors' pre-cut segments (coeffs.npy + fluents.txt); several = one dataset")
    add_identification_arguments(p)
    p.add_argument("--json", required=True, help="evaluation JSON to write")
    p.add_argument("--paper", choices=("test-a", "test-b", "test-c", "none"), default=None,
                   help="which of the paper's tests to print beside ours (default: from the dataset name, "
                        "test-c for the authors' segments)")
    add_table_arguments(p)
    p.add_argument("--tolerance", type=float, default=0.5, help="boundary tolerance in s (default: %(default)s)")
    p.add_argument("--plot", default=None, metavar="PNG",
                   help="also write a figure: F1 and matching per action beside the paper's")
    add_overwrite(p, "--json and --plot")
    add_batch_arguments(p)


def run(args: argparse.Namespace) -> int:
    from ringseg.batch import report
    from ringseg.cli.tasks import NO_TRUTH, identify_recordings
    from ringseg.core.atomic import write_json
    from ringseg.core.errors import ParameterError
    from ringseg.core.output import check_output_file
    from ringseg.core.progress import progress
    from ringseg.evaluation.evaluate import evaluate, order_keys
    from ringseg.evaluation.tables import PAPER_TESTS, plot_results, print_tables
    from ringseg.identify.pipeline import class_list, identify_authors
    from ringseg.io.authors import read_authors_segments
    from ringseg.io.inputs import RECORDING_KINDS, dataset_name, input_kind, load_inputs
    from ringseg.io.sidecar import require_labels, with_sidecars
    from ringseg.perception.fluents import frames_note
    from twin.fluent_source import fluent_sources

    for option, target in (("--json", args.json), ("--plot", args.plot)):
        if target is not None:
            check_output_file(target, inputs=with_sidecars(args.paths), overwrite=args.overwrite, option=option)
    if args.plot is not None and Path(args.plot).resolve() == Path(args.json).resolve():
        raise ParameterError("--plot", f"{args.plot} is also --json; give two names")
    if not args.tolerance > 0:
        raise ParameterError("--tolerance", f"expected a positive number of seconds, got {args.tolerance}")
    kind = input_kind(Path(args.paths[0]))
    params = params_from_args(args, kind)  # checked before the inputs are read
    notes: list[str] = []
    done, name = None, dataset_name(args.paths, kind)
    if kind in RECORDING_KINDS:  # one task per recording (ringseg.batch); the true labels are needed
        run_ = identify_recordings(args, args.paths, params, labels=True, need_truth=True)
        done, sources = run_.batch, run_.sources
        if run_.identification is None:
            return report(done)
        ident, notes = run_.identification, run_.notes
    else:
        inputs = load_inputs(args.paths, read_options(args))
        for trace in inputs.traces:  # the true labels are needed: a bad sidecar is named
            require_labels(trace)
        sources = fluent_sources(inputs, args.frames, args.scene)
        if inputs.kind == "authors":
            name = inputs.dataset_name
            ident = identify_authors([read_authors_segments(f) for f in inputs.folders], params)
        else:
            if inputs.kind == "jigsaws":  # its own vocabulary of gestures
                labels = [s.action for t in inputs.traces for s in (t.segments or ())]
                params = params_from_args(args, kind, n_classes=len(class_list(labels)))
            unlabelled = [n for t, n in zip(inputs.traces, inputs.names) if not t.segments]
            if len(unlabelled) == len(inputs.traces):
                raise ParameterError(unlabelled[0], NO_TRUTH)
            bar = iter(progress(range(len(inputs.traces)), "identify", total=len(inputs.traces)))
            ident, _, notes = run_identification(args, inputs, params, sources, lambda i: next(bar, None))
    result = order_keys(evaluate(ident, args.tolerance))
    result["frames"] = args.frames
    write_json(args.json, result)
    paper = args.paper if args.paper is not None else (name if name in PAPER_TESTS else None)
    if kind == "jigsaws" and args.paper is None:
        paper = None
    print(print_tables(result, None if paper == "none" else paper), end="")
    for note in notes:
        print(note if note.startswith("warning:") else f"note: {note}")
    print(f"note: {result['labels_used']}")
    if (note := frames_note(sources)) is not None:
        print(note)
    if args.plot:
        plot_results(result, args.plot, None if paper == "none" else paper)
        print(f"figure: {args.plot}")
    return 0 if done is None else report(done)
