"""Signature rows from the messages of a recording being written, paired as a finished recording is.

:class:`SampleStream` takes the messages a :class:`ringseg.online.tail.McapTail` reads, decodes
the arm topics (:func:`ringseg.io.topics.assign_roles` picks them, as for a finished recording;
the fixed-layout fast path of :mod:`ringseg.io.codec`, ``rosbags`` for the others) and releases
the (m, 16) signature rows whose pairing is settled. As :func:`ringseg.io.recording.read_recording`:
the time base is the first arm's joint topic's header stamps (its pose topic without one), in s
since its first stamp; every other topic is paired by nearest stamp, a sample with no message
within ``gap_threshold_s`` on some topic is dropped. A sample is settled once every topic has a
message stamped at or after it (the nearest one cannot change any more).

Bad messages are reported through ``warn`` (one line, with the stream time) and left out, the
stream going on: a message that does not decode, a stamp going backwards (the sample dropped), a
value that is not finite (the sample dropped). The first sample dropped for want of a partner is
reported once per topic.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_typestore

from ringseg.core.model import ARM_NAMES
from ringseg.io.codec import JOINT_STATE, layout_for, pose_values, stamp_ns
from ringseg.io.pairing import nearest
from ringseg.io.topics import assign_roles
from ringseg.online.tail import RawMessage


class _Topic:
    """One decoded topic: header stamps (ns) and values, the newest kept until paired."""

    def __init__(self, name: str, msgtype: str):
        self.name, self.msgtype = name, msgtype
        self.layout: Any = None
        self.names: tuple[str, ...] = ()
        self.width = 7
        self.started = False
        self.stamps = np.zeros(0, np.int64)
        self.values = np.zeros((0, 7))


class SampleStream:
    """Signature rows of a followed recording (see the module doc).

    Args:
        where: the recording's name in messages. warn: ``warn(line)`` for a bad message.
        gap_threshold_s: the pairing tolerance (s), as ``read_recording``'s.

    Attributes: ``roles`` (arm -> role -> topic, once the first arm message came), ``origin``
    (ns: the first stamp of the time base), ``arms`` (the two signature slots).
    """

    def __init__(self, where: str, warn: Callable[[str], None], gap_threshold_s: float = 0.1):
        self.where, self.warn = where, warn
        self.tol = round(gap_threshold_s * 1e9)
        self.typestore = get_typestore(Stores.ROS2_HUMBLE)
        self.roles: dict[str, dict[str, str]] | None = None
        self.topics: dict[str, _Topic] = {}
        self.base: str | None = None
        self.origin: int | None = None
        self.arms = ("PSM1", "PSM2")
        self._last_base: int | None = None
        self._unpaired: set[str] = set()

    def _t(self, stamp_ns_: int) -> float:
        return (stamp_ns_ - (self.origin or stamp_ns_)) / 1e9

    def add(self, messages: list[RawMessage], channels: dict[int, tuple[str, str]]) -> None:
        """Decode ``messages`` (the follower's, with its ``channels`` id -> (topic, msgtype))."""
        if self.roles is None:
            kinds = dict(channels.values())
            if not messages:
                return
            self.roles = assign_roles(self.where, kinds)
            names = [a for a in ARM_NAMES if a in self.roles] + sorted(a for a in self.roles if a not in ARM_NAMES)
            first = self.roles[names[0]]
            self.base = next(first[r] for r in ("joints", "cp", "local_cp") if r in first)
            present = set(self.roles)
            if not ({"PSM1", "PSM2"} & present) and len(names) >= 2:
                self.arms = (names[0], names[1])
            for r in self.roles.values():
                for topic in r.values():
                    self.topics[topic] = _Topic(topic, kinds[topic])
        by_topic: dict[str, list[RawMessage]] = {}
        for m in messages:
            if m.topic in self.topics:
                by_topic.setdefault(m.topic, []).append(m)
        for topic, msgs in by_topic.items():
            self._decode(self.topics[topic], msgs)

    def _deserialize(self, tp: _Topic, m: RawMessage) -> Any | None:
        try:
            return self.typestore.deserialize_cdr(m.data, tp.msgtype)
        except Exception as exc:  # any failure to decode these bytes is a damaged message
            self.warn(f"{self.where}: {tp.name}: the message logged at {self._t(m.log_time):.3f} s does not decode "
                      f"as {tp.msgtype} ({type(exc).__name__}); left out")
            return None

    def _decode(self, tp: _Topic, msgs: list[RawMessage]) -> None:
        if not tp.started:
            while msgs:
                first = self._deserialize(tp, msgs[0])
                if first is not None:
                    break
                msgs = msgs[1:]
            if not msgs:
                return
            tp.started = True
            if tp.msgtype == JOINT_STATE:
                tp.names, tp.width = tuple(first.name), len(first.position)
            tp.layout = layout_for(self.typestore, first, tp.msgtype, False)
            tp.values = np.zeros((0, tp.width))
        stamps, values = [], []
        lay = tp.layout
        field = "position" if tp.msgtype == JOINT_STATE else "pose"
        sizes = {len(m.data) for m in msgs}
        block = None
        if lay is not None and sizes == {lay.size}:
            block = lay.decode(np.frombuffer(b"".join(m.data for m in msgs), np.uint8).reshape(len(msgs), lay.size))
        if block is not None:
            stamps.append(stamp_ns(block["sec"], block["nsec"]))
            values.append(block[field].astype(float))
        else:
            for m in msgs:  # one by one: the ones that break the layout through rosbags
                msg = self._deserialize(tp, m)
                if msg is None:
                    continue
                v = list(msg.position) if tp.msgtype == JOINT_STATE else pose_values(msg, tp.msgtype)
                if len(v) != tp.width:
                    self.warn(f"{self.where}: {tp.name}: the message logged at {self._t(m.log_time):.3f} s has "
                              f"{len(v)} values, expected {tp.width}; left out")
                    continue
                stamps.append(np.array([int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)]))
                values.append(np.asarray(v, dtype=float)[None, :])
        if not stamps:
            return
        st, val = np.concatenate(stamps), np.concatenate(values)
        if self.origin is None and tp.name == self.base:
            self.origin = int(st[0])
        last = tp.stamps[-1] if len(tp.stamps) else (self._last_base if tp.name == self.base else None)
        prev = np.maximum.accumulate(np.r_[st[0] - 1 if last is None else last, st])[:-1]
        keep = st > prev
        if not keep.all():
            k = int(np.argmin(keep))
            self.warn(f"{self.where}: {tp.name}: time goes backwards or repeats at {self._t(int(st[k])):.3f} s "
                      f"({int((~keep).sum())} message(s)); those messages dropped")
            st, val = st[keep], val[keep]
        tp.stamps = np.concatenate([tp.stamps, st])
        tp.values = np.concatenate([tp.values, val])

    def ready(self, final: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """``(time (m,) s, values (m, 16))``: the samples settled since the last call (``final``:
        every sample left, the stream having ended)."""
        empty = (np.zeros(0), np.zeros((0, 16)))
        if self.base is None or self.origin is None:
            return empty
        base = self.topics[self.base]
        others = [tp for name, tp in self.topics.items() if name != self.base]
        if not final and any(not len(tp.stamps) for tp in others):
            return empty
        limit = np.inf if final else min(int(tp.stamps[-1]) for tp in others) if others else np.inf
        n = int(np.searchsorted(base.stamps, limit, side="right")) if np.isfinite(limit) else len(base.stamps)
        if n == 0:
            return empty
        b = base.stamps[:n]
        keep = np.isfinite(base.values[:n]).all(axis=1)
        picks: dict[str, np.ndarray | None] = {self.base: np.arange(n)}
        for tp in others:
            if not len(tp.stamps):
                keep &= False
                picks[tp.name] = None
                continue
            idx, off = nearest(b, tp.stamps)
            far = off > self.tol
            if far.any() and tp.name not in self._unpaired:
                self._unpaired.add(tp.name)
                self.warn(f"{self.where}: {tp.name}: no message within {self.tol / 1e9:g} s of the sample at "
                          f"{self._t(int(b[np.argmax(far)])):.3f} s; such samples dropped")
            keep &= ~far & np.isfinite(tp.values[idx]).all(axis=1)
            picks[tp.name] = idx
        bad = ~np.isfinite(base.values[:n]).all(axis=1)
        if bad.any():
            self.warn(f"{self.where}: {self.base}: a value that is not finite at {self._t(int(b[np.argmax(bad)])):.3f} s; "
                      "that sample dropped")
        rows = np.flatnonzero(keep)
        values = np.full((len(rows), 16), np.nan)
        for slot, arm in enumerate(self.arms):
            r = (self.roles or {}).get(arm, {})
            pose = r.get("cp") or r.get("local_cp")
            if pose is not None and picks.get(pose) is not None:
                values[:, 8 * slot:8 * slot + 7] = self.topics[pose].values[picks[pose][rows]][:, :7]
            jaw_topic, col = self._jaw(r)
            if jaw_topic is not None and picks.get(jaw_topic) is not None:
                values[:, 8 * slot + 7] = self.topics[jaw_topic].values[picks[jaw_topic][rows], col]
        time = (b[rows] - self.origin).astype(float) / 1e9
        self._release(b[-1], n)
        return time, values

    def _jaw(self, r: dict[str, str]) -> tuple[str | None, int]:
        """The topic and column of an arm's jaw angle: its jaw topic, or a 'jaw' joint."""
        for role in ("jaw", "joints"):
            topic = r.get(role)
            if topic is None or topic not in self.topics:
                continue
            tp = self.topics[topic]
            if "jaw" in tp.names:
                return topic, tp.names.index("jaw")
            if role == "jaw" and tp.width == 1:
                return topic, 0
            if role == "joints" and not tp.names and tp.width == 7:
                return topic, 6
        return None, 0

    def _release(self, upto: int, n: int) -> None:
        """Forget the base samples paired and the messages no later sample can pair with."""
        base = self.topics[self.base]
        self._last_base = int(base.stamps[n - 1])
        base.stamps, base.values = base.stamps[n:], base.values[n:]
        for name, tp in self.topics.items():
            if name != self.base and len(tp.stamps):
                k = max(int(np.searchsorted(tp.stamps, upto)) - 1, 0)
                tp.stamps, tp.values = tp.stamps[k:], tp.values[k:]
