"""Camera topics: the index built while reading, lazy decoding, and :func:`rgbd_frame_at`.

Decoded forms: colour -> (h, w, 3) uint8 RGB; depth -> (h, w) float32 metres (16UC1 is millimetres,
0 = unknown); camera_info -> :class:`~ringseg.core.model.CameraIntrinsics`; PointCloud2 -> (k, 6) float64
x, y, z (m), r, g, b (0..1), points with a non-finite coordinate dropped.
"""

from __future__ import annotations

import atexit
import struct
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ringseg.core.errors import NoFrameError, TopicError
from ringseg.core.model import CameraIntrinsics, CameraStream, RGBDFrame, Trace
from ringseg.io.pairing import clean_order, seconds

#: Colour image encodings understood: channels per pixel and the channels that give R, G, B.
COLOR_ENCODINGS: dict[str, tuple[int, tuple[int, int, int]]] = {
    "rgb8": (3, (0, 1, 2)), "bgr8": (3, (2, 1, 0)), "rgba8": (4, (0, 1, 2)), "bgra8": (4, (2, 1, 0)),
    "mono8": (1, (0, 0, 0))}
#: Depth image encodings understood: the pixel's numpy type and its scale to metres.
DEPTH_ENCODINGS: dict[str, tuple[str, float]] = {"16UC1": ("u2", 1e-3), "mono16": ("u2", 1e-3), "32FC1": ("f4", 1.0)}
KINDS = {"sensor_msgs/msg/CameraInfo": "camera_info", "sensor_msgs/msg/PointCloud2": "pointcloud",
         "sensor_msgs/msg/CompressedImage": "compressed"}


class CameraIndexer:
    """Collects one camera topic's header stamps and log times during the reading pass (no pixels kept)."""

    def __init__(self, topic: str, msgtype: str, deserialize: Callable[[bytes], Any], ros1: bool):
        self.topic, self.msgtype, self._deserialize = topic, msgtype, deserialize
        self._fmt = "<II" if ros1 else "<iI"  # ROS 1: seq then stamp; CDR: 4-byte header then stamp
        self.stamps: list[int] = []
        self.logs: list[int] = []
        self.locations: list[tuple[int, int, int]] = []
        self.encoding = ""

    def add(self, raw: bytes, logtime: int, location: tuple[int, int, int] | None = None) -> None:
        """One message: its bytes, log time (ns) and, for ROS 1, (chunk position, offset, length)."""
        if location is not None:
            self.locations.append(location)
        if not self.stamps:
            msg = self._deserialize(raw)
            self.encoding = str(getattr(msg, "encoding", getattr(msg, "format", "")))
        sec, nsec = struct.unpack_from(self._fmt, raw, 4)
        self.stamps.append(sec * 1_000_000_000 + nsec)
        self.logs.append(logtime)

    def kind(self) -> str:
        if self.msgtype in KINDS:
            return KINDS[self.msgtype]
        return "depth" if self.encoding in DEPTH_ENCODINGS else "color"

    def stream(self, path: str | Path, origin_ns: int, warnings: list[str]) -> CameraStream | None:
        """The :class:`CameraStream` (times in s since ``origin_ns``), or None for an empty topic."""
        if not self.stamps:
            warnings.append(f"{self.topic}: camera topic holds no messages, ignored")
            return None
        stamps, logs = np.array(self.stamps, np.int64), np.array(self.logs, np.int64)
        # rank among messages with the same log time, in the order rosbags yields them (time, then file order)
        by_log = np.argsort(logs, kind="stable")
        sorted_logs = logs[by_log]
        rank = np.empty(len(logs), np.int64)
        rank[by_log] = np.arange(len(logs)) - np.searchsorted(sorted_logs, sorted_logs, side="left")
        order, w = clean_order(self.topic, stamps) if len(stamps) > 1 else (np.arange(1), [])
        warnings.extend(w)
        if len(self.locations) == len(logs):
            loader: Any = _Ros1Loader(str(path), self.topic, self.msgtype,
                                      np.array(self.locations, np.int64)[order], self.kind())
        else:
            loader = _Loader(str(path), self.topic, logs[order], rank[order], self.kind())
        return CameraStream(topic=self.topic, msgtype=self.msgtype, kind=self.kind(),
                            times=seconds(stamps[order], origin_ns), encoding=self.encoding, loader=loader)


