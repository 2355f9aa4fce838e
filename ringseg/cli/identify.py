"""`ringseg identify RECORDING... [--mode prototype|unsupervised] [--frames ...] --out result.json`."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from ringseg.cli.arguments import add_batch_arguments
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
    inputs.add_argument("--mode", choices=MODES, default=d.mode,
                        help="prototype: one labelled seed per action from the reference execution; "
                             f"unsupervised: no labels (default: {d.mode})")
    inputs.add_argument("--frames", choices=FRAME_SOURCES, default=frames,
                        help=f"where fluents come from; none: kinematics only (default: {frames})")
    inputs.add_argument("--preset", choices=tuple(PRESETS), default=preset,
                        help="paper: the paper's literal reading (changepoints at |d2| peaks, the strongest of "
                             "a cluster kept, first-occurrence seeds, no speed gate); see "
                             f"docs/identification.md (default: {preset})")
    inputs.add_argument("--reference", type=int, default=d.reference,
                        help=f"reference execution for prototype seeds (default: {d.reference})")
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

    split: str | float | None = args.split
    if split is not None and split not in SPLITS:
        try:
            split = float(split)
        except ValueError:
            raise ParameterError("--split", f"expected {', '.join(SPLITS)} or seconds, got {args.split!r}") from None
    return IdentifyParams.for_inputs(kind=kind, frames=args.frames, n_classes=n_classes, preset=args.preset,
                                     mode=args.mode, reference=args.reference, alpha=args.alpha,
                                     cutoff_hz=args.cutoff_hz, savgol_window=args.window,
                                     min_spacing_s=args.min_spacing, tracks=args.tracks, split=split)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("recordings", nargs="+", metavar="RECORDING", help="recordings (classified together)")
    add_identification_arguments(p)
    p.add_argument("--out", required=True, help="result.json to write")
    add_batch_arguments(p)


def segment_inputs(args: argparse.Namespace, paths: list[str], params: IdentifyParams):
    """The tracks of every recording of PATHs of kind dataset/recordings, each a task
    (:mod:`ringseg.batch`, ``--workers``/``--scheduler``/``--ship``), with their fluent sources'
    summaries and the batch (its failures)."""
    import functools

    from ringseg import batch
    from twin.fluent_source import fluent_source

    if args.ship and args.scheduler is None:
        raise ParameterError("--ship", "sends recordings to the workers of a --scheduler; give one")
    return batch.segment_recordings(batch.recordings(paths, ship=args.ship), params,
                                    functools.partial(fluent_source, frames=args.frames),
                                    workers=args.workers, scheduler=args.scheduler)


def run(args: argparse.Namespace) -> int:
    from ringseg import batch
    from ringseg.core.atomic import write_json
    from ringseg.core.progress import progress
    from ringseg.identify.pipeline import (
        executions,
        identify,
        identify_authors,
        identify_segments,
    )
    from ringseg.io.authors import read_authors_segments
    from ringseg.io.inputs import RECORDING_KINDS, input_kind, load_inputs
    from ringseg.io.result import result_json
    from ringseg.perception.fluents import frames_note
    from twin.fluent_source import fluent_sources

    kind = input_kind(Path(args.recordings[0]))
    params = params_from_args(args, kind)  # checked before the inputs are read
    done = None
    if kind in RECORDING_KINDS:  # one task per recording
        tracks, sources, done = segment_inputs(args, args.recordings, params)
        if not tracks:
            return batch.report(done)
        ident = identify_segments(tracks, params)
    else:
        inputs = load_inputs(args.recordings)
        sources = fluent_sources(inputs, args.frames)
        if inputs.kind == "authors":
            ident = identify_authors([read_authors_segments(f) for f in inputs.folders], params)
        else:
            bar = iter(progress(range(len(inputs.traces)), "identify", total=len(inputs.traces)))
            ident = identify(inputs.traces, sources, params, inputs.names, on_trace=lambda i: next(bar, None))
    out = result_json(ident, args.frames)
    write_json(args.out, out)
    n = len(out["segments"])
    n_rec = executions(ident.traces)[-1] + 1
    apart = sorted({t.name for t in ident.traces if t.track})
    print(f"{n} segments in {n_rec} recording(s), mode {params.mode}, frames {args.frames} -> {args.out}"
          + (f"; segmented per arm (both arms at once): {', '.join(apart)}" if apart else ""))
    if params.mode == "prototype":
        print("note: " + out["labels_used"])
    if (note := frames_note(sources)) is not None:
        print(note)
    return 0 if done is None else batch.report(done)
