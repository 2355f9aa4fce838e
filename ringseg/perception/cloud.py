"""RGB-D frame -> coloured points in the board frame; frame checks; decoding of raw images.

Back-projection (OpenCV/ROS convention, pixel (u, v) centred at u, v): X = (u - cx) z / fx,
Y = (v - cy) z / fy, Z = z, then ``board_from_camera``. Depth 0, NaN or inf is unknown.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from typing import Any

import numpy as np

from ringseg.core.errors import InputFileError, ParameterError, TopicError
from ringseg.core.model import CameraIntrinsics, RGBDFrame
from ringseg.io.cameras import COLOR_ENCODINGS, DEPTH_ENCODINGS


def check_frame(frame: RGBDFrame, where: str = "frame") -> None:
    """Raise :class:`InputFileError` naming ``where`` when the frame cannot be perceived (images,
    intrinsics and the camera pose are all needed)."""
    check_images(frame, where)
    if frame.board_from_camera is None:
        raise InputFileError(where, "no camera pose (board_from_camera): the camera-board calibration is needed")
    _check_pose(frame.board_from_camera, where)


def _check_pose(board_from_camera: np.ndarray, where: str) -> None:
    T = np.asarray(board_from_camera, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InputFileError(where, f"board_from_camera must be a finite (4, 4) transform, got {T.shape}")


def check_images(frame: RGBDFrame, where: str = "frame") -> None:
    """Raise :class:`InputFileError` naming ``where`` unless the frame's colour is (h, w, 3) uint8,
    its depth (h, w) and its intrinsics of that size with positive focal lengths."""
    if frame.intrinsics is None:
        raise InputFileError(where, "no camera info (intrinsics): cannot back-project depth")
    rgb, depth = np.asarray(frame.rgb), np.asarray(frame.depth_m)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise InputFileError(where, f"expected an (h, w, 3) uint8 RGB image, got {rgb.shape} {rgb.dtype}")
    if depth.shape != rgb.shape[:2]:
        raise InputFileError(where, f"depth {depth.shape[1]}x{depth.shape[0]} and colour "
                             f"{rgb.shape[1]}x{rgb.shape[0]} differ in size (expected aligned depth)")
    K = frame.intrinsics
    if (K.width, K.height) != (rgb.shape[1], rgb.shape[0]):
        raise InputFileError(where, f"camera info is {K.width}x{K.height} but the images are "
                             f"{rgb.shape[1]}x{rgb.shape[0]}")
    if not (K.fx > 0 and K.fy > 0):
        raise InputFileError(where, f"camera info has focal lengths fx={K.fx}, fy={K.fy}; expected > 0")


def backproject(frame: RGBDFrame, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Board-frame points (n, 3) of pixels (rows, cols) with known depth, and the boolean keep mask."""
    z = frame.depth_m[rows, cols].astype(np.float64)
    keep = np.isfinite(z) & (z > 0)
    z, r, c = z[keep], rows[keep], cols[keep]
    K = frame.intrinsics
    pc = np.stack([(c - K.cx) * z / K.fx, (r - K.cy) * z / K.fy, z], axis=1)
    T = np.asarray(frame.board_from_camera, dtype=float)
    return pc @ T[:3, :3].T + T[:3, 3], keep


@functools.lru_cache(maxsize=8)
def _rays(K: CameraIntrinsics) -> np.ndarray:
    """(3, h*w) camera-frame rays with Z = 1 for every pixel, one row per coordinate (read only)."""
    u, v = np.meshgrid(np.arange(K.width, dtype=np.float64), np.arange(K.height, dtype=np.float64))
    rays = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)]).reshape(3, -1)
    rays.setflags(write=False)
    return rays


@functools.lru_cache(maxsize=8)
def _board_rays(K: CameraIntrinsics, pose: bytes) -> np.ndarray:
    """(3, h*w) the rays of :func:`_rays` rotated into the board frame by a camera pose (4x4 float64
    as bytes; read only)."""
    R = np.frombuffer(pose, dtype=np.float64).reshape(4, 4)[:3, :3]
    rays = _rays(K)
    # element-wise, not ``R @ rays``: a large matmul wakes OpenBLAS's threads, which then spin on
    out = np.stack([R[i, 0] * rays[0] + R[i, 1] * rays[1] + R[i, 2] * rays[2] for i in range(3)])
    out.setflags(write=False)
    return out


_UNIT_COLOUR = np.arange(256) / 255.0  # uint8 -> [0, 1] by table look-up


