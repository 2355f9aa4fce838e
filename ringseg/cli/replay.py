"""`ringseg replay RECORDING [--scene FILE] [--at T ...|--every S] --out DIR`: replay a recording in the twin.

Writes ``DIR/object_poses.csv`` (every ring, peg, the base and each replayed arm's jaw pivot at every
sample, board frame, m), ``DIR/fk_parity.json`` and a plot ``fk_parity.png`` when the recording has
Cartesian poses,
``DIR/replay.json`` (arms replayed, missing or ignored, joint-limit violations, the scene used), and for
each requested time ``frame_<t>_rgb.png``, ``frame_<t>_depth.png`` (16-bit, mm) and ``frame_<t>.ply``.
Times are seconds on the recording's clock (``ringseg info`` shows its span).
"""

from __future__ import annotations

import argparse
import io
from pathlib import Path

import numpy as np

from ringseg.cli.arguments import add_overwrite
from ringseg.cli.options import add_table_arguments, read_options
from ringseg.core.errors import InputFileError, ParameterError

#: More frames than this need ``--max-frames``.
MAX_FRAMES = 200


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("recording", help="a ROS 1 .bag, a ROS 2 bag folder, an .mcap, or a .csv trace")
    p.add_argument("--scene", metavar="FILE", help="scene file (default: the recording's .scene.json, else the default scene)")
    when = p.add_mutually_exclusive_group()
    when.add_argument("--at", type=float, nargs="+", metavar="T", default=[], help="render RGB-D frames at these times (s)")
    when.add_argument("--every", type=float, metavar="S", help="render an RGB-D frame every S seconds")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (new or empty; written whole or not at all)")
    add_overwrite(p, "the outputs of that name in DIR")
    p.add_argument("--noise", action="store_true", help="add the D435-like depth noise model to rendered depth")
    p.add_argument("--seed", type=int, default=0, help="seed of the depth noise (0)")
    p.add_argument("--max-frames", type=int, default=MAX_FRAMES, help=f"refuse more frames than this ({MAX_FRAMES})")
    add_table_arguments(p)


def _read(path: str, options: dict | None = None):
    """The recording as a Trace: a joints + RCM-pose calibration CSV, or anything ringseg.io reads."""
    p = Path(path)
    if p.suffix.lower() == ".csv" and p.is_file() and not options:
        from twin.fk_parity import CLASSIC_CSV_COLUMNS, read_joint_pose_csv

        with p.open(encoding="utf-8", errors="replace") as f:
            header = f.readline()
        if all(c in header for c in CLASSIC_CSV_COLUMNS):
            return read_joint_pose_csv(p)
    from ringseg.io import read_recording

    return read_recording(path, **(options or {}))


def object_table(result, arms: list[str]) -> str:
    """The CSV text of every object at every sample."""
    cols = ["time"]
    blocks = [result.time[:, None]]
    for c, a in result.rings.items():
        cols += [f"ring_{c}_{k}" for k in ("x", "y", "z", "qx", "qy", "qz", "qw")]
        blocks.append(a)
    for pid, tip in result.pegs.items():
        cols += [f"peg_{pid}_{k}" for k in "xyz"]
        blocks.append(np.tile(tip, (len(result.time), 1)))
    cols += ["base_x", "base_y", "base_z"]
    blocks.append(np.zeros((len(result.time), 3)))
    for a in arms:
        cols += [f"{a}_jaw_pivot_{k}" for k in "xyz"]
        blocks.append(result.jaw_pivot[a][:, :3, 3])
    values = np.hstack(blocks)
    status_cols = [f"ring_{c}_status" for c in result.ring_status]
    buf = io.StringIO()
    buf.write(",".join(cols + status_cols) + "\n")
    statuses = list(zip(*result.ring_status.values()))
    for i, row in enumerate(values):
        buf.write(",".join(f"{v:.9g}" for v in row) + "," + ",".join(statuses[i]) + "\n")
    return buf.getvalue()


