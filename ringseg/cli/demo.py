"""`ringseg demo [--out DIR] [--seed N]`: the main job on the embedded default (``viewer.demo``).

The twin performs the paper's Test C, perception reads twin-rendered frames, identification runs in
prototype and unsupervised mode, everything is evaluated against the true labels; a report, replay
pages and the perception check are written into DIR.
"""

from __future__ import annotations

import argparse
import sys

from ringseg.cli.arguments import non_negative_int


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="ringseg-demo", help="output folder (default: ./ringseg-demo)")
    p.add_argument("--seed", type=non_negative_int, default=1,
                   help="seed of the simulated executions (default 1; `ringseg dataset` defaults to 0, so the demo's "
                        "Test C is `ringseg dataset test-c --seed 1`)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the demo's own outputs in a folder that has them (nothing else is touched)")
    p.add_argument("--perception-every", type=float, default=4.0,
                   help="seconds between perception-check frames of the standard execution (default 4)")
    p.add_argument("--no-replays", action="store_true", help="skip the replay pages")


def run(args: argparse.Namespace) -> int:
    from viewer.demo import run_demo

    done = run_demo(args.out, seed=args.seed, overwrite=args.overwrite, perception_every=args.perception_every,
                    replays=not args.no_replays)
    for line in done.errors:
        print(line, file=sys.stderr)
    print(f"seed {args.seed}" + (" (the demo's default; `ringseg dataset` defaults to 0)" if args.seed == 1 else ""))
    for line in done.lines:
        print(line)
    return 0
