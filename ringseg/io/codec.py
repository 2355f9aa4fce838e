"""Vectorised (de)serialisation of the fixed-layout dVRK messages, with ``rosbags`` as the oracle.

A dVRK topic repeats one structure for every message: the same frame id, the same joint names, the
same array lengths; only the numbers change. For such a topic the byte offset of every number is the
same in every message, so a block of messages becomes one (m, L) uint8 array and each field a strided
view of it. The offsets are not hand-computed: a message with the topic's structure and sentinel
numbers is serialised by ``rosbags`` (ROS 1 or CDR) and the sentinels are located in the bytes. Any
message whose length or non-numeric bytes differ from the layout's is refused by :meth:`Layout.decode`
(the caller then falls back to ``rosbags`` deserialisation), so the fast path never guesses.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: Message types with a fast path, and their numeric payload fields (a path into the message).
#: ``"joint"`` payloads are the JointState arrays, ``"pose"`` payloads 7 floats (x y z qx qy qz qw).
POSE_PATHS: dict[str, tuple[tuple[str, ...], ...]] = {
    "geometry_msgs/msg/PoseStamped": tuple(("pose", a, b) for a, bs in (("position", "xyz"), ("orientation", "xyzw"))
                                           for b in bs),
    "geometry_msgs/msg/TransformStamped": tuple(("transform", a, b) for a, bs in (("translation", "xyz"),
                                                                                  ("rotation", "xyzw")) for b in bs),
}
JOINT_STATE = "sensor_msgs/msg/JointState"
JOINT_ARRAYS = ("position", "velocity", "effort")

_SEC, _NSEC, _SEQ = 0x5E9D8C7B, 0x3A9B8CFD, 0xA1B2C3D4


def _set(msg: Any, path: Sequence[str], value: Any) -> Any:
    """A copy of dataclass ``msg`` with the field at ``path`` replaced."""
    if len(path) == 1:
        return dataclasses.replace(msg, **{path[0]: value})
    return dataclasses.replace(msg, **{path[0]: _set(getattr(msg, path[0]), path[1:], value)})


def _get(msg: Any, path: Sequence[str]) -> Any:
    for p in path:
        msg = getattr(msg, p)
    return msg


@dataclass
class Layout:
    """Byte layout of one topic's messages (see the module docstring).

    Attributes:
        size: bytes per message.
        template: the sentinel message's bytes.
        fields: name -> (offset, dtype, count); names ``sec``, ``nsec``, ``seq`` (ROS 1), and
            ``position``/``velocity``/``effort`` (JointState) or ``pose`` (7 floats).
        mask: (size,) True on structural bytes (everything that must equal the template).
    """

    size: int
    template: np.ndarray
    fields: dict[str, tuple[int, str, int]]
    mask: np.ndarray

    def decode(self, block: np.ndarray) -> dict[str, np.ndarray] | None:
        """(m, size) uint8 messages -> field arrays (m, count), or None if any message breaks the layout."""
        if block.ndim != 2 or block.shape[1] != self.size:
            return None
        if not np.array_equal(block[:, self.mask], np.broadcast_to(self.template[self.mask],
                                                                    (len(block), int(self.mask.sum())))):
            return None
        out = {}
        for name, (off, dt, count) in self.fields.items():
            width = np.dtype(dt).itemsize * count
            out[name] = np.ascontiguousarray(block[:, off:off + width]).view(dt).reshape(len(block), count)
        return out

    def encode(self, values: dict[str, np.ndarray]) -> np.ndarray:
        """Field arrays (m, count) -> (m, size) uint8 messages (fields not given keep the template's bytes)."""
        m = len(next(iter(values.values())))
        buf = np.tile(self.template, (m, 1))
        for name, arr in values.items():
            off, dt, count = self.fields[name]
            a = np.ascontiguousarray(np.asarray(arr).astype(dt, copy=False).reshape(m, count))
            buf[:, off:off + a.itemsize * count] = a.view(np.uint8).reshape(m, -1)
        return buf


def layout_for(typestore: Any, msg: Any, msgtype: str, ros1: bool) -> Layout | None:
    """The layout of messages structured like ``msg`` (a deserialised message), or None without a fast path."""
    if msgtype != JOINT_STATE and msgtype not in POSE_PATHS:
        return None
    serialize = typestore.serialize_ros1 if ros1 else typestore.serialize_cdr
    rng = np.random.default_rng(20210512)
    Time = type(msg.header.stamp)
    sentinel = _set(msg, ("header", "stamp"), Time(sec=_SEC, nanosec=_NSEC))
    wanted: dict[str, tuple[bytes, str, int]] = {
        "sec": (np.array([_SEC], "<u4" if ros1 else "<i4").tobytes(), "<u4" if ros1 else "<i4", 1),
        "nsec": (np.array([_NSEC], "<u4").tobytes(), "<u4", 1)}
    if ros1 and hasattr(msg.header, "seq"):
        sentinel = _set(sentinel, ("header", "seq"), _SEQ)
        wanted["seq"] = (np.array([_SEQ], "<u4").tobytes(), "<u4", 1)
    if msgtype == JOINT_STATE:
        for name in JOINT_ARRAYS:
            count = len(getattr(msg, name))
            if count:
                vals = rng.uniform(1.0, 2.0, count)
                sentinel = _set(sentinel, (name,), vals)
                wanted[name] = (vals.astype("<f8").tobytes(), "<f8", count)
    else:
        vals = rng.uniform(1.0, 2.0, 7)  # located as one 56-byte run: contiguous and in order
        for path, v in zip(POSE_PATHS[msgtype], vals):
            sentinel = _set(sentinel, path, float(v))
        wanted["pose"] = (vals.astype("<f8").tobytes(), "<f8", 7)
    raw = bytes(serialize(sentinel, msgtype))
    mask = np.ones(len(raw), bool)
    fields = {}
    for name, (pattern, dt, count) in wanted.items():
        off = raw.find(pattern)
        if off < 0 or raw.find(pattern, off + 1) >= 0:
            return None  # the sentinel is not unique: no fast path for this structure
        fields[name] = (off, dt, count)
        mask[off:off + len(pattern)] = False
    return Layout(size=len(raw), template=np.frombuffer(raw, np.uint8).copy(), fields=fields, mask=mask)


def pose_values(msg: Any, msgtype: str) -> list[float]:
    """The 7 pose floats of one deserialised PoseStamped/TransformStamped (x y z qx qy qz qw)."""
    return [_get(msg, p) for p in POSE_PATHS[msgtype]]


def stamp_ns(sec: np.ndarray, nsec: np.ndarray) -> np.ndarray:
    """Header stamp fields -> int64 nanoseconds."""
    return sec.astype(np.int64).ravel() * 1_000_000_000 + nsec.astype(np.int64).ravel()
