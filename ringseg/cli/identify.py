"""`ringseg identify RECORDING... [--mode prototype|unsupervised] [--frames ...] --out result.json`."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from ringseg.cli.arguments import add_batch_arguments, add_overwrite
from ringseg.cli.options import add_table_arguments
from ringseg.core.errors import ParameterError

if TYPE_CHECKING:
    from ringseg.identify.params import IdentifyParams


def add_identification_arguments(p: argparse.ArgumentParser) -> None:
    """Options shared by ``identify`` and ``evaluate``, in groups; defaults read from the parameters
    (:class:`ringseg.identify.params.IdentifyParams` and its policy ``for_inputs``)."""
    import inspect

    from ringseg.identify.params import (
        FRAME_SOURCES,
        MODES,
        PRESETS,
        SPLITS,
        IdentifyParams,
    )
    from ringseg.identify.segmentation import TRACKS

    d = IdentifyParams()
    s = d.segmentation
    policy = inspect.signature(IdentifyParams.for_inputs).parameters
    frames, preset = policy["frames"].default, policy["preset"].default
    inputs = p.add_argument_group("inputs")
    inputs.add_argument("--mode", choices=MODES, default=None,
                        help="prototype: one labelled seed per action from the reference execution; "
                             f"unsupervised: no labels (default: {d.mode} when an input or --reference is "
                             "labelled, else unsupervised, said in one line)")
    inputs.add_argument("--frames", choices=FRAME_SOURCES, default=frames,
                        help="where fluents come from: recorded camera frames, frames the twin renders and "
                             "perceives, the twin's true poses, kinematic atoms read from the trace alone "
                             f"(jaws closed; for recordings without a camera), or none (default: {frames})")
    inputs.add_argument("--preset", choices=tuple(PRESETS), default=preset,
                        help="paper: the paper's literal reading (changepoints at |d2| peaks, the strongest of "
                             "a cluster kept, first-occurrence seeds, no speed gate); see "
                             f"docs/identification.md (default: {preset})")
    inputs.add_argument("--reference", default=None, metavar="N|PATH",
                        help="prototype seeds: N, the index of the reference execution among the inputs "
                             f"(default: {d.reference}); or PATH, a labelled recording, a dataset folder (its "
                             "first recording) or an earlier result.json (its seeds' recordings, labelled by "
                             "it), classified with the inputs to give the seeds (a file named by digits "
                             "only: give it as ./N)")
    inputs.add_argument("--scene", default=None, metavar="FILE",
                        help="scene file for --frames twin/truth/recorded (default: the .scene.json beside "
                             "each recording)")
    alg = p.add_argument_group("Algorithm 1")
    alg.add_argument("--alpha", type=float, default=s.alpha,
                     help=f"peak height, fraction of each feature's max |d2| (default: {s.alpha})")
    alg.add_argument("--cutoff-hz", type=float, default=s.cutoff_hz, help=f"low-pass cut-off in Hz (default: {s.cutoff_hz})")
    alg.add_argument("--window", type=int, default=s.savgol_window,
                     help=f"Savitzky-Golay window in samples (default: {s.savgol_window})")
    alg.add_argument("--min-spacing", type=float, default=s.min_spacing_s,
                     help=f"minimum changepoint spacing in s (default: {s.min_spacing_s})")
    seg = p.add_argument_group("segments")
    seg.add_argument("--tracks", choices=TRACKS, default=None,
                     help="one timeline over both arms (joint, the paper), one per arm (apart), or per arm only "
                          f"where both tools move at once (default: {s.tracks}; joint for JIGSAWS, whose gestures "
                          "belong to both hands)")
    seg.add_argument("--split", default=None,
                     help=f"short/long handling: {', '.join(SPLITS)}, or a duration in s; see "
                          f"docs/identification.md (default: {d.split} with fluents, none with --frames none)")


def params_from_args(args: argparse.Namespace, kind: str = "recordings", n_classes: int | None = None) -> IdentifyParams:
    """:class:`ringseg.identify.params.IdentifyParams` for the command line's options and inputs of
    ``kind`` (see :meth:`ringseg.identify.params.IdentifyParams.for_inputs`)."""
    from ringseg.identify.params import SPLITS, IdentifyParams

    index, _ = reference_option(args.reference)
    split: str | float | None = args.split
    if split is not None and split not in SPLITS:
        try:
            split = float(split)
        except ValueError:
            raise ParameterError("--split", f"expected {', '.join(SPLITS)} or seconds, got {args.split!r}") from None
    return IdentifyParams.for_inputs(kind=kind, frames=args.frames, n_classes=n_classes, preset=args.preset,
                                     mode=args.mode, reference=index, alpha=args.alpha,
                                     cutoff_hz=args.cutoff_hz, savgol_window=args.window,
                                     min_spacing_s=args.min_spacing, tracks=args.tracks, split=split)


def reference_option(value: str | None) -> tuple[int | None, Path | None]:
    """``--reference``: (an execution index, None) for digits, (None, a path) otherwise, (None, None)
    when not given."""
    if value is None:
        return None, None
    if value.isdigit():
        return int(value), None
    return None, Path(value)


def mode_and_notes(args: argparse.Namespace, params: IdentifyParams, labelled: bool, sources_named,
                   reference_names: list[str] | None) -> tuple[IdentifyParams, list[str]]:
    """``params`` with the mode that can run (:func:`ringseg.identify.reference.choose_mode`) and the
    notes ``identify``/``evaluate`` print: the mode chosen, each fluent source's scene warning
    (``sources_named``: (source, recording name) pairs) and where the seeds come from."""
    from ringseg.identify.reference import choose_mode

    params, note = choose_mode(params, args.mode is not None, labelled, reference_names is not None)
    notes = [note] if note else []
    notes += [f"{w} ({name})" for s, name in sources_named if (w := getattr(s, "scene_warning", None))]
    if reference_names is not None:
        notes.append(f"seeds from the reference {reference_option(args.reference)[1]} ({', '.join(reference_names)}), classified with "
                     "the inputs")
    return params, notes


def run_identification(args: argparse.Namespace, inputs, params: IdentifyParams, sources, on_trace=None):
    """Identify ``inputs`` (with their fluent ``sources``) for ``identify``/``evaluate``: with the seeds of
    ``--reference PATH`` when given, unsupervised when nothing is labelled and no mode was asked for.
    Returns the identification, the reference's recording names and the notes to print (with the
    jaw-event kinds the reference did not confirm)."""
    from ringseg.identify.confirmed_events import dropped_note
    from ringseg.identify.pipeline import identify
    from ringseg.identify.reference import identify_with_reference
    from ringseg.io.inputs import Inputs
    from ringseg.io.reference import read_reference
    from twin.fluent_source import fluent_sources

    _, ref_path = reference_option(args.reference)
    ref = read_reference(ref_path) if ref_path is not None else None
    params, notes = mode_and_notes(args, params, any(t.segments for t in inputs.traces), zip(sources, inputs.names),
                                   None if ref is None else ref.names)
    if ref is None:
        ident = identify(inputs.traces, sources, params, inputs.names, on_trace=on_trace)
    else:
        ref_sources = fluent_sources(Inputs("recordings", ref.traces, ref.names, [ref.path]), args.frames, args.scene)
        ident = identify_with_reference(ref.traces, ref_sources, ref.names, inputs.traces, sources, inputs.names,
                                        params, on_trace=on_trace, seeds_only=ref.seeds_only)
    return ident, [] if ref is None else ref.names, notes + [n for n in [dropped_note(ident.params)] if n]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("recordings", nargs="+", metavar="RECORDING", help="recordings (classified together)")
    add_identification_arguments(p)
    p.add_argument("--out", required=True, help="result.json to write")
    add_overwrite(p, "--out")
    add_table_arguments(p)
    add_batch_arguments(p)


def run(args: argparse.Namespace) -> int:
    from ringseg.batch import report
    from ringseg.cli.tasks import identify_recordings
    from ringseg.core.atomic import write_json
    from ringseg.core.output import check_output_file
    from ringseg.core.progress import progress
    from ringseg.identify.pipeline import executions, identify_authors
    from ringseg.io.authors import read_authors_segments
    from ringseg.io.inputs import RECORDING_KINDS, input_kind, load_inputs
    from ringseg.io.result import result_json
    from ringseg.io.sidecar import require_labels, with_sidecars
    from ringseg.perception.fluents import frames_note
    from twin.fluent_source import fluent_sources

    check_output_file(args.out, inputs=with_sidecars(args.recordings), overwrite=args.overwrite)
    kind = input_kind(Path(args.recordings[0]))
    params = params_from_args(args, kind)  # checked before the inputs are read
    notes: list[str] = []
    ref_names: list[str] = []
    done = None
    if kind in RECORDING_KINDS:  # one task per recording (ringseg.batch)
        # prototype seeds are read from the labels: a bad sidecar is named
        run_ = identify_recordings(args, args.recordings, params, labels=args.mode != "unsupervised")
        done, sources = run_.batch, run_.sources
        if run_.identification is None:
            return report(done)
        ident, ref_names, notes = run_.identification, run_.reference_names, run_.notes
        params = ident.params
    else:
        inputs = load_inputs(args.recordings)
        if args.mode != "unsupervised":
            for trace in inputs.traces:
                require_labels(trace)
        sources = fluent_sources(inputs, args.frames, args.scene)
        if inputs.kind == "authors":
            ident = identify_authors([read_authors_segments(f) for f in inputs.folders], params)
        else:
            bar = iter(progress(range(len(inputs.traces)), "identify", total=len(inputs.traces)))
            ident, ref_names, notes = run_identification(args, inputs, params, sources, lambda i: next(bar, None))
            params = ident.params
    out = result_json(ident, args.frames, ref_names)
    write_json(args.out, out)
    n = len(out["segments"])
    n_rec = executions(ident.traces)[-1] + 1
    apart = sorted({t.name for t in ident.traces if t.track})
    print(f"{n} segments in {n_rec} recording(s), mode {params.mode}, frames {args.frames} -> {args.out}"
          + (f"; segmented per arm (both arms at once): {', '.join(apart)}" if apart else ""))
    for note in notes:
        print(note if note.startswith("warning:") else "note: " + note)
    if params.mode == "prototype":
        print("note: " + out["labels_used"])
    if (note := frames_note(sources)) is not None:
        print(note)
    return 0 if done is None else report(done)
