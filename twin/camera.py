"""The twin's RGB-D camera: rendering (PyBullet ER_TINY_RENDERER, CPU), depth noise, point clouds, files.

Pixel convention (OpenCV): pixel (u, v) has its centre at u, v; a camera-frame point (X, Y, Z) projects
to u = fx X / Z + cx, v = fy Y / Z + cy. The OpenGL projection is built from the intrinsics so that this
holds exactly (principal point off-centre allowed), hence back-projection is X = (u - cx) Z / fx.
Depth is metric along the optical axis; pixels that see nothing have depth 0.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as pb

from ringseg.core.atomic import atomic_path, write_bytes
from ringseg.core.errors import ParameterError
from ringseg.core.model import CameraIntrinsics

NEAR_M, FAR_M = 0.02, 3.0
_GL_FROM_CV = np.diag([1.0, -1.0, -1.0, 1.0])
#: A pixel window (u0, v0, u1, v1) of an image, end exclusive.
Window = tuple[int, int, int, int]


_SCRATCH = threading.local()


def _scratch(shape: tuple[int, ...], k: int = 2) -> tuple[np.ndarray, ...]:
    """``k`` float64 work arrays of ``shape``, views into one buffer kept per thread (grown, never
    shrunk): fresh image-sized arrays cost more in page faults than the arithmetic done in them."""
    n = int(np.prod(shape))
    buf = getattr(_SCRATCH, "buf", None)
    if buf is None or buf.size < k * n:
        buf = _SCRATCH.buf = np.empty(k * n)
    return tuple(buf[i * n:(i + 1) * n].reshape(shape) for i in range(k))


@dataclass(frozen=True)
class DepthNoise:
    """A D435-like depth noise model, applied to metric depth (seeded by the caller's generator).

    sigma(z) = ``sigma_at_1m`` * z^2 (m): stereo depth error grows with the square of the distance
    (about 2 % at 2 m on a D435, i.e. ``sigma_at_1m`` = 0.01 m); ``dropout`` is the fraction of valid
    pixels lost (set to 0, no depth); ``quantum_m`` rounds depth like the 16-bit millimetre stream.
    """

    sigma_at_1m: float = 0.01
    dropout: float = 0.01
    quantum_m: float = 0.001

    def __post_init__(self) -> None:
        if self.sigma_at_1m < 0 or not 0 <= self.dropout < 1 or self.quantum_m < 0:
            raise ParameterError("DepthNoise", f"expected sigma_at_1m >= 0, 0 <= dropout < 1, quantum_m >= 0; got {self}")

    def apply(self, depth_m: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A noisy copy of ``depth_m`` (h, w) float32; invalid pixels (0) stay 0."""
        valid = depth_m > 0
        z, e = _scratch(np.shape(depth_m))
        np.copyto(z, depth_m)
        rng.standard_normal(out=e)  # in place below: the same operations in the same order
        e *= self.sigma_at_1m
        e *= z
        e *= z
        z += e
        if self.quantum_m > 0:
            z /= self.quantum_m
            np.round(z, out=z)
            z *= self.quantum_m
        keep = rng.random(out=e) >= self.dropout
        keep &= valid
        keep &= z > 0
        out = z.astype(np.float32)
        out[~keep] = 0.0
        return out


@dataclass(frozen=True)
class Segmentation:
    """Per-pixel object ids of a rendered frame: ``ids`` (h, w) int32 PyBullet body ids (-1: nothing),
    ``names`` body id -> object name (``ring:red``, ``peg:grey0``, ``base``, ``table``, ``PSM1``)."""

    ids: np.ndarray
    names: Mapping[int, str]

    def mask(self, name: str) -> np.ndarray:
        """(h, w) bool: the pixels of object ``name``."""
        hits = [i for i, n in self.names.items() if n == name]
        return np.isin(self.ids, hits) if hits else np.zeros(self.ids.shape, bool)

    def visible(self) -> dict[str, int]:
        """Object name -> number of its pixels in the frame (objects with at least one pixel)."""
        ids, counts = np.unique(self.ids[self.ids >= 0], return_counts=True)
        return {self.names.get(int(i), f"body{int(i)}"): int(c) for i, c in zip(ids, counts)}


def projection_matrix(K: CameraIntrinsics, near: float = NEAR_M, far: float = FAR_M,
                      window: Window | None = None) -> np.ndarray:
    """(4, 4) OpenGL projection reproducing the OpenCV pinhole ``K`` exactly (see module docstring).

    ``window`` = (u0, v0, u1, v1) pixels (end exclusive): the projection of that sub-image alone, whose
    pixel (u - u0, v - v0) samples exactly what pixel (u, v) of the whole image samples."""
    u0, v0, u1, v1 = window if window is not None else (0, 0, K.width, K.height)
    w, h = u1 - u0, v1 - v0
    # An ideal rasteriser sampling pixel centres needs cx + 0.5, cy + 0.5 here; PyBullet's TinyRenderer
    # samples pixel (u, v) half a pixel left and half a pixel down of that, which these offsets undo
    # (measured: back-projected peg surfaces then agree to 0.01 mm; tests/test_twin_camera.py).
    cx_gl, cy_gl = K.cx - u0 - 0.5 + 0.5, K.cy - v0 + 0.5 + 0.5
    P = np.zeros((4, 4))
    P[0, 0] = 2 * K.fx / w
    P[0, 2] = 1 - 2 * cx_gl / w
    P[1, 1] = 2 * K.fy / h
    P[1, 2] = 2 * cy_gl / h - 1
    P[2, 2] = -(far + near) / (far - near)
    P[2, 3] = -2 * far * near / (far - near)
    P[3, 2] = -1.0
    return P


def view_matrix(board_from_camera: np.ndarray) -> np.ndarray:
    """(4, 4) OpenGL view matrix of an OpenCV-convention camera pose in the board frame."""
    return np.linalg.inv(np.asarray(board_from_camera, float) @ _GL_FROM_CV)


def depth_from_buffer(d: np.ndarray, near: float = NEAR_M, far: float = FAR_M) -> np.ndarray:
    """OpenGL depth buffer values in [0, 1] -> metric depth along the optical axis (m); 1 -> 0 (nothing)."""
    d = np.asarray(d)
    (z,) = _scratch(d.shape, 1)  # in place: the float64 operations of the formula, in its order
    np.copyto(z, d)
    z *= far - near
    np.subtract(far, z, out=z)
    np.divide(far * near, z, out=z)
    out = z.astype(np.float32)
    np.copyto(out, 0.0, where=d >= 1.0)
    return out


def render_buffers(client: int, K: CameraIntrinsics, board_from_camera: np.ndarray, *,
                   window: Window | None = None, segmentation: bool = True,
                   renderer: int = pb.ER_TINY_RENDERER) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """One ``getCameraImage`` of ``client``'s world, of the whole image or of ``window`` (u0, v0, u1, v1):
    rgba (h, w, 4) uint8, the OpenGL depth buffer (h, w) float32 in [0, 1] and, with ``segmentation``,
    body ids (h, w) int32 (-1: nothing). No shadows; no segmentation pass when not asked
    (``ER_NO_SEGMENTATION_MASK``); PyBullet's numpy arrays are reshaped, not copied."""
    u0, v0, u1, v1 = window if window is not None else (0, 0, K.width, K.height)
    w, h = u1 - u0, v1 - v0
    view = view_matrix(board_from_camera)
    proj = projection_matrix(K, window=window)
    _, _, rgba, depth, seg = pb.getCameraImage(
        w, h, viewMatrix=view.T.reshape(-1).tolist(), projectionMatrix=proj.T.reshape(-1).tolist(),
        renderer=renderer, shadow=0, flags=0 if segmentation else pb.ER_NO_SEGMENTATION_MASK,
        physicsClientId=client)
    rgba = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)
    depth = np.asarray(depth, dtype=np.float32).reshape(h, w)
    ids = np.asarray(seg, dtype=np.int32).reshape(h, w) if segmentation else None
    return rgba, depth, ids


