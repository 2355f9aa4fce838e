"""`ringseg simulate --scenario S --operator O --seed N --out FILE`: one labelled ring-transfer recording
performed in the twin (FILE.bag or FILE.mcap, with FILE.labels.json and FILE.scene.json beside it)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ringseg.cli.arguments import non_negative_int, positive_float
from ringseg.core.errors import InputFileError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", default="standard",
                   help="standard | occupied | fallen | simultaneous | random (default standard)")
    p.add_argument("--operator", default="intermediate", help="expert | intermediate | novice (default intermediate)")
    p.add_argument("--seed", type=non_negative_int, default=0, help="random seed (same seed, same bytes; default 0)")
    p.add_argument("--out", required=True, help="output recording: .bag (ROS 1) or .mcap (ROS 2)")
    p.add_argument("--frames-hz", type=positive_float, default=None, metavar="HZ",
                   help="also record the scene camera's RGB-D frames at HZ (slow: about 0.3 s a frame)")
    p.add_argument("--overwrite", action="store_true", help="replace FILE and its sidecars if they exist")


def run(args: argparse.Namespace) -> int:
    from ringseg.core.output import check_output_file, staged_files
    from ringseg.io import write_recording
    from ringseg.io.labels import labels_path_for
    from ringseg.io.scene import scene_path_for
    from twin.dataset import write_execution
    from twin.execute import execute
    from twin.operators import get_operator
    from twin.scenarios import make_scenario

    out = Path(args.out)
    if out.suffix.lower() not in (".bag", ".mcap"):
        raise InputFileError(out, "expected a .bag (ROS 1) or .mcap (ROS 2) file name")
    for target in (out, labels_path_for(out), scene_path_for(out)):
        check_output_file(target, overwrite=args.overwrite)
    get_operator(args.operator)
    scenario = make_scenario(args.scenario, args.seed)
    ex = execute(scenario, args.operator, args.seed, frames_hz=args.frames_hz)
    with staged_files(out.parent, last=(out.name,)) as tmp:  # the recording and its sidecars, or nothing
        entry = write_execution(ex.trace, ex, tmp / out.name, write_recording, frames=ex.frames)
    print(f"{out}: {scenario.name} by {args.operator} (seed {args.seed}), {ex.trace.duration:.1f} s, "
          f"{entry['actions']} actions, {len(ex.frames)} camera frames; labels {labels_path_for(out).name}, "
          f"scene {scene_path_for(out).name}")
    return 0
