"""A replay page from a recording replayed in the twin (``ringseg view``, the demo's replay pages).

The glue between ``ringseg`` (the recording, its labels, the result, perception), ``twin`` (scene,
replay, joint limits, URDF) and the page (:mod:`viewer.page`). The PyBullet modules of the twin are
imported only when a page is made (a request that cannot be made fails before).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ringseg.core.errors import InputFileError, ParameterError, RingsegError
from ringseg.core.model import JOINT_NAMES, Segment, Trace
from ringseg.core.output import check_output_file
from ringseg.core.progress import progress, stage
from ringseg.io.inputs import input_kind
from ringseg.io.jigsaws import first_trial
from ringseg.io.recording import read_recording
from ringseg.io.scene import Scene, scene_for_recording
from ringseg.io.sidecar import with_sidecars
from ringseg.perception.detect import config_for_scene
from ringseg.perception.fluents import perceive_fluents
from twin.kinematics import drawn_joints
from twin.scene_fit import check_scene
from viewer.animation import MAX_FPS, Motion, resample
from viewer.page import PageInput, write_page
from viewer.perception import Snapshot
from viewer.result import read_result
from viewer.scene import SceneGeometry, arm_model

if TYPE_CHECKING:
    from twin.replay import ReplayResult


def scene_geometry(scene: Scene) -> SceneGeometry:
    """A :class:`ringseg.io.scene.Scene` as the viewer's :class:`SceneGeometry`."""
    fov = float(np.degrees(2 * np.arctan2(scene.camera.height / 2, scene.camera.fy)))
    return SceneGeometry(board_size=tuple(float(v) for v in scene.plate_size),
                         pegs={k: np.asarray(v, dtype=float) for k, v in scene.pegs.items()},
                         peg_radius=float(scene.peg_radius), ring_radius=float(scene.ring_radius),
                         ring_tube=float(scene.tube_radius), rings=tuple(scene.layout),
                         board_from_rcm=dict(scene.board_from_rcm), board_from_camera=scene.board_from_camera,
                         camera_fov_deg=fov)


def arm_joint_track(actuated: tuple[str, ...], joints: np.ndarray, jaw: np.ndarray | None) -> np.ndarray:
    """(n, len(actuated)) URDF joint values drawn for an arm, clamped as the twin draws them.

    ``joints`` (n, 6) in ``JOINT_NAMES`` order; ``jaw`` (n,) total opening (rad) or None (closed).
    The first jaw joint turns by half the opening; mimic joints are posed by the page.
    """
    from twin.robot import JAW_JOINTS

    q, half_jaw = drawn_joints(joints, jaw)
    n = len(q)
    cols = []
    for name in actuated:
        if name in JOINT_NAMES:
            cols.append(q[:, JOINT_NAMES.index(name)])
        elif name == JAW_JOINTS[0]:
            cols.append(half_jaw)
        else:
            raise InputFileError("urdf/psm.urdf", f"actuated joint {name!r} is neither a PSM joint nor {JAW_JOINTS[0]}")
    return np.column_stack(cols) if cols else np.zeros((n, 0))


def changepoints(segments: Sequence[Segment] | None, t0: float, t1: float, n: int) -> list[float]:
    """Up to ``n`` segment start times strictly inside (t0, t1), evenly chosen among them (s)."""
    starts = sorted({round(float(s.start), 6) for s in segments or () if t0 < s.start < t1})
    if n <= 0 or not starts:
        return []
    if len(starts) <= n:
        return starts
    return [starts[int(i)] for i in np.linspace(0, len(starts) - 1, n).round().astype(int)]


def snapshots(rep: ReplayResult, scene: Scene) -> list[Snapshot]:
    """Perception snapshots of the frames the replay rendered: twin cloud, detection, truth."""
    from twin.camera import frame_to_cloud

    cfg = config_for_scene(scene)
    out = []
    for t, frame in progress(sorted(rep.frames.items()), desc="perception", total=len(rep.frames)):
        frame = frame[0] if isinstance(frame, tuple) else frame
        i = max(0, int(np.searchsorted(rep.time, t, side="right")) - 1)
        try:
            det = perceive_fluents(frame, None, ring_radius=scene.ring_radius, config=cfg,
                                   where=f"frame at {t:.3f} s").detection
            found, missing = det.poses, dict(det.missing)
        except RingsegError as exc:
            found, missing = None, {"frame": str(exc)}
        out.append(Snapshot(t=float(t), cloud=frame_to_cloud(frame, stride=4), detected=found,
                            truth=rep.object_poses(i), missing=missing))
    return out


