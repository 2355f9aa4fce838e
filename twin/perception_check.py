"""Perception checked against the twin's truth (``ringseg perceive``).

The twin replays a recording, renders the scene camera at the chosen times (or the recording's own
RGB-D frames are read), perception reads each frame and is compared with the twin's truth: position
errors, detection precision/recall (objects at least half visible), fluent agreement, time per
frame. Visibility is measured in the twin: an object's pixels in the frame over its pixels rendered
alone.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ringseg.core.atomic import write_json
from ringseg.core.errors import InputFileError, ParameterError
from ringseg.core.model import Trace
from ringseg.core.output import check_output_folder, staged_folder
from ringseg.core.progress import progress, stage
from ringseg.core.times import requested_times
from ringseg.fluents.arms import arm_states_at
from ringseg.io.cameras import rgbd_frame_at
from ringseg.io.recording import read_recording
from ringseg.io.scene import Scene, scene_for_recording
from ringseg.io.sidecar import with_sidecars
from ringseg.perception.check import (FrameCase, HSVRanges, fit_colours_from, hsv_ranges_json, perceive_case,
                                      write_check)
from ringseg.perception.detect import config_for_scene
from ringseg.perception.draw import draw_detection
from ringseg.perception.validate import summarize

SOURCES = ("twin", "recorded")


def _pixel_counts(world, ring_rows: Mapping[str, np.ndarray]) -> dict[str, int]:
    """Object name -> pixels in a render of ``world`` with the rings placed at ``ring_rows`` (7,)."""
    import pybullet as pb

    for colour, row in ring_rows.items():
        pb.resetBasePositionAndOrientation(world.rings[colour].body, list(row[:3]), list(row[3:7]),
                                           physicsClientId=world.client)
    _, seg = world.render(with_segmentation=True)
    return seg.visible()


def _visibility(seg, alone: Mapping[str, int]) -> dict[str, float]:
    """Object id -> visible pixels in the frame / pixels with nothing else in the view."""
    n_vis = seg.visible()
    return {k: (n_vis.get(k, 0) / c if c else 0.0) for k, c in alone.items() if k.startswith(("ring:", "peg:"))}


def frames_at(trace: Trace, scene: Scene, times: Sequence[float], *, noise: bool, seed: int, source: str = "twin",
              where: str = "recording") -> list[FrameCase]:
    """The :class:`FrameCase` list of ``trace`` at ``times`` (s): the twin replays the trace (truth,
    and the rendered frames for ``source="twin"``, with the depth noise when ``noise``, seeded by
    ``(seed, frame index)``); ``"recorded"`` reads the recording's own RGB-D topics, with the scene's
    camera pose. Visibility: an object's pixels in the frame over its pixels rendered alone (a world
    without arms, the other rings moved away; pegs once, rings per frame)."""
    from twin.camera import DepthNoise
    from twin.replay import replay
    from twin.world import World

    stage(f"replaying {where} in the twin ({len(times)} frames)")
    res = replay(trace, scene, render_at=times if source == "twin" else (), noise=None, with_segmentation=True,
                 progress=None)
    calib = None if all(a.position is not None for a in trace.arms.values()) else scene.board_from_rcm
    cases = []
    away = {c: np.array([10.0 + i, 10.0, -5.0, 0.0, 0.0, 0.0, 1.0]) for i, c in enumerate(res.rings)}
    with World(dataclasses.replace(scene, board_from_rcm={})) as empty:  # no arms: nothing occludes
        pegs_alone = {k: n for k, n in _pixel_counts(empty, away).items() if k.startswith("peg:")}
        for k, t in enumerate(times):
            i = max(0, int(np.searchsorted(res.time, t, side="right")) - 1)
            if source == "twin":
                frame, seg = res.frames[t]
                if noise:  # independent noise per frame, seeded by (seed, frame index)
                    depth = DepthNoise().apply(frame.depth_m, np.random.default_rng([seed, k]))
                    frame = dataclasses.replace(frame, depth_m=depth)
                alone = dict(pegs_alone)
                for c, a in res.rings.items():  # each ring alone (the others moved away)
                    alone[f"ring:{c}"] = _pixel_counts(empty, {**away, c: a[i]}).get(f"ring:{c}", 0)
                visible = _visibility(seg, alone)
            else:
                frame = dataclasses.replace(rgbd_frame_at(trace, t), board_from_camera=scene.board_from_camera)
                visible, seg = None, None
            cases.append(FrameCase(t, frame, res.object_poses(i), visible, arm_states_at(trace, t, board_from_rcm=calib),
                                   seg))
    return cases


def check_recording(recording: str | Path, out: str | Path, *, scene_file: str | Path | None = None,
                    at: Sequence[float] | None = None, every: float | None = None, source: str = "twin",
                    noise: bool = False, seed: int = 0, min_visible: float = 0.5,
                    hsv_ranges: HSVRanges | None = None, fit_colours: bool = False, images: bool = True,
                    overwrite: bool = False) -> tuple[dict, dict]:
    """Check perception on ``recording`` at ``at`` (s) or ``every`` seconds (default 1) and write
    ``out/perception.json`` (the summary), ``out/perception_details.json``, ``out/errors.png`` and,
    with ``images``, ``out/frames/frame_<i>_<t>s.png`` (detections drawn). Returns (summary, details).

    The scene is ``scene_file``, else the one beside the recording, else the default scene.
    ``hsv_ranges`` replace the default ranges of the colours they name; ``fit_colours`` fits all of
    them to the first frame's twin segmentation instead (written to ``out/hsv_ranges.json``).
    Recall counts objects at least ``min_visible`` visible. OpenCV runs on one thread meanwhile (small
    images: its pool only adds waiting to the wall-clock time per frame).
    """
    import cv2

    out = check_output_folder(out, inputs=with_sidecars([recording, scene_file]), overwrite=overwrite)
    if not 0.0 <= min_visible <= 1.0:
        raise ParameterError("--min-visible", f"expected a fraction in [0, 1], got {min_visible}")
    if source not in SOURCES:
        raise ParameterError("--frames", f"expected one of {', '.join(SOURCES)}, got {source!r}")
    if fit_colours and source != "twin":
        raise ParameterError("--fit-colours", "needs the twin's segmentation (--frames twin)")
    rec = Path(recording)
    if not rec.exists():
        raise InputFileError(rec, "not found")
    trace = read_recording(rec)
    scene = scene_for_recording(rec, scene_file)
    times = requested_times(trace, at, every, default_every=1.0)
    cfg = config_for_scene(scene)
    if hsv_ranges:
        cfg = dataclasses.replace(cfg, hsv_ranges={**cfg.hsv_ranges, **hsv_ranges})
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    fitted = None
    try:
        cases = frames_at(trace, scene, times, noise=noise, seed=seed, source=source, where=str(rec))
        if fit_colours:
            ranges = fit_colours_from(cases[0])
            cfg = dataclasses.replace(cfg, hsv_ranges=ranges)
            fitted = hsv_ranges_json(ranges)
        comparisons, pictures = [], []
        for k, case in enumerate(progress(cases, desc="perceive", total=len(cases))):
            cmp, det = perceive_case(case, scene, cfg, min_visible=min_visible,
                                     where=f"{rec}: frame at {case.time:.3f} s")
            comparisons.append(cmp)
            if images:
                pictures.append((Path("frames") / f"frame_{k:04d}_{case.time:08.3f}s.png",
                                 draw_detection(case.frame, det, case.truth)))
    finally:
        cv2.setNumThreads(threads)
    main, details = summarize(comparisons, min_visible)
    details = {"recording": str(rec), "frames_source": source, "noise": bool(noise), **details}
    with staged_folder(out, overwrite=overwrite, last=("perception.json",)) as tmp:  # whole, or nothing
        if fitted is not None:
            write_json(tmp / "hsv_ranges.json", fitted)
        write_check(tmp, main, details, comparisons, [(tmp / name, img) for name, img in pictures])
    return main, details
