"""`ringseg watch SOURCE --reference R [--out segments.jsonl] [--rate 1.0] [--follow] [--idle S] [--live]`.

Streams SOURCE through the online identifier fitted on the labelled recording R (or on a
``result.json`` of ``ringseg identify``), and writes one JSON line per segment as it is decided
(``ringseg.online``): start, end, action, arms, track, distance, decided_at, delay, fluents.

SOURCE is played at ``--rate`` (1: real time, 0: as fast as possible) when it is a finished
recording; an MCAP file or ROS 2 bag folder (MCAP storage) that another process is still writing
(an MCAP without its closing magic, a folder without metadata.yaml; or any with ``--follow``,
which also waits for it to appear) is followed as ``tail -f`` does, until the writer closes it or
nothing new came for ``--idle`` s. Lag behind the writer: a segment is written one poll (0.05 s)
after the samples that decide it are in the file; the identifier decides it ``lag_s +
savgol_window / 2 / rate + lookahead_s + horizon_s`` (+ up to ``hop_s``) after its end, 1.35 s of
stream by default, longer while candidate changepoints keep coming within ``horizon_s`` of each
other (up to ``max_cluster_s``; on Test C the median delay is 1.41 s, the 95th percentile 2.23 s).

Bad input mid-stream is reported on one line with its stream time. Where the stream can go on it
does: a message that does not decode is left out, samples whose time goes backwards are dropped.
Where it cannot (a gap longer than the filters bridge, a damaged MCAP record) the segments still
open are written and the command exits 2. Ctrl-C closes the stream the same way (exit 130).
Nothing decided before is lost: every line is one ``write`` of a whole line, flushed at once.
"""

from __future__ import annotations

import argparse
import sys


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("source", help="a recording (.bag, .mcap, ROS 2 bag folder, .csv), or one being written")
    p.add_argument("--reference", required=True,
                   help="a labelled recording (a .labels.json beside it), a dataset folder, or a result.json of "
                        "identify: the prototypes")
    p.add_argument("--out", default=None, help="segments.jsonl (default: standard output)")
    p.add_argument("--overwrite", action="store_true", help="replace --out if it exists")
    p.add_argument("--rate", type=float, default=1.0, help="playback rate: 1 real time, 0 as fast as possible (default: 1)")
    p.add_argument("--follow", action="store_true",
                   help="follow SOURCE as it is written (waits for it to appear); automatic for an unfinished MCAP")
    p.add_argument("--idle", type=float, default=None, metavar="S",
                   help="when following: stop once nothing new came for S seconds (default: until the writer closes it)")
    p.add_argument("--frames", choices=("none", "truth", "twin"), default="none",
                   help="fluents: none (kinematics only), truth or twin (needs the scene beside each recording)")
    p.add_argument("--mode", choices=("prototype", "unsupervised"), default="prototype",
                   help="prototype: one labelled seed per action of the reference (default); unsupervised: the "
                        "medoids of the reference's unsupervised groups, no label read")
    p.add_argument("--live", action="store_true", help="also show the arms and the labels in the meshcat viewer")


def _is_followed(args: argparse.Namespace) -> bool:
    from pathlib import Path

    from ringseg.online.tail import is_complete

    p = Path(args.source)
    if args.follow:
        return True
    growing = p.is_dir() and any(p.glob("*.mcap")) or p.suffix.lower() == ".mcap"
    return growing and p.exists() and not is_complete(p)


def run(args: argparse.Namespace) -> int:
    from ringseg.core.errors import ParameterError
    from ringseg.core.output import check_output_file
    from ringseg.identify.params import IdentifyParams
    from ringseg.io.inputs import load_inputs
    from ringseg.io.sidecar import with_sidecars
    from ringseg.online.follow import JsonLines, follow, play
    from ringseg.online.reference import fit_reference

    followed = _is_followed(args)
    if args.out:
        check_output_file(args.out, inputs=with_sidecars([args.source, args.reference]), overwrite=args.overwrite,
                          option="--out")
    if followed and args.frames != "none":
        raise ParameterError("--frames", "fluents from the twin need the whole recording; a followed recording "
                                         "is watched with --frames none")
    params = IdentifyParams.for_inputs(kind="recordings", frames=args.frames, mode=args.mode)
    sources = None
    if args.frames != "none":
        from twin.fluent_source import fluent_sources

        def sources(inputs):
            return fluent_sources(inputs, args.frames)
    oi, _ = fit_reference(args.reference, params, sources)
    fluents_at = None
    if followed:
        chunks = follow(args.source, idle_s=args.idle, warn=_warn, stopped=(stopped := []))
    else:
        src = load_inputs([args.source])
        trace = src.traces[0]
        if sources is not None:
            fluents_at = sources(src)[0]
            if args.frames == "twin":  # frames rendered in one replay at the changepoints spacing decides
                times: list[float] = []
                oi.start(lambda t: times.append(t))
                for t, v in play(trace, 0.0):
                    oi.push(t, v)
                oi.close()
                fluents_at.prefetch([float(trace.time[0]), *times])
        chunks = play(trace, args.rate)
    live = None
    if args.live:
        from ringseg.cli.live_watch import LiveWatch

        live = LiveWatch(args.source)
    out = JsonLines(args.out)
    oi.start(fluents_at)
    if followed:
        seg = oi.segmenter_
        lag = seg.lag_s + oi.params.segmentation.savgol_window // 2 * seg.dt + seg.lookahead_s + seg.horizon_s + seg.hop_s
        print(f"watch: following {args.source} (a segment is written {lag:.2f} s of stream after its end, more while "
              "candidate changepoints follow each other, plus one poll)", file=sys.stderr, flush=True)
    try:
        status = _stream(oi, chunks, out, args.source, live)
    finally:
        if live is not None:
            live.finish()
    if followed and status == 0 and stopped and stopped[-1] == "idle":
        print(f"watch: {args.source}: nothing new for {args.idle:g} s; stream closed", file=sys.stderr)
    print(f"watch: {out.lines} segments", file=sys.stderr)
    return status


def _warn(line: str) -> None:
    print(f"warning: {line}", file=sys.stderr, flush=True)


def _stream(oi, chunks, out, source: str, live) -> int:
    """Push every chunk, write every decided segment; close the stream at its end, on a bad
    sample that stops it (exit 2) or on Ctrl-C (exit 130)."""
    import numpy as np

    from ringseg.core.errors import RingsegError
    from ringseg.online.records import StreamError

    status, last = 0, None
    try:
        for t, v in chunks:
            if last is not None and (t <= last).any():
                _warn(f"{source}: time goes backwards at {float(t[np.argmax(t <= last)]):.3f} s; those samples dropped")
                t, v = t[t > last], v[t > last]
                if not len(t):
                    continue
            try:
                segs = oi.push(t, v)
            except StreamError as exc:
                for s in exc.decided:
                    out.write(s.to_dict())
                print(f"error: {source}: {exc.what}", file=sys.stderr)
                status = 2
                break
            last = float(t[-1])
            for s in segs:
                out.write(s.to_dict())
            if live is not None:
                live.update(t, v, segs)
    except KeyboardInterrupt:
        print(f"watch: interrupted at {last if last is not None else 0:.2f} s; closing the stream", file=sys.stderr)
        status = 130
    except RingsegError as exc:  # the followed file is damaged: stop where it is
        print(f"error: {exc.where}: {exc.what} (at {last if last is not None else 0:.3f} s)", file=sys.stderr)
        status = 2
    finally:
        segs = oi.close()
        for s in segs:
            out.write(s.to_dict())
        if live is not None:
            live.update(None, None, segs)
        out.close()
    return status