def build_input(recording: str | Path, trace: Trace, scene: Scene, replay: ReplayResult,
                identified: Sequence[Segment] | None, fps: float, subtitle: str = "",
                perception: Sequence[Snapshot] = (), notes: dict | None = None) -> PageInput:
    """The :class:`PageInput` of a replayed trace (arms from the URDF, rings from the replay), at
    ``fps`` animation frames per second."""
    from twin.robot import JAW_PIVOT_LINK, PSM_URDF

    time = np.asarray(replay.time, dtype=float)
    trace_time = np.asarray(trace.time, dtype=float)
    models, joints, names = [], {}, {}
    same = len(trace_time) == len(time) and np.allclose(trace_time, time)
    for arm, T in scene.board_from_rcm.items():
        at = trace.arms.get(arm)
        m = arm_model(PSM_URDF, arm, T, JAW_PIVOT_LINK)
        if at is None or at.joints is None:  # the twin parks an arm the trace does not drive at q = 0
            q, jaw = np.zeros((len(time), 6)), None
        else:
            q = at.joints if same else resample(trace_time, at.joints, time)
            jaw = None if at.jaw is None else (at.jaw if same else resample(trace_time, at.jaw, time)[:, 0])
        models.append(m)
        joints[arm] = arm_joint_track(m.actuated, q, jaw)
        names[arm] = m.actuated
    motion = Motion(time=time, joints=joints, joint_names=names,
                    jaw_pivot={a: np.asarray(v, float) for a, v in replay.jaw_pivot.items()},
                    rings={c: np.asarray(v, float) for c, v in replay.rings.items()},
                    ring_status=dict(getattr(replay, "ring_status", {}) or {}))
    return PageInput(title=Path(recording).name, subtitle=subtitle, motion=motion, scene=scene_geometry(scene),
                     arms=models, identified=identified, truth=trace.segments, fps=fps, perception=perception,
                     notes=notes)


def _check_request(recording: str | Path, out: str | Path, result: str | Path | None,
                   scene_file: str | Path | None, fps: float, perception: int, overwrite: bool) -> None:
    """:class:`ParameterError`/:class:`InputFileError` for a page request that cannot be made."""
    if perception < 0:
        raise ParameterError("--perception", f"expected a number of changepoints >= 0, got {perception}")
    if not 0 < fps <= MAX_FPS:
        raise ParameterError("--fps", f"expected 0 < fps <= {MAX_FPS:g}, got {fps}")
    page = Path(out)
    if page.suffix.lower() not in (".html", ".htm"):
        raise ParameterError("--out", f"expected an .html file name, got {str(out)!r}")
    check_output_file(page, inputs=with_sidecars([recording, result, scene_file]), overwrite=overwrite)
    if not Path(recording).exists():
        raise InputFileError(recording, "no such recording")
    if result is not None and not Path(result).is_file():
        raise InputFileError(result, "no such result file")
    if scene_file is not None and not Path(scene_file).is_file():
        raise InputFileError(scene_file, "no such scene file")


def replay_page(recording: str | Path, out: str | Path, *, result: str | Path | None = None,
                scene_file: str | Path | None = None, fps: float = 30.0, perception: int = 0,
                overwrite: bool = False, read_options: dict | None = None,
                warn: Callable[[str], None] | None = None) -> tuple[Path, PageInput]:
    """Replay ``recording`` in the twin and write its page to ``out`` (.html); returns (the page's
    path, its :class:`PageInput`).

    ``result``: a ``result.json`` whose segments of this recording are shown beside the true labels.
    The scene is ``scene_file``, else the one beside the recording, else the default scene.
    ``perception``: perception snapshots at up to this many identified changepoints (the true ones
    without a result). Bad requests raise before any work (:class:`ParameterError` naming the option);
    an existing ``out`` is replaced only with ``overwrite`` (:mod:`ringseg.core.output`).
    ``read_options``: keyword arguments of :func:`read_recording` (a table's column map, its rate).
    ``warn`` is given the scene check's one line (``twin.scene_fit.check_scene``) when the tools leave the board.
    """
    if Path(recording).is_dir() and input_kind(Path(recording)) == "jigsaws":
        recording = first_trial(recording)
        stage(f"a JIGSAWS task folder: its first trial, {recording}")
    _check_request(recording, out, result, scene_file, fps, perception, overwrite)
    from twin.replay import replay

    stage(f"reading {recording}")
    trace = read_recording(recording, **(read_options or {}))
    scene = scene_for_recording(recording, scene_file)
    if warn is not None and (w := check_scene(trace, scene)) is not None:
        warn(w)
    arms = tuple(dict.fromkeys(list(scene.board_from_rcm) + list(trace.arms)))
    notes: dict = {}
    identified = read_result(result, recording, arms, notes) if result else None
    times = changepoints(identified if identified is not None else trace.segments,
                         float(trace.time[0]), float(trace.time[-1]), perception)
    stage("replaying in the twin" + (f", rendering {len(times)} frames" if times else ""))
    rep = replay(trace, scene, render_at=times)
    inp = build_input(recording, trace, scene, rep, identified, fps, subtitle=Path(result).name if result else "",
                      perception=snapshots(rep, scene) if times else (), notes=notes)
    stage(f"writing {out}")
    return write_page(out, inp), inp
