"""Video clips of a replayed recording: the twin rendered at 30 fps from a view, labels burnt in, written
atomically with OpenCV's VideoWriter.

A clip replays nothing itself: :func:`twin.replay.replay` gives the rings' poses at every sample, and a
display :class:`~twin.world.World` (the mesh PSMs, or for the ``camera`` view the primitive ones the
twin's RGB-D camera renders: that view is what perception sees) is posed at each frame time: joints
interpolated between samples, rings as at the sample before. Links wholly outside the view are not
drawn (:class:`LinkCuller`; TinyRenderer would still pay for them).
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import sys
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np
import pybullet as pb

from ringseg.core.atomic import atomic_path
from ringseg.core.errors import ParameterError
from ringseg.core.model import CameraIntrinsics, Trace
from ringseg.io.scene import Scene
from twin import camera
from twin import robot as rb
from twin.clip_views import check_view, view_camera
from twin.world import World

FPS = 30.0
#: OpenCV fourcc by output extension: mp4v in .mp4 (MPEG-4 part 2), VP8 in .webm (what Chromium plays)
FOURCC = {".mp4": "mp4v", ".webm": "VP80"}
#: Banner height (px) and text scale of the burnt-in labels.
BANNER_PX = 26
TEXT_SCALE = 0.5


def frame_times(start: float, end: float, fps: float = FPS) -> np.ndarray:
    """The frame times of a clip of [start, end] s: ``floor((end - start) fps)`` frames from ``start``, one
    every 1/fps s (:class:`ParameterError` when the span is shorter than one frame or not finite)."""
    if not (math.isfinite(start) and math.isfinite(end)) or end <= start:
        raise ParameterError("clip span", f"expected finite times with end > start, got {start!r} .. {end!r}")
    n = int(math.floor((end - start) * fps + 1e-9))
    if n < 1:
        raise ParameterError("clip span", f"{end - start:.4f} s is shorter than one frame at {fps:g} fps")
    return start + np.arange(n) / fps


@functools.lru_cache(maxsize=64)
def _obj_bounds(path: str) -> np.ndarray:
    """(2, 3) min and max of an OBJ file's vertices (m)."""
    rows = [line.split()[1:4] for line in Path(path).read_text().splitlines() if line.startswith("v ")]
    v = np.asarray(rows, dtype=float)
    return np.stack([v.min(axis=0), v.max(axis=0)])


def _local_corners(vis) -> np.ndarray:
    """(8, 3) corners of a box holding one PyBullet visual shape, in its link frame (m)."""
    geom, dims, fname, pos, orn = vis[2], vis[3], vis[4], vis[5], vis[6]
    if geom == pb.GEOM_MESH:
        lo, hi = _obj_bounds(fname.decode()) * np.asarray(dims)
        return _turned(camera.box_corners((hi - lo) / 2, (hi + lo) / 2), pos, orn)
    half = {pb.GEOM_BOX: lambda d: np.asarray(d[:3]) / 2, pb.GEOM_SPHERE: lambda d: np.full(3, d[0]),
            pb.GEOM_CYLINDER: lambda d: np.array([d[1], d[1], d[0] / 2]),
            pb.GEOM_CAPSULE: lambda d: np.array([d[1], d[1], d[0] / 2 + d[1]])}[geom](dims)
    return camera.box_corners(half, pos, orn)


def _turned(points: np.ndarray, pos, orn) -> np.ndarray:
    from ringseg.core.rotations import matrix_from_quat

    return points @ matrix_from_quat(np.asarray(orn)).T + np.asarray(pos)


class LinkCuller:
    """Hides (alpha 0: TinyRenderer skips them) the arm links whose visual boxes lie wholly outside a
    view's frustum, and shows them again when they come back into it."""

    def __init__(self, world: World):
        self.world = world
        self.links: list[tuple[int, int, np.ndarray, tuple]] = []  # body, link, (8k, 3) corners, rgba
        for r in world.robots.values():
            per_link: dict[int, list[np.ndarray]] = {}
            rgba: dict[int, tuple] = {}
            for vis in pb.getVisualShapeData(r.body, physicsClientId=world.client):
                per_link.setdefault(vis[1], []).append(_local_corners(vis))
                rgba.setdefault(vis[1], tuple(vis[7]))
            for link, c in per_link.items():
                self.links.append((r.body, link, np.concatenate(c), rgba[link]))
        self.hidden: set[tuple[int, int]] = set()

    def update(self, K: CameraIntrinsics, board_from_camera: np.ndarray) -> list[np.ndarray]:
        """Hide or show every link for this view; returns the (8k, 3) board-frame corners of the boxes of
        each link shown."""
        from ringseg.core.rotations import matrix_from_quat

        c = self.world.client
        T = np.asarray(board_from_camera, float)
        shown = []
        for body, link, corners, rgba in self.links:
            if link < 0:
                pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=c)
            else:
                pos, orn = pb.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=c)[4:6]
            world_pts = corners @ matrix_from_quat(np.asarray(orn)).T + np.asarray(pos)
            x, y, z = ((world_pts - T[:3, 3]) @ T[:3, :3]).T
            u, v = K.fx * x + (K.cx + 0.5) * z, K.fy * y + (K.cy + 0.5) * z  # homogeneous pixel coordinates
            outside = (np.all(z <= camera.NEAR_M) or np.all(u < 0) or np.all(u > K.width * z)
                       or np.all(v < 0) or np.all(v > K.height * z))
            key = (body, link)
            if outside != (key in self.hidden):
                pb.changeVisualShape(body, link, rgbaColor=(*rgba[:3], 0.0) if outside else rgba, physicsClientId=c)
                (self.hidden.add if outside else self.hidden.discard)(key)
            if not outside:
                shown.append(world_pts)
        return shown