def run(args: argparse.Namespace) -> int:
    from ringseg.core.atomic import write_json, write_text
    from ringseg.core.output import check_output_folder, staged_folder
    from ringseg.core.progress import progress, stage
    from ringseg.core.times import requested_times
    from ringseg.io.scene import scene_for_recording
    from ringseg.io.sidecar import with_sidecars
    from twin import camera
    from twin.fk_parity import fk_parity, plot_parity
    from twin.replay import replay
    from twin.scene_fit import check_scene

    if args.max_frames < 0:
        raise ParameterError("--max-frames", f"expected a number >= 0, got {args.max_frames}")
    check_output_folder(args.out, inputs=with_sidecars([args.recording, args.scene]), overwrite=args.overwrite)
    stage(f"reading {args.recording}")
    trace = _read(args.recording, read_options(args))
    if not any(a.joints is not None for a in trace.arms.values()):
        raise InputFileError(args.recording, "no arm has joint positions, and the twin replays joints "
                                             "(a recording of poses alone is identified and viewed, not replayed)")
    scene = scene_for_recording(args.recording, args.scene)
    if (warning := check_scene(trace, scene)) is not None:
        print(warning)
    times = requested_times(trace, args.at, args.every, max_frames=args.max_frames)
    out = Path(args.out)
    noise = camera.DepthNoise() if args.noise else None
    stage(f"replaying {len(trace.time)} samples in the twin")
    result = replay(trace, scene, progress=True, render_at=times, noise=noise, seed=args.seed)
    arms = list(result.jaw_pivot)
    parity = fk_parity(trace, result, scene)
    with staged_folder(out, overwrite=args.overwrite, last=("replay.json",)) as tmp:  # whole, or nothing
        write_text(tmp / "object_poses.csv", object_table(result, arms))
        if parity:
            write_json(tmp / "fk_parity.json", {a: s.to_dict() for a, s in parity.items()})
            plot_parity(parity, tmp / "fk_parity.png")
        write_json(tmp / "replay.json", {
            "recording": str(args.recording), "scene": scene.source, "samples": len(trace.time),
            "duration_s": trace.duration, "arms_replayed": arms, "missing_arms": list(result.missing_arms),
            "ignored_arms": list(result.ignored_arms), "joint_limit_violations": dict(result.limit_violations),
            "frames": [f"frame_{t:010.4f}" for t in times],
            "final_ring_status": {c: s[-1] for c, s in result.ring_status.items()}})
        for t in progress(times, desc="frames", total=len(times)):
            frame = result.frames[t]
            stem = tmp / f"frame_{t:010.4f}"
            camera.write_rgb_png(stem.with_name(stem.name + "_rgb.png"), frame.rgb)
            camera.write_depth_png(stem.with_name(stem.name + "_depth.png"), frame.depth_m)
            camera.write_ply(stem.with_name(stem.name + ".ply"), camera.frame_to_cloud(frame))
    print(f"replayed {len(trace.time)} samples ({trace.duration:.1f} s) of {', '.join(arms) or 'no arm'}"
          + (f"; missing: {', '.join(result.missing_arms)}" if result.missing_arms else "")
          + (f"; ignored (not in the scene): {', '.join(result.ignored_arms)}" if result.ignored_arms else ""))
    for a, n in result.limit_violations.items():
        if n:
            print(f"{a}: {n} samples with joints outside the limits (drawn clamped, poses unclamped)")
    for a, s in parity.items():
        print(f"{a} FK parity ({s.reference}): max {s.max_position_error_mm:.4f} mm, median "
              f"{s.median_position_error_mm:.5f} mm, max {s.max_orientation_error_mrad:.3f} mrad over {s.samples} samples")
    print(f"wrote {out}/object_poses.csv" + (", fk_parity.json, fk_parity.png" if parity else "") + ", replay.json"
          + (f" and {len(times)} RGB-D frames" if times else ""))
    return 0
