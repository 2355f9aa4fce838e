"""Decoding one kinematic topic during the reading pass, block by block.

Blocks of raw messages go through the vectorised :mod:`ringseg.io.codec` fast path; a block that
breaks the topic's layout is deserialised message by message with ``rosbags`` instead. The numbers
go straight into arrays allocated once at the topic's message count (from the recording's index;
grown by half when a recording holds more), so memory stays at the decoded numbers plus one block
of raw bytes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ringseg.core.errors import TopicError
from ringseg.io.codec import JOINT_STATE, layout_for, pose_values, stamp_ns

BLOCK = 4096


def checked_deserializer(topic: str, msgtype: str, deserialize: Callable[[bytes], Any]) -> Callable[[bytes], Any]:
    """``deserialize`` whose failure on damaged bytes (a wrong length, a bad string, a short buffer:
    rosbags raises several kinds) is a :class:`TopicError` naming the topic and the message's index."""
    count = [0]

    def run(raw: bytes) -> Any:
        count[0] += 1
        try:
            return deserialize(raw)
        except Exception as exc:  # any failure to decode these bytes is damage to the recording
            raise TopicError(topic, f"a message (the {count[0]}th decoded one by one) does not decode as {msgtype} "
                                    f"(the recording is damaged: "
                                    f"{type(exc).__name__}: {str(exc)[:120]})") from None

    return run


class TopicDecoder:
    """Collects one JointState or PoseStamped/TransformStamped topic: stamps (ns) and values.

    After :meth:`finish`: ``stamps`` (n,) int64 header stamps in ns, ``values`` (n, k) float64
    (JointState positions, or x y z qx qy qz qw), ``names`` the JointState names of the first message.
    ``expected`` is the number of messages the recording's index announces (the arrays' first size).
    """

    def __init__(self, topic: str, msgtype: str, typestore: Any, deserialize: Callable[[bytes], Any], ros1: bool,
                 expected: int = 0):
        self.topic, self.msgtype = topic, msgtype
        self._typestore, self._ros1 = typestore, ros1
        self._deserialize = checked_deserializer(topic, msgtype, deserialize)
        self._buf = bytearray()
        self._lens: list[int] = []
        self._layout = None
        self._first: Any = None
        self.names: tuple[str, ...] = ()
        self.width = 7
        self.fast_messages = 0
        self.count = 0
        self._expected = max(int(expected), 0)
        self.stamps = np.zeros(0, np.int64)
        self.values = np.zeros((0, 7))

    def add(self, raw: bytes) -> None:
        if self._first is None:
            self._start(raw)
        self._buf += raw
        self._lens.append(len(raw))
        if len(self._lens) >= BLOCK:
            self._flush()

    def add_block(self, block: np.ndarray) -> None:
        """Add (m, L) messages of one length at once (see :meth:`Ros1Bag.messages`)."""
        if self._first is None:
            self._start(block[0].tobytes())
        self._buf += block.tobytes()
        self._lens.extend([block.shape[1]] * len(block))
        if len(self._lens) >= BLOCK:
            self._flush()

    def _start(self, raw: bytes) -> None:
        msg = self._first = self._deserialize(raw)
        if self.msgtype == JOINT_STATE:
            self.names = tuple(msg.name)
            self.width = len(msg.position)
            if self.width == 0:
                raise TopicError(self.topic, "JointState messages carry no joint positions")
            if self.names and len(self.names) != self.width:
                raise TopicError(self.topic, f"{len(self.names)} joint names but {self.width} positions")
        self._layout = layout_for(self._typestore, msg, self.msgtype, self._ros1)
        self.stamps = np.empty(self._expected, np.int64)
        self.values = np.empty((self._expected, self.width))

    def _room(self, m: int) -> tuple[np.ndarray, np.ndarray]:
        """Views of the arrays' next ``m`` rows (the arrays grown by half when full)."""
        a, b = self.count, self.count + m
        if b > len(self.stamps):
            cap = max(b, len(self.stamps) + len(self.stamps) // 2 + BLOCK)
            for name in ("stamps", "values"):
                old = getattr(self, name)
                new = np.empty((cap,) + old.shape[1:], old.dtype)
                new[:a] = old[:a]
                setattr(self, name, new)
        self.count = b
        return self.stamps[a:b], self.values[a:b]

    def _flush(self) -> None:
        m = len(self._lens)
        if not m:
            return
        lay = self._layout
        decoded = None
        if lay is not None and len(self._buf) == m * lay.size and min(self._lens) == lay.size:
            decoded = lay.decode(np.frombuffer(self._buf, np.uint8).reshape(m, lay.size))
        if decoded is not None:
            stamps, values = self._room(m)
            stamps[:] = stamp_ns(decoded["sec"], decoded["nsec"])
            values[:] = decoded["position" if self.msgtype == JOINT_STATE else "pose"]
            self.fast_messages += m
        else:
            self._slow_block()
        self._buf = bytearray()
        self._lens = []

    def _slow_block(self) -> None:
        ends = np.cumsum(self._lens)
        stamps, values = self._room(len(self._lens))
        view = memoryview(self._buf)
        for j, (end, n) in enumerate(zip(ends, self._lens)):
            msg = self._deserialize(bytes(view[end - n:end]))
            stamps[j] = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
            if self.msgtype == JOINT_STATE:
                if tuple(msg.name) != self.names or len(msg.position) != self.width:
                    raise TopicError(self.topic, f"joint names or count change within the topic "
                                                 f"(first {list(self.names)}, later {list(msg.name)})")
                values[j] = msg.position
            else:
                values[j] = pose_values(msg, self.msgtype)

    def finish(self) -> TopicDecoder:
        """Decode the last block; the arrays cut to the messages read (a copy only when the index
        announced more than there were)."""
        self._flush()
        n = self.count
        if n < len(self.stamps):
            self.stamps, self.values = self.stamps[:n].copy(), self.values[:n].copy()
        if self._first is None:
            self.values = np.zeros((0, self.width))
        return self
