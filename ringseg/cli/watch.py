"""`ringseg watch SOURCE --reference R [--out segments.jsonl] [--rate 1.0] [--frames none|truth|twin]`.

Plays SOURCE (a recording) at ``--rate`` (1: real time, 0: as fast as possible) through the online
identifier fitted on the labelled recording R, and writes one JSON line per segment as it is
decided (``ringseg.online``): start, end, action, arms, track, distance, decided_at, delay, fluents.
A bad sample mid-stream is reported on one line with its time: time going backwards drops those
samples and goes on; a gap longer than the filters can bridge stops with exit 2 after the segments
still open are written. Ctrl-C closes the stream the same way.
"""

from __future__ import annotations

import argparse
import sys


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("source", help="a recording (.bag, .mcap, ROS 2 bag folder, .csv)")
    p.add_argument("--reference", required=True, help="a labelled recording (a .labels.json beside it): the prototypes")
    p.add_argument("--out", default=None, help="segments.jsonl (default: standard output)")
    p.add_argument("--overwrite", action="store_true", help="replace --out if it exists")
    p.add_argument("--rate", type=float, default=1.0, help="playback rate: 1 real time, 0 as fast as possible (default: 1)")
    p.add_argument("--frames", choices=("none", "truth", "twin"), default="none",
                   help="fluents: none (kinematics only), truth or twin (needs the scene beside each recording)")
    p.add_argument("--mode", choices=("prototype", "unsupervised"), default="prototype")


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from ringseg.core.output import check_output_file
    from ringseg.identify.params import IdentifyParams
    from ringseg.io.inputs import load_inputs
    from ringseg.online.follow import JsonLines, play
    from ringseg.online.identifier import OnlineIdentifier
    from ringseg.online.records import StreamError

    if args.out:
        check_output_file(args.out, inputs=[args.source, args.reference], overwrite=args.overwrite, option="--out")
    ref = load_inputs([args.reference])
    src = load_inputs([args.source])
    params = IdentifyParams.for_inputs(kind="recordings", frames=args.frames, mode=args.mode)
    ref_sources = src_sources = [None]
    if args.frames != "none":
        from twin.fluent_source import fluent_sources

        ref_sources, src_sources = fluent_sources(ref, args.frames), fluent_sources(src, args.frames)
    oi = OnlineIdentifier(params).fit(ref.traces[0], ref_sources[:1])
    fluents_at = src_sources[0]
    if args.frames == "twin":  # frames rendered in one replay at the changepoints spacing decides
        times: list[float] = []
        OnlineIdentifier.start(oi, lambda t: times.append(t))
        for t, v in play(src.traces[0], 0.0):
            oi.push(t, v)
        oi.close()
        fluents_at.prefetch([float(src.traces[0].time[0]), *times])
    out = JsonLines(args.out)
    oi.start(fluents_at)
    status, last = 0, None
    try:
        for t, v in play(src.traces[0], args.rate):
            if last is not None and (t <= last).any():
                print(f"error: {args.source}: time goes backwards at {float(t[np.argmax(t <= last)]):.3f} s; "
                      "those samples dropped", file=sys.stderr)
                t, v = t[t > last], v[t > last]
                if not len(t):
                    continue
            try:
                segs = oi.push(t, v)
            except StreamError as exc:
                print(f"error: {args.source}: {exc.what}", file=sys.stderr)
                status = 2
                break
            last = float(t[-1])
            for s in segs:
                out.write(s.to_dict())
    except KeyboardInterrupt:
        print(f"watch: interrupted at {last if last is not None else 0:.2f} s; closing the stream", file=sys.stderr)
        status = 130
    finally:
        for s in oi.close():
            out.write(s.to_dict())
        out.close()
    print(f"watch: {out.lines} segments", file=sys.stderr)
    return status