def frame_to_cloud(frame: RGBDFrame, stride: int = 1, where: str = "frame") -> np.ndarray:
    """(k, 6) float64: x, y, z (m) in the board frame (the camera frame when ``board_from_camera``
    is None) and r, g, b in [0, 1], one row per pixel with a known depth (finite, > 0), of every
    ``stride``-th row and column, in image order.

    Raises :class:`InputFileError` naming ``where`` when the images or intrinsics are unusable
    (:func:`check_images`), the pose is not a finite (4, 4) transform, or no pixel has a depth.
    The valid pixels' flat indices pick from cached per-pixel rays (already rotated into the board
    frame), one contiguous coordinate at a time: no per-pixel Python.
    """
    if isinstance(stride, bool) or not isinstance(stride, (int, np.integer)) or stride < 1:
        raise ParameterError("stride", f"expected an integer >= 1, got {stride!r}")
    check_images(frame, where)
    K = frame.intrinsics
    z = np.asarray(frame.depth_m)
    valid = np.isfinite(z) & (z > 0)
    if stride != 1:
        keep = np.zeros(z.shape, bool)
        keep[::stride, ::stride] = True
        valid &= keep
    idx = np.flatnonzero(valid)
    if len(idx) == 0:
        raise InputFileError(where, "the depth image has no valid value (all zero or NaN)")
    zk = z.reshape(-1)[idx].astype(np.float64)
    if frame.board_from_camera is None:
        rays, origin = _rays(K), np.zeros(3)
    else:
        _check_pose(frame.board_from_camera, where)
        T = np.ascontiguousarray(frame.board_from_camera, dtype=np.float64)
        rays, origin = _board_rays(K, T.tobytes()), T[:3, 3]
    cols = np.empty((6, len(idx)))
    for c in range(3):
        np.take(rays[c], idx, out=cols[c])
        cols[c] *= zk
        cols[c] += origin[c]
    rgb = np.asarray(frame.rgb).reshape(-1, 3)
    for c in range(3):
        np.take(_UNIT_COLOUR, rgb[idx, c], out=cols[3 + c])
    return cols.T.copy()


def check_cloud(cloud: np.ndarray, where: str = "cloud") -> np.ndarray:
    """A (k, 6) xyzrgb cloud with the rows of non-finite xyz dropped and colours in 0..255 (a cloud
    whose colours are all within [0, 1] is scaled by 255); :class:`TopicError` if no row is left."""
    a = np.asarray(cloud, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 6:
        raise TopicError(where, f"expected an (n, 6) x y z r g b cloud, got shape {a.shape}")
    a = a[np.all(np.isfinite(a[:, :3]), axis=1)]
    if len(a) == 0:
        raise TopicError(where, "the point cloud is empty or all NaN")
    if np.nanmax(a[:, 3:6]) <= 1.0:
        a = a.copy()
        a[:, 3:6] *= 255.0
    return a


def decode_color(data: np.ndarray, encoding: str, where: str) -> np.ndarray:
    """An (h, w[, c]) uint8 image in ``encoding`` -> (h, w, 3) RGB uint8."""
    if encoding not in COLOR_ENCODINGS:
        raise TopicError(where, f"unknown image encoding {encoding!r} (expected one of "
                         f"{', '.join(COLOR_ENCODINGS)})")
    img = np.asarray(data)
    channels, order = COLOR_ENCODINGS[encoding]
    if channels == 1:
        if img.ndim != 2:
            raise TopicError(where, f"{encoding} image must be (h, w), got {img.shape}")
        return np.repeat(img[:, :, None], 3, axis=2).astype(np.uint8)
    if img.ndim != 3 or img.shape[2] < 3:
        raise TopicError(where, f"{encoding} image must be (h, w, {channels}), got {img.shape}")
    return np.ascontiguousarray(img[:, :, list(order)], dtype=np.uint8)


def decode_depth(data: np.ndarray, encoding: str, where: str) -> np.ndarray:
    """An (h, w) depth image in ``encoding`` -> float32 metres (0 where unknown)."""
    if encoding not in DEPTH_ENCODINGS:
        raise TopicError(where, f"unknown depth encoding {encoding!r} (expected one of "
                         f"{', '.join(DEPTH_ENCODINGS)})")
    d = np.asarray(data)
    if d.ndim != 2:
        raise TopicError(where, f"depth image must be (h, w), got {d.shape}")
    return d.astype(np.float32) * np.float32(DEPTH_ENCODINGS[encoding][1])


def intrinsics_from_camera_info(info: Mapping[str, Any] | None, where: str) -> CameraIntrinsics:
    """CameraIntrinsics from a CameraInfo-like mapping (``K``/``k`` row-major 3x3, ``width``, ``height``)."""
    if not info:
        raise TopicError(where, "no camera info: the intrinsics (CameraInfo K, width, height) are needed")
    K = info.get("K", info.get("k"))
    try:
        K = np.asarray(K, dtype=float).reshape(3, 3)
        w, h = int(info["width"]), int(info["height"])
    except (KeyError, TypeError, ValueError) as exc:
        raise TopicError(where, f"camera info needs K (9 numbers), width and height ({exc})") from None
    if K[0, 0] <= 0 or K[1, 1] <= 0:
        raise TopicError(where, f"camera info K has fx={K[0, 0]}, fy={K[1, 1]}; expected > 0")
    return CameraIntrinsics(w, h, K[0, 0], K[1, 1], K[0, 2], K[1, 2])


def frame_from_images(color: np.ndarray, color_encoding: str, depth: np.ndarray, depth_encoding: str,
                      camera_info: Mapping[str, Any] | None, board_from_camera: np.ndarray | None,
                      time: float = 0.0, where: str = "frame") -> RGBDFrame:
    """Build and check an :class:`RGBDFrame` from raw recorded images (e.g. RealSense topics)."""
    rgb = decode_color(color, color_encoding, f"{where}: colour")
    d = decode_depth(depth, depth_encoding, f"{where}: depth")
    K = intrinsics_from_camera_info(camera_info, f"{where}: camera_info")
    frame = RGBDFrame(time=time, rgb=rgb, depth_m=d, intrinsics=K, board_from_camera=board_from_camera)
    check_frame(frame, where)
    return frame