def rgb_of(rgba: np.ndarray) -> np.ndarray:
    """(h, w, 3) uint8: a new array of the colour channels of an (h, w, 4) uint8 RGBA image (by
    OpenCV, which drops the alpha channel many times faster than a strided numpy copy)."""
    if rgba.size == 0:
        return np.ascontiguousarray(rgba[:, :, :3])
    import cv2

    return cv2.cvtColor(np.ascontiguousarray(rgba), cv2.COLOR_RGBA2RGB)


def render_arrays(client: int, K: CameraIntrinsics, board_from_camera: np.ndarray,
                  renderer: int = pb.ER_TINY_RENDERER) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Render ``client``'s world: rgb (h, w, 3) uint8, depth (h, w) float32 m (0: nothing), ids (h, w) int32."""
    layer = render_layer(client, K, board_from_camera, renderer=renderer)
    return layer.rgb, layer.depth_m, layer.ids


@dataclass(frozen=True)
class Layer:
    """A whole rendered image: ``rgb`` (h, w, 3) uint8, ``buffer`` (h, w) float32 OpenGL depth (what
    other renders are depth-tested against), ``depth_m`` (h, w) float32 m (0: nothing), ``ids`` (h, w)
    int32 body ids (-1: nothing)."""

    rgb: np.ndarray
    buffer: np.ndarray
    depth_m: np.ndarray
    ids: np.ndarray