class Visibility:
    """Hide and show whole bodies (alpha 0: TinyRenderer skips them), their colours remembered."""

    def __init__(self, client: int, bodies: Iterable[int]):
        self.client = client
        self.rgba = {b: {v[1]: tuple(v[7]) for v in pb.getVisualShapeData(b, physicsClientId=client)} for b in bodies}

    def show(self, bodies: Iterable[int], visible: bool) -> None:
        for b in bodies:
            for link, rgba in self.rgba[b].items():
                pb.changeVisualShape(b, link, rgbaColor=rgba if visible else (*rgba[:3], 0.0), physicsClientId=self.client)


class ClipRenderer:
    """Renders frames of a replayed trace from one view (use as a context manager)."""

    def __init__(self, trace: Trace, scene: Scene, replayed, view: str):
        self.view = check_view(view, scene)
        self.trace, self.scene, self.replayed = trace, scene, replayed
        self.world = World(scene, psm_urdf=None if view == "camera" else rb.PSM_URDF)
        self.culler = LinkCuller(self.world)
        self.time = np.asarray(trace.time, float)
        w = self.world
        self.rings = {c: r.body for c, r in w.rings.items()}
        self.visibility = Visibility(w.client, [w.plate, *w.pegs.values(), *self.rings.values(),
                                                *(r.body for r in w.robots.values())])
        out = scene.ring_radius + scene.tube_radius
        self._ring_box = camera.box_corners((out, out, scene.tube_radius))
        #: fixed views keep a render of the board, pegs and resting rings: (resting rings' poses, layer)
        self.fixed = view in ("camera", "overview")
        self._layer: tuple[tuple, camera.Layer] | None = None
        self._sample = 0

    def close(self) -> None:
        self.world.close()

    def __enter__(self) -> ClipRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def pose(self, t: float) -> None:
        """Put the arms (joints interpolated at ``t`` s) and the rings (as at the sample before) in place."""
        tt = self.time
        i = self._sample = int(np.clip(np.searchsorted(tt, t, side="right") - 1, 0, len(tt) - 1))
        k = min(i + 1, len(tt) - 1)
        w = 0.0 if k == i else float(np.clip((t - tt[i]) / (tt[k] - tt[i]), 0.0, 1.0))
        for arm, robot in self.world.robots.items():
            a = self.trace.arms.get(arm)
            if a is None or a.joints is None:
                rb.set_joints(robot, np.zeros(6), None, clamp=True)
                continue
            q = (1 - w) * np.asarray(a.joints[i], float) + w * np.asarray(a.joints[k], float)
            jaw = None if a.jaw is None else float((1 - w) * a.jaw[i] + w * a.jaw[k])
            rb.set_joints(robot, q, jaw, clamp=True)
        for color, ring in self.world.rings.items():
            row = self.replayed.rings[color][i]
            if np.all(np.isfinite(row)):
                pb.resetBasePositionAndOrientation(ring.body, list(row[:3]), list(row[3:]), physicsClientId=self.world.client)

    def render(self, t: float) -> np.ndarray:
        """The view at time ``t`` (s): (h, w, 3) uint8 RGB."""
        self.pose(t)
        pivots = {a: rb.link_pose(r, r.jaw_pivot)[:3, 3] for a, r in self.world.robots.items()}
        K, T = view_camera(self.view, self.scene, pivots)
        arm_boxes = self.culler.update(K, T)
        if not self.fixed:
            rgba, _, _ = camera.render_buffers(self.world.client, K, T, segmentation=False)
            return camera.rgb_of(rgba)
        return self._render_layered(K, T, arm_boxes)

    def _render_layered(self, K: CameraIntrinsics, T: np.ndarray, arm_boxes: list[np.ndarray]) -> np.ndarray:
        """A fixed view as the twin's camera renders in layers (twin.world): the board, pegs and resting
        rings from a cached render, made again when a resting ring moved; the arms and the held or falling
        rings rendered in the windows they can cover and depth-tested against it (twin.camera.composite)."""
        from ringseg.core.rotations import matrix_from_quat

        c, i = self.world.client, self._sample
        status = {col: self.replayed.ring_status[col][i] for col in self.rings}
        moving = [col for col, st in status.items() if st.startswith("held") or st == "falling"]
        resting = [self.rings[col] for col in self.rings if col not in moving]
        key = tuple((col, tuple(np.round(self.replayed.rings[col][i], 6))) for col in self.rings if col not in moving)
        arms = [r.body for r in self.world.robots.values()]
        if self._layer is None or self._layer[0] != key:
            self.visibility.show(arms + [self.rings[col] for col in moving], False)
            try:
                self._layer = key, camera.render_layer(c, K, T)
            finally:
                self.visibility.show(arms + [self.rings[col] for col in moving], True)
                self.culler.hidden.clear()  # every link shown again: hide those outside the view anew
                self.culler.update(K, T)
        boxes = [b.reshape(-1, 8, 3) for b in arm_boxes]
        for col in moving:
            pos, q = pb.getBasePositionAndOrientation(self.rings[col], physicsClientId=c)
            boxes.append((self._ring_box @ matrix_from_quat(np.asarray(q)).T + pos)[None])
        windows = camera.merge_windows([w for w in (camera.pixel_window(K, T, b) for b in boxes) if w])
        parts = []
        if windows:
            fixed = [self.world.plate, *self.world.pegs.values(), *resting]
            self.visibility.show(fixed, False)
            try:
                for win in windows:
                    parts.append((win, *camera.render_buffers(c, K, T, window=win, segmentation=False)))
            finally:
                self.visibility.show(fixed, True)
        rgb, _, _ = camera.composite(self._layer[1], parts)
        return rgb


