"""`ringseg dataset test-a|test-b|test-c --seed N --out DIR`: the paper's Test A, B or C performed in the
twin, written as labelled recordings with DIR/manifest.json."""

from __future__ import annotations

import argparse
import time

from ringseg.cli.arguments import add_batch_arguments, non_negative_int, positive_float


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("kind", choices=("test-a", "test-b", "test-c"),
                   help="test-a: 9 standard executions by 3 operator profiles; test-b: 1 + 9 noisy copies "
                        "(beta 0.01..0.09); test-c: standard, fallen, occupied, simultaneous")
    p.add_argument("--seed", type=non_negative_int, default=0, help="random seed (same seed, same bytes; default 0)")
    p.add_argument("--out", required=True, help="output folder (must be new or empty)")
    p.add_argument("--format", choices=("bag", "mcap"), default="bag", help="ROS 1 .bag (default) or ROS 2 .mcap")
    p.add_argument("--frames-hz", type=positive_float, default=None, metavar="HZ",
                   help="also record the scene camera's RGB-D frames at HZ (slow: about 0.3 s a frame)")
    p.add_argument("--operator", default=None, metavar="PROFILE",
                   help="who performs test-b/test-c: intermediate (default, a human profile) or autonomous "
                        "(the paper's robot executions: no hesitation, correction or tremor); test-a has its "
                        "three human profiles")
    p.add_argument("--overwrite", action="store_true", help="write into a non-empty folder, replacing our own files")
    add_batch_arguments(p, ship=False)


def run(args: argparse.Namespace) -> int:
    from ringseg.batch import mapper
    from ringseg.io import write_recording
    from ringseg.io.manifest import read_manifest
    from twin.dataset import make_dataset, summarize

    t0 = time.perf_counter()
    manifest = make_dataset(args.kind, args.seed, args.out, write_recording, fmt=args.format,
                            frames_hz=args.frames_hz, overwrite=args.overwrite,
                            operator=args.operator,
                            map_=mapper(args.workers, args.scheduler, f"{args.kind} executions"))
    entries = read_manifest(manifest)
    print(summarize(entries))
    print(f"{manifest}: {len(entries)} recordings in {time.perf_counter() - t0:.1f} s")
    return 0