_OPEN: OrderedDict[tuple, tuple[Callable[[], None], Any]] = OrderedDict()


@atexit.register
def _close_all() -> None:
    """Close the readers kept for lazy frames while the interpreter can still run their cleanup."""
    while _OPEN:
        _OPEN.popitem()[1][0]()


def _opened(path: str, kind: str) -> Any:
    """An open reader of ``path`` kept for later frames (at most 4): ``kind`` "ros1" (our scanner) or
    "rosbags" (AnyReader). A file replaced since it was opened is opened afresh."""
    from ringseg.io.bags import open_bag  # local: bags imports nothing from here, keep it that way
    from ringseg.io.ros1scan import Ros1Bag

    try:
        st = Path(path).stat()
    except FileNotFoundError:
        raise TopicError(path, "the recording is gone: camera frames are read from it when asked for") from None
    key = (kind, path, st.st_ino, st.st_mtime_ns, st.st_size)
    if key not in _OPEN:
        if kind == "ros1":
            bag = Ros1Bag(path)
            _OPEN[key] = (bag.close, bag)
        else:
            cm = open_bag(path)
            _OPEN[key] = (lambda: cm.__exit__(None, None, None), cm.__enter__())
        while len(_OPEN) > 4:
            _OPEN.popitem(last=False)[1][0]()
    _OPEN.move_to_end(key)
    return _OPEN[key][1]


class _Loader:
    """``loader(i)`` of a :class:`CameraStream` through rosbags: message i by log time and rank."""

    def __init__(self, path: str, topic: str, logs: np.ndarray, rank: np.ndarray, kind: str):
        self.path, self.topic, self.logs, self.rank, self.kind = path, topic, logs, rank, kind

    def __call__(self, i: int) -> Any:
        if not 0 <= i < len(self.logs):
            raise TopicError(self.topic, f"frame index {i} outside 0..{len(self.logs) - 1}")
        reader = _opened(self.path, "rosbags")
        conns = [c for c in reader.connections if c.topic == self.topic]
        log = int(self.logs[i])
        msgs = list(reader.messages(connections=conns, start=log, stop=log + 1))
        conn, _, raw = msgs[int(self.rank[i])]
        return decode(reader.deserialize(raw, conn.msgtype), self.topic, self.kind)


class _Ros1Loader:
    """``loader(i)`` for a ROS 1 bag: message i read straight from its chunk (position found while indexing)."""

    def __init__(self, path: str, topic: str, msgtype: str, locations: np.ndarray, kind: str):
        self.path, self.topic, self.msgtype, self.locations, self.kind = path, topic, msgtype, locations, kind

    def __call__(self, i: int) -> Any:
        if not 0 <= i < len(self.locations):
            raise TopicError(self.topic, f"frame index {i} outside 0..{len(self.locations) - 1}")
        bag = _opened(self.path, "ros1")
        raw = bag.fetch(*(int(v) for v in self.locations[i]))
        return decode(bag.deserialize(raw, self.msgtype), self.topic, self.kind)


def decode(msg: Any, topic: str, kind: str) -> Any:
    """Decode one deserialised camera message of the given kind (see the module docstring)."""
    if kind == "camera_info":
        return decode_camera_info(msg, topic)
    if kind == "pointcloud":
        return decode_cloud(msg, topic)
    if kind == "compressed":
        return decode_compressed(msg, topic)
    return decode_image(msg, topic)