def render_layer(client: int, K: CameraIntrinsics, board_from_camera: np.ndarray,
                 renderer: int = pb.ER_TINY_RENDERER) -> Layer:
    """Render every visible body of ``client`` into a :class:`Layer` (with segmentation)."""
    rgba, buf, ids = render_buffers(client, K, board_from_camera, renderer=renderer)
    depth_m = depth_from_buffer(buf)
    depth_m[ids < 0] = 0.0
    return Layer(rgb=rgb_of(rgba), buffer=buf, depth_m=depth_m, ids=ids)


def composite(base: Layer, parts: list[tuple[Window, np.ndarray, np.ndarray, np.ndarray | None]], *,
              with_ids: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Depth-test renders of windows against ``base``: ``parts`` are (window, rgba, buffer, ids) from
    :func:`render_buffers` with the bodies of ``base`` hidden (ids may be None unless ``with_ids``).
    Returns new rgb, depth_m and (``with_ids``) ids arrays of the whole image. For opaque bodies without
    shadows this is the z-buffer's own rule, so the result is the render of all of them together
    (windows may overlap: each holds every body that is not in ``base``)."""
    rgb, depth_m = base.rgb.copy(), base.depth_m.copy()
    out_ids = base.ids.copy() if with_ids else None
    for (u0, v0, u1, v1), rgba, buffer, ids in parts:
        # strictly nearer than what is there (the background's buffer value is the clear value, < 1)
        drawn = buffer < base.buffer[v0:v1, u0:u1]
        np.copyto(rgb[v0:v1, u0:u1], rgb_of(rgba), where=drawn[:, :, None])
        np.copyto(depth_m[v0:v1, u0:u1], depth_from_buffer(buffer), where=drawn)
        if out_ids is not None:
            np.copyto(out_ids[v0:v1, u0:u1], ids, where=drawn)
    return rgb, depth_m, out_ids


def pixel_window(K: CameraIntrinsics, board_from_camera: np.ndarray, boxes: np.ndarray,
                 pad: int = 2) -> Window | None:
    """The pixel window (u0, v0, u1, v1), end exclusive, holding what ``boxes`` (m, 8, 3) corners in the
    board frame (m) can cover, plus ``pad`` pixels: each box's projection is clipped to the image, then
    their union is taken. None when no box reaches the image; the whole image when a corner is not in
    front of the near plane (TinyRenderer does not clip there)."""
    T = np.asarray(board_from_camera, float)
    cam = (np.asarray(boxes, float) - T[:3, 3]) @ T[:3, :3]
    if cam.size == 0:
        return None
    if np.any(cam[..., 2] <= NEAR_M):
        return 0, 0, K.width, K.height
    u = K.fx * cam[..., 0] / cam[..., 2] + K.cx
    v = K.fy * cam[..., 1] / cam[..., 2] + K.cy
    u0 = np.maximum(np.floor(u.min(axis=-1)) - pad, 0)
    u1 = np.minimum(np.ceil(u.max(axis=-1)) + pad + 1, K.width)
    v0 = np.maximum(np.floor(v.min(axis=-1)) - pad, 0)
    v1 = np.minimum(np.ceil(v.max(axis=-1)) + pad + 1, K.height)
    seen = (u0 < u1) & (v0 < v1)
    if not seen.any():
        return None
    return int(u0[seen].min()), int(v0[seen].min()), int(u1[seen].max()), int(v1[seen].max())


def merge_windows(windows: list[Window], slack_px: int = 20_000) -> list[Window]:
    """Fewer windows covering ``windows``: two are joined when their bounding window has at most
    ``slack_px`` pixels more than the two (a render's fixed cost is ~33 ns a pixel of its image)."""
    def area(w: Window) -> int:
        return (w[2] - w[0]) * (w[3] - w[1])

    out = list(windows)
    joined = True
    while joined and len(out) > 1:
        joined = False
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                a, b = out[i], out[j]
                both = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
                if area(both) <= area(a) + area(b) + slack_px:
                    out[i] = both
                    del out[j]
                    joined = True
                    break
            if joined:
                break
    return out


_CORNER_SIGNS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)


def box_corners(half_extents, position=(0.0, 0.0, 0.0), quaternion=(0.0, 0.0, 0.0, 1.0)) -> np.ndarray:
    """(8, 3) corners of a box of ``half_extents`` (3,) centred at ``position`` turned by ``quaternion``."""
    from ringseg.core.rotations import matrix_from_quat

    return (_CORNER_SIGNS * np.asarray(half_extents, float)) @ matrix_from_quat(np.asarray(quaternion)).T + position


def visual_corners(client: int, body: int) -> dict[int, np.ndarray] | None:
    """Link index (-1: base) -> (8 k, 3) corners of boxes holding its k primitive visual shapes, in the
    link frame (m); None when a visual is a mesh or of another kind (its extent is not known here)."""
    half_of = {pb.GEOM_BOX: lambda d: np.asarray(d[:3]) / 2, pb.GEOM_SPHERE: lambda d: np.full(3, d[0]),
               pb.GEOM_CYLINDER: lambda d: np.array([d[1], d[1], d[0] / 2]),
               pb.GEOM_CAPSULE: lambda d: np.array([d[1], d[1], d[0] / 2 + d[1]])}
    out: dict[int, list[np.ndarray]] = {}
    for vis in pb.getVisualShapeData(body, physicsClientId=client):
        link, geom, dims, pos, orn = vis[1], vis[2], vis[3], vis[5], vis[6]
        if geom not in half_of:
            return None
        out.setdefault(link, []).append(box_corners(half_of[geom](dims), pos, orn))
    return {link: np.concatenate(c) for link, c in out.items()}


def __getattr__(name: str):
    """``frame_to_cloud``: the library's (:func:`ringseg.perception.cloud.frame_to_cloud`), imported
    only when asked for (it brings the whole perception package)."""
    if name == "frame_to_cloud":
        from ringseg.perception.cloud import frame_to_cloud

        return frame_to_cloud
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def to_open3d(cloud: np.ndarray):
    """An ``open3d.geometry.PointCloud`` of a (k, 6) xyz + rgb cloud."""
    import open3d as o3d

    pc = o3d.geometry.PointCloud()
    pc.points = o3d.utility.Vector3dVector(np.ascontiguousarray(cloud[:, :3], dtype=np.float64))
    pc.colors = o3d.utility.Vector3dVector(np.ascontiguousarray(np.clip(cloud[:, 3:6], 0, 1), dtype=np.float64))
    return pc


def depth_to_mm16(depth_m: np.ndarray) -> np.ndarray:
    """Metric depth -> uint16 millimetres (the RealSense aligned-depth encoding; 0: no depth)."""
    mm = np.round(np.nan_to_num(np.asarray(depth_m, np.float64), nan=0.0) * 1000.0)
    return np.clip(mm, 0, 65535).astype(np.uint16)


def write_rgb_png(path: str | Path, rgb: np.ndarray) -> Path:
    """Write an (h, w, 3) uint8 RGB image as PNG (atomically)."""
    import cv2

    ok, buf = cv2.imencode(".png", np.ascontiguousarray(rgb[:, :, ::-1]))
    if not ok:
        raise ParameterError(str(path), "OpenCV could not encode the image as PNG")
    return write_bytes(path, buf.tobytes())


def write_depth_png(path: str | Path, depth_m: np.ndarray) -> Path:
    """Write metric depth as a 16-bit PNG in millimetres (atomically)."""
    import cv2

    ok, buf = cv2.imencode(".png", depth_to_mm16(depth_m))
    if not ok:
        raise ParameterError(str(path), "OpenCV could not encode the depth image as PNG")
    return write_bytes(path, buf.tobytes())


def write_ply(path: str | Path, cloud: np.ndarray) -> Path:
    """Write a (k, 6) xyz + rgb cloud as a binary PLY (atomically, through open3d)."""
    import open3d as o3d

    with atomic_path(path, suffix=".ply") as tmp:
        if not o3d.io.write_point_cloud(str(tmp), to_open3d(cloud), write_ascii=False):
            raise ParameterError(str(path), "open3d could not write the point cloud")
    return Path(path)
