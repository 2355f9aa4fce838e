"""`ringseg calibrate RECORDING (--touch FILE | --auto) [--scene FILE] [--out SCENE] [--overwrite]`:
each arm's board_from_rcm from jaw-tip touches of known scene points (ringseg.calibration)."""

from __future__ import annotations

import argparse

from ringseg.cli.options import add_table_arguments, read_options


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("recording", help="a recording with joints (or RCM-frame poses) in which the tool touches scene points")
    how = p.add_mutually_exclusive_group(required=True)
    how.add_argument("--touch", metavar="FILE", help="touch file (.json or .toml): per touch start, end (s) and "
                     "the point (a peg id, corner++/+-/-+/--, center), optionally the arm; docs/twin.md")
    how.add_argument("--auto", action="store_true",
                     help="find the touches: the moments the tool is still at a point of the scene")
    p.add_argument("--scene", default=None, metavar="FILE",
                   help="the scene to calibrate (default: the .scene.json beside the recording, else the default scene)")
    p.add_argument("--out", default=None, metavar="SCENE",
                   help="scene file to write (default: RECORDING's .scene.json beside it)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing scene file")
    add_table_arguments(p)


def run(args: argparse.Namespace) -> int:
    import numpy as np
    from scipy.spatial.transform import Rotation

    from ringseg.calibration.auto import find_touches, no_touch_reason
    from ringseg.calibration.touches import CalibrationError, calibrate, read_touches
    from ringseg.core.output import check_output_file
    from ringseg.io.recording import read_recording
    from ringseg.io.labels import labels_path_for
    from ringseg.io.scene import scene_for_recording, scene_path_for, write_scene
    from twin.scene_fit import check_scene, tips_in_rcm

    # what calibrate reads may not be its output, but for the recording's scene sidecar: writing the
    # calibrated scene there is its default (with --overwrite when one exists)
    inputs = [args.recording, labels_path_for(args.recording), args.touch, args.scene]
    out = check_output_file(args.out or scene_path_for(args.recording), overwrite=args.overwrite,
                            inputs=[p for p in inputs if p is not None], option="--out")
    touches = read_touches(args.touch) if args.touch else None
    trace = read_recording(args.recording, **read_options(args))
    scene = scene_for_recording(args.recording, args.scene)
    tips = {a: p for a in trace.arms if a in scene.board_from_rcm and (p := tips_in_rcm(trace, a)) is not None}
    if not tips:
        raise CalibrationError(args.recording, "no arm of the scene has joints or an RCM-frame pose in the recording")
    if touches is None:
        touches = find_touches(scene, tips, trace.time)
        if not touches:
            raise CalibrationError(args.recording, "--auto found no touch: " + no_touch_reason(scene, tips, trace.time)
                                   + "; record the tool resting on 3 or more pegs or corners, or give --touch")
        print(f"found {len(touches)} touches: " + ", ".join(f"{t.arm} {t.point} {t.start:.2f}-{t.end:.2f} s" for t in touches))
    new, fits = calibrate(scene, tips, trace.time, touches, where=str(args.recording))
    for f in fits:
        print(f"{f.arm} {f.point:8s} {f.start:7.2f}-{f.end:7.2f} s  residual {1000 * f.residual_m:.2f} mm")
    for arm in sorted({f.arm for f in fits}):
        a, b = np.asarray(scene.board_from_rcm[arm]), np.asarray(new.board_from_rcm[arm])
        moved = 1000 * np.linalg.norm(b[:3, 3] - a[:3, 3])
        turned = np.degrees(Rotation.from_matrix(b[:3, :3] @ a[:3, :3].T).magnitude())
        rms = 1000 * np.sqrt(np.mean([f.residual_m ** 2 for f in fits if f.arm == arm]))
        print(f"{arm}: board_from_rcm moved {moved:.1f} mm and turned {turned:.2f} deg from {scene.source}; "
              f"residual RMS {rms:.2f} mm")
    write_scene(new, out)
    from ringseg.io.scene import load_scene
    from ringseg.io.scene_check import calibration_note

    written = load_scene(out)
    warning = check_scene(trace, written)
    print(warning if warning else f"scene check ({calibration_note(written, sorted(written.calibration))}): "
          f"the tools stay on the board and in the workspace -> {out}")
    print(f"wrote {out}")
    return 0