def decode_image(msg: Any, topic: str) -> np.ndarray:
    """sensor_msgs/Image -> (h, w, 3) uint8 RGB or (h, w) float32 metres."""
    enc, h, w, step = msg.encoding, int(msg.height), int(msg.width), int(msg.step)
    data = np.asarray(msg.data, dtype=np.uint8)
    if enc in COLOR_ENCODINGS:
        ch, pick = COLOR_ENCODINGS[enc]
        itemsize, dt = ch, None
    elif enc in DEPTH_ENCODINGS:
        dt, scale = DEPTH_ENCODINGS[enc]
        itemsize = np.dtype(dt).itemsize
    else:
        raise TopicError(topic, f"unknown image encoding {enc!r}; expected one of "
                                f"{', '.join([*COLOR_ENCODINGS, *DEPTH_ENCODINGS])}")
    if h <= 0 or w <= 0 or step < w * itemsize or len(data) < h * step:
        raise TopicError(topic, f"image of {w}x{h} ({enc}) with step {step} needs {h * step} bytes, has {len(data)}")
    rows = data[:h * step].reshape(h, step)[:, :w * itemsize]
    if dt is None:
        return np.ascontiguousarray(rows.reshape(h, w, ch)[:, :, list(pick)])
    order = ">" if msg.is_bigendian else "<"
    depth = np.ascontiguousarray(rows).view(order + dt).reshape(h, w).astype(np.float32)
    return depth * np.float32(scale) if scale != 1.0 else depth


