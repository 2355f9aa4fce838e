"""A vectorised ROS 1 bag writer (format 2.0, uncompressed chunks) for fixed-layout topics at common stamps.

Why: ``rosbags.rosbag1.Writer.write`` costs about 10 us a message in Python; a two-arm 4-minute
recording has 192,000 messages. Here every kinematic topic is one (n, L) array of serialised messages
(:mod:`ringseg.io.codec`) sharing the trace's stamps, so the message records of one sample are one
fixed-width row and a chunk is a block of rows: the bag is assembled with numpy. Camera messages
(few, large) are placed between rows at their own stamps. Message definitions and md5 sums come from
the rosbags typestore; tests check that rosbags reads the result back message for message.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ringseg.io.ros1scan import MAGIC, OP_BAG, OP_CHUNK, OP_CHUNK_INFO, OP_CONN, OP_MSG

OP_INDEX = 0x04
CHUNK_BYTES = 1 << 20


def _field(name: str, value: bytes) -> bytes:
    body = name.encode() + b"=" + value
    return struct.pack("<I", len(body)) + body


def _u32(v: int) -> bytes:
    return struct.pack("<I", v)


def _time(ns: int) -> bytes:
    return struct.pack("<II", ns // 1_000_000_000, ns % 1_000_000_000)


def _record(header: bytes, data: bytes) -> bytes:
    return _u32(len(header)) + header + _u32(len(data)) + data


def _ros1_type(msgtype: str) -> str:
    return msgtype.replace("/msg/", "/")


def _connection_record(cid: int, topic: str, msgtype: str, typestore: Any) -> bytes:
    msgdef, md5 = typestore.generate_msgdef(msgtype)
    header = _field("op", bytes([OP_CONN])) + _field("conn", _u32(cid)) + _field("topic", topic.encode())
    data = (_field("topic", topic.encode()) + _field("type", _ros1_type(msgtype).encode())
            + _field("md5sum", md5.encode()) + _field("message_definition", msgdef.encode())
            + _field("callerid", b"/ringseg"))
    return _record(header, data)


def _message_rows(cid: int, stamps: np.ndarray, msgs: np.ndarray) -> np.ndarray:
    """(n, 46 + L) uint8 message-data records (op, conn, time header; then the message)."""
    n, size = msgs.shape
    head = _field("op", bytes([OP_MSG])) + _field("conn", _u32(cid)) + _field("time", b"\0" * 8)
    template = np.frombuffer(_u32(len(head)) + head + _u32(size), np.uint8)
    rows = np.empty((n, len(template) + size), np.uint8)
    rows[:, :len(template)] = template
    t = np.empty((n, 2), "<u4")
    t[:, 0], t[:, 1] = stamps // 1_000_000_000, stamps % 1_000_000_000
    toff = 4 + len(head) - 8
    rows[:, toff:toff + 8] = t.view(np.uint8).reshape(n, 8)
    rows[:, len(template):] = msgs
    return rows


def write_ros1(path: Path, typestore: Any, stamps: np.ndarray, topics: Sequence[tuple[str, str, np.ndarray]],
               cams: Sequence[tuple[str, str, int, bytes]], chunk_bytes: int = CHUNK_BYTES) -> None:
    """Write a ROS 1 bag: ``topics`` (topic, msgtype, (n, L) messages at ``stamps``) and ``cams``
    (topic, msgtype, stamp ns, message bytes); chunks of about ``chunk_bytes`` of kinematic records.
    Log times equal the stamps."""
    names: dict[str, int] = {}
    conn_type: dict[int, str] = {}
    for topic, msgtype, *_ in list(topics) + list(cams):
        if topic not in names:
            names[topic] = len(names)
            conn_type[names[topic]] = msgtype
    widths = np.array([_message_rows(names[t], stamps[:1], m[:1]).shape[1] for t, _, m in topics], int)
    starts = np.concatenate([[0], np.cumsum(widths)[:-1]]).astype(int)
    W = int(widths.sum())

    def rows(a: int, b: int) -> np.ndarray:
        """The records of samples a..b, one row per sample (made per chunk: never the whole bag in memory)."""
        if not topics:
            return np.zeros((b - a, 0), np.uint8)
        return np.hstack([_message_rows(names[t], stamps[a:b], m[a:b]) for t, _, m in topics])

    kin_ids = [names[t] for t, _, _ in topics]
    cam_at = np.searchsorted(stamps, np.array([c[2] for c in cams], np.int64), side="right")  # after equal stamps
    cam_order = np.argsort(cam_at, kind="stable")
    per_chunk = max(1, chunk_bytes // max(W, 1))
    bounds = sorted(set(range(0, len(stamps), per_chunk)) | {len(stamps)})
    with path.open("xb") as f:
        f.write(MAGIC)
        f.write(b"\0" * 4096)  # bag header record, rewritten at the end
        written: set[int] = set()
        infos: list[tuple[int, int, int, dict[int, int]]] = []
        ci = 0
        for a, b in zip(bounds[:-1], bounds[1:]):
            # camera messages that go before row b (and after row a - 1) belong to this chunk
            pieces: list[bytes] = []
            index: dict[int, list[np.ndarray]] = {}
            offset = 0

            def add_conn(cid: int) -> None:
                nonlocal offset
                if cid not in written:
                    rec = _connection_record(cid, next(t for t, i in names.items() if i == cid), conn_type[cid],
                                             typestore)
                    pieces.append(rec)
                    offset += len(rec)
                    written.add(cid)

            for cid in kin_ids:
                add_conn(cid)
            row = a
            cam_here = []
            while ci < len(cam_order) and (cam_at[cam_order[ci]] <= b or b == len(stamps)):
                cam_here.append(cam_order[ci])
                ci += 1
            for k in cam_here + [None]:
                stop = b if k is None else max(row, min(b, int(cam_at[k])))
                if stop > row:
                    blk = rows(row, stop)
                    offs = offset + np.arange(stop - row)[:, None] * W + starts[None, :]
                    for j, cid in enumerate(kin_ids):
                        index.setdefault(cid, []).append(np.column_stack([stamps[row:stop], offs[:, j]]))
                    pieces.append(blk.tobytes())
                    offset += blk.nbytes
                    row = stop
                if k is not None:
                    topic, msgtype, ns, data = cams[k]
                    cid = names[topic]
                    add_conn(cid)
                    head = _field("op", bytes([OP_MSG])) + _field("conn", _u32(cid)) + _field("time", _time(ns))
                    rec = _record(head, data)
                    index.setdefault(cid, []).append(np.array([[ns, offset]], np.int64))
                    pieces.append(rec)
                    offset += len(rec)
            payload = b"".join(pieces)
            pos = f.tell()
            f.write(_record(_field("op", bytes([OP_CHUNK])) + _field("compression", b"none")
                            + _field("size", _u32(len(payload))), payload))
            counts, t_lo, t_hi = {}, None, None
            for cid, parts in index.items():
                e = np.concatenate(parts)
                e = e[np.argsort(e[:, 0], kind="stable")]
                ent = np.empty((len(e), 3), "<u4")
                ent[:, 0], ent[:, 1], ent[:, 2] = e[:, 0] // 1_000_000_000, e[:, 0] % 1_000_000_000, e[:, 1]
                f.write(_record(_field("op", bytes([OP_INDEX])) + _field("ver", _u32(1)) + _field("conn", _u32(cid))
                                + _field("count", _u32(len(e))), ent.tobytes()))
                counts[cid] = len(e)
                t_lo = int(e[0, 0]) if t_lo is None else min(t_lo, int(e[0, 0]))
                t_hi = int(e[-1, 0]) if t_hi is None else max(t_hi, int(e[-1, 0]))
            infos.append((pos, t_lo or 0, t_hi or 0, counts))
        index_pos = f.tell()
        for topic, cid in names.items():
            f.write(_connection_record(cid, topic, conn_type[cid], typestore))
        for pos, lo, hi, counts in infos:
            data = b"".join(_u32(c) + _u32(n) for c, n in sorted(counts.items()))
            f.write(_record(_field("op", bytes([OP_CHUNK_INFO])) + _field("ver", _u32(1))
                            + _field("chunk_pos", struct.pack("<Q", pos)) + _field("start_time", _time(lo))
                            + _field("end_time", _time(hi)) + _field("count", _u32(len(counts))), data))
        header = (_field("op", bytes([OP_BAG])) + _field("index_pos", struct.pack("<Q", index_pos))
                  + _field("conn_count", _u32(len(names))) + _field("chunk_count", _u32(len(infos))))
        pad = 4096 - 8 - len(header)
        f.seek(len(MAGIC))
        f.write(_record(header, b" " * pad))
