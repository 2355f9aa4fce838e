"""`ringseg info RECORDING [--json]`: describe a recording (arms, topics, rates, gaps, cameras, labels).

``--example`` writes a small two-arm recording (``twin.example``) with the project's own writer into a
temporary folder and describes that.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from ringseg.cli.options import add_table_arguments, read_options
from ringseg.core.errors import ParameterError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("recording", nargs="?", help="a ROS 1 .bag, a ROS 2 bag folder, an .mcap or a .csv trace")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--measured", dest="source", action="store_const", const="measured",
                     help="read measured_* topics (default)")
    src.add_argument("--setpoint", dest="source", action="store_const", const="setpoint",
                     help="read setpoint_* topics")
    p.set_defaults(source="measured")
    p.add_argument("--topic", action="append", default=[], metavar="ROLE=TOPIC",
                   help="map a topic by hand, e.g. PSM1/joints=/robot/joint_states (roles: joints, jaw, cp, local_cp)")
    p.add_argument("--drop-nonfinite", action="store_true", help="drop samples with NaN or infinite values")
    p.add_argument("--gap", type=float, default=0.1, metavar="S", help="report gaps longer than S seconds (0.1)")
    add_table_arguments(p)
    p.add_argument("--scene", default=None, metavar="FILE",
                   help="scene the tools are checked against (default: the .scene.json beside the recording, "
                        "else the default scene)")
    p.add_argument("--example", action="store_true",
                   help="write a 10 s two-arm example recording with ringseg's own writer and describe it")


def _topic_map(items: list[str]) -> dict[str, str]:
    out = {}
    for item in items:
        role, sep, topic = item.partition("=")
        if not sep:
            raise ParameterError(f"--topic {item}", "expected ROLE=TOPIC, e.g. PSM1/joints=/PSM1/measured_js")
        out[role.strip()] = topic.strip()
    return out


def run(args: argparse.Namespace) -> int:
    from ringseg.io import read_recording
    from ringseg.io.describe import describe, describe_trials, format_description, format_trials
    from ringseg.io.inputs import input_kind
    from ringseg.io.jigsaws import read_jigsaws

    if args.example == bool(args.recording):
        raise ParameterError("ringseg info", "give a RECORDING or --example (not both)")
    kwargs = dict(source=args.source, topic_map=_topic_map(args.topic), drop_nonfinite=args.drop_nonfinite,
                  gap_threshold_s=args.gap, **read_options(args))
    if args.example:
        from ringseg.io import write_recording

        from twin.example import example_trace

        with tempfile.TemporaryDirectory(prefix="ringseg-example-") as d:
            trace, frames = example_trace()
            path = write_recording(trace, Path(d) / "example.bag", frames=frames)
            desc = describe(read_recording(path, **kwargs))
            desc["note"] = ("written by ringseg's own writer (dVRK 2.x topics, 2 arms, 100 Hz, FK-consistent poses) "
                            "into a temporary folder, then read back")
    elif Path(args.recording).is_dir() and input_kind(Path(args.recording)) == "jigsaws":
        desc = describe_trials(args.recording, read_jigsaws(args.recording))
    else:
        from ringseg.io.scene import scene_for_recording
        from twin.scene_fit import scene_check

        trace = read_recording(args.recording, **kwargs)
        desc = describe(trace)
        desc["scene_check"] = scene_check(trace, scene_for_recording(args.recording, args.scene))
    fmt = format_trials if "trials" in desc else format_description
    text = json.dumps(desc, indent=2, allow_nan=False) + "\n" if args.json else fmt(desc)
    try:
        sys.stdout.write(text)
        sys.stdout.flush()
    except BrokenPipeError:  # `ringseg info x | head`: the reader left, nothing is wrong
        sys.stdout = None  # type: ignore[assignment]
    return 0