def decode_compressed(msg: Any, topic: str) -> np.ndarray:
    """sensor_msgs/CompressedImage (jpeg/png) -> (h, w, 3) uint8 RGB, or float32 metres for 16-bit depth."""
    import cv2

    img = cv2.imdecode(np.asarray(msg.data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise TopicError(topic, f"cannot decode compressed image (format {msg.format!r}); expected jpeg or png")
    if img.dtype == np.uint16 and img.ndim == 2:
        return img.astype(np.float32) * np.float32(1e-3)
    if img.ndim == 2:
        return np.repeat(img[:, :, None], 3, axis=2)
    return np.ascontiguousarray(img[:, :, 2::-1] if img.shape[2] >= 3 else img)


def decode_camera_info(msg: Any, topic: str) -> CameraIntrinsics:
    """sensor_msgs/CameraInfo -> :class:`CameraIntrinsics` (from K)."""
    K = np.asarray(getattr(msg, "k", getattr(msg, "K", None)), dtype=float).ravel()
    if K.size != 9 or not np.isfinite(K).all() or K[0] <= 0 or K[4] <= 0:
        raise TopicError(topic, f"camera_info K must hold positive focal lengths, got {K.tolist()}")
    if int(msg.width) <= 0 or int(msg.height) <= 0:
        raise TopicError(topic, f"camera_info size {msg.width}x{msg.height} is not a valid image size")
    return CameraIntrinsics(width=int(msg.width), height=int(msg.height), fx=float(K[0]), fy=float(K[4]),
                            cx=float(K[2]), cy=float(K[5]))


def decode_cloud(msg: Any, topic: str) -> np.ndarray:
    """sensor_msgs/PointCloud2 with float32 x, y, z and packed rgb -> (k, 6) x y z r g b."""
    fields = {f.name: f for f in msg.fields}
    if not {"x", "y", "z"} <= set(fields):
        raise TopicError(topic, f"PointCloud2 needs fields x, y, z, has {', '.join(fields) or 'none'}")
    n, step = int(msg.width) * int(msg.height), int(msg.point_step)
    data = np.asarray(msg.data, dtype=np.uint8)
    if len(data) < n * step:
        raise TopicError(topic, f"PointCloud2 of {n} points of {step} bytes has only {len(data)} bytes")
    rows = data[:n * step].reshape(n, step)
    order = ">" if msg.is_bigendian else "<"

    def col(name: str, dt: str) -> np.ndarray:
        off = int(fields[name].offset)
        return np.ascontiguousarray(rows[:, off:off + 4]).view(order + dt).ravel()

    out = np.zeros((n, 6))
    for j, name in enumerate("xyz"):
        out[:, j] = col(name, "f4")
    rgb_name = "rgb" if "rgb" in fields else "rgba" if "rgba" in fields else None
    if rgb_name:
        packed = col(rgb_name, "u4")
        out[:, 3] = ((packed >> 16) & 255) / 255.0
        out[:, 4] = ((packed >> 8) & 255) / 255.0
        out[:, 5] = (packed & 255) / 255.0
    return out[np.isfinite(out[:, :3]).all(axis=1)]


def _pick(trace: Trace, kinds: tuple[str, ...], prefer: str, what: str, near: str = "") -> CameraStream:
    streams = [s for s in trace.cameras if s.kind in kinds]
    if kinds == ("color", "compressed"):
        streams = [s for s in streams if s.kind == "color" or "depth" not in s.topic.lower()]
    if not streams:
        have = ", ".join(f"{s.topic} ({s.kind})" for s in trace.cameras) or "none"
        raise TopicError(trace.source.path, f"no {what} topic in the recording (camera streams: {have})")
    ns = near.rsplit("/", 1)[0] if near else ""
    return sorted(streams, key=lambda s: (not (ns and s.topic.startswith(ns + "/")), prefer not in s.topic,
                                          s.topic))[0]


def rgbd_frame_at(trace: Trace, t: float, max_offset_s: float = 0.1) -> RGBDFrame:
    """The colour frame nearest to ``t`` (s) with the aligned depth and camera info nearest to it.

    ``board_from_camera`` is None. Raises :class:`NoFrameError` (a :class:`TopicError`) naming the
    topic when no frame lies within ``max_offset_s`` of ``t`` (or of the colour frame, for depth and
    camera info), :class:`TopicError` when a stream is missing, an encoding is unknown, or the image
    sizes disagree.
    """
    color = _pick(trace, ("color", "compressed"), "color", "colour image")
    depth = _pick(trace, ("depth",), "aligned_depth_to_color", "depth image")
    info = _pick(trace, ("camera_info",), "color", "camera_info", near=color.topic)
    ic = color.nearest(t)
    tc = float(color.times[ic])
    if abs(tc - t) > max_offset_s:
        raise NoFrameError(color.topic, f"no frame within {max_offset_s} s of t = {t:.3f} s (frames from "
                                      f"{color.times[0]:.3f} to {color.times[-1]:.3f} s)")
    picked = {}
    for s in (depth, info):
        i = s.nearest(tc)
        if abs(float(s.times[i]) - tc) > max_offset_s:
            raise NoFrameError(s.topic, f"no message within {max_offset_s} s of the colour frame at {tc:.3f} s "
                                      f"on {color.topic} (nearest {float(s.times[i]):.3f} s)")
        picked[s.topic] = i
    rgb = color.frame(ic)
    if rgb.dtype != np.uint8 or rgb.ndim != 3:
        raise TopicError(color.topic, f"expected a colour image, got an array of {rgb.dtype} {rgb.shape}")
    depth_m = depth.frame(picked[depth.topic])
    if depth_m.ndim != 2 or depth_m.dtype != np.float32:
        raise TopicError(depth.topic, f"expected a depth image (16UC1 or 32FC1), got {depth.encoding or depth.kind}")
    K = info.frame(picked[info.topic])
    h, w = rgb.shape[:2]
    if depth_m.shape != (h, w):
        raise TopicError(depth.topic, f"depth image is {depth_m.shape[1]}x{depth_m.shape[0]} but the colour image "
                                      f"on {color.topic} is {w}x{h}: expected depth aligned to colour")
    if (K.width, K.height) != (w, h):
        raise TopicError(info.topic, f"camera_info is for {K.width}x{K.height} images but {color.topic} is {w}x{h}")
    return RGBDFrame(time=tc, rgb=rgb, depth_m=depth_m, intrinsics=K, board_from_camera=None)