def _bgr(hex_colour: str) -> tuple[int, int, int]:
    h = hex_colour.lstrip("#")
    return int(h[4:6], 16), int(h[2:4], 16), int(h[0:2], 16)


def burn_labels(rgb: np.ndarray, t: float, labels: Sequence[tuple[str, str]], colors: Mapping[str, str]) -> np.ndarray:
    """A BGR copy of ``rgb`` with a banner on top: the time (s), then each (arm, action) on the action's
    colour (hex ``colors``; grey when absent), white text (cv2.putText)."""
    import cv2

    img = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    img[:BANNER_PX] = (40, 40, 40)
    font = cv2.FONT_HERSHEY_SIMPLEX
    base = BANNER_PX - 8
    x = 6
    text = f"t {t:7.2f} s"
    cv2.putText(img, text, (x, base), font, TEXT_SCALE, (255, 255, 255), 1, cv2.LINE_AA)
    x += cv2.getTextSize(text, font, TEXT_SCALE, 1)[0][0] + 12
    for arm, action in labels:
        text = f"{arm} {action}"
        w = cv2.getTextSize(text, font, TEXT_SCALE, 1)[0][0]
        cv2.rectangle(img, (x - 4, 3), (x + w + 4, BANNER_PX - 3), _bgr(colors.get(action, "#777777")), -1)
        cv2.putText(img, text, (x, base), font, TEXT_SCALE, (255, 255, 255), 1, cv2.LINE_AA)
        x += w + 16
    return img


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """Silence what C code prints on stderr meanwhile (OpenCV's FFmpeg backend warns that the VP8 tag is
    not the WebM muxer's, then writes VP8 all the same)."""
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


def video_fourcc(path: str | Path, where: str | None = None) -> str:
    """The OpenCV codec of a video file name (:data:`FOURCC` by its suffix); a name of another suffix
    raises :class:`ParameterError` naming ``where`` (default: the path)."""
    fourcc = FOURCC.get(Path(path).suffix.lower())
    if fourcc is None:
        raise ParameterError(where or str(path), f"expected a video file name ending in {' or '.join(FOURCC)}, "
                                                 f"got {str(path)!r}")
    return fourcc


def write_video(path: str | Path, frames: Iterable[np.ndarray], fps: float = FPS) -> int:
    """Write BGR ``frames`` (all of one size) to ``path`` (.mp4: mp4v, .webm: VP8) atomically: a temporary
    file beside it is renamed onto it only when every frame is written (nothing is left on an error or
    Ctrl-C). Returns the number of frames."""
    import cv2

    path = Path(path)
    fourcc = video_fourcc(path)
    n = 0
    with atomic_path(path) as tmp:
        writer = None
        try:
            for frame in frames:
                if writer is None:
                    h, w = frame.shape[:2]
                    with _quiet_stderr():
                        writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*fourcc), fps, (w, h))
                    if not writer.isOpened():
                        raise ParameterError(str(path), f"OpenCV cannot write {fourcc} video here")
                writer.write(frame)
                n += 1
        finally:
            if writer is not None:
                writer.release()
        if n == 0:
            raise ParameterError(str(path), "no frame to write")
    return n


def clip_frames(renderer: ClipRenderer, times: np.ndarray, labels_at, colors: Mapping[str, str]) -> Iterator[np.ndarray]:
    """BGR frames at ``times`` with ``labels_at(t)`` -> [(arm, action)] burnt in."""
    for t in times:
        yield burn_labels(renderer.render(float(t)), float(t), labels_at(float(t)), colors)
