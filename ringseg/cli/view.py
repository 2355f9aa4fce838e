"""`ringseg view`: a self-contained browser replay of a recording and its result (see docs/viewer.md).

The page is made by ``viewer.from_twin.replay_page``; ``--live`` also serves it (``viewer.live``).
"""

from __future__ import annotations

import argparse

from ringseg.cli.arguments import add_overwrite
from ringseg.cli.options import add_table_arguments, read_options


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("recording", help="the recording (bag folder or file) to replay")
    p.add_argument("--result", help="result.json of `ringseg identify` (identified segments)")
    p.add_argument("--scene", help="scene file (default: the one beside the recording, else the default scene)")
    p.add_argument("--out", required=True, help="the HTML file to write (replay.html)")
    add_overwrite(p, "--out")
    p.add_argument("--fps", type=float, default=30.0, help="animation frames per second, at most 30 (default 30)")
    p.add_argument("--perception", type=int, default=0, metavar="N",
                   help="perception overlay at up to N identified changepoints (twin-rendered RGB-D, detection "
                        "vs truth; about 0.2 s each; default 0 = off)")
    p.add_argument("--live", action="store_true",
                   help="also serve the scene through meshcat's own server on localhost until Ctrl-C")
    add_table_arguments(p)
    p.add_argument("--live-seconds", type=float, default=None, help=argparse.SUPPRESS)  # tests: stop after this


def run(args: argparse.Namespace) -> int:
    from viewer.from_twin import replay_page

    out, inp = replay_page(args.recording, args.out, result=args.result, scene_file=args.scene, fps=args.fps,
                           perception=args.perception, overwrite=args.overwrite,
                           read_options=read_options(args), warn=print)
    print(out)
    if args.live:
        from viewer.live import serve

        serve(inp, seconds=args.live_seconds)
    return 0
