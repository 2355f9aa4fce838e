"""``write_recording``: a :class:`~ringseg.core.model.Trace` (and RGB-D frames) -> a bag with dVRK 2.x topics.

Formats (``fmt`` or from the path): ``"ros1"`` for ``*.bag``; ``"mcap"`` for ``*.mcap`` (one MCAP file
with ROS 2 CDR messages, what ``ros2 bag record -s mcap`` puts inside its folder); ``"ros2-mcap"``
(a path without a suffix: a ROS 2 bag folder with ``metadata.yaml``) and ``"ros2-sqlite3"``.

Header stamps and log times are ``WRITE_EPOCH_NS + (t - trace.time[0])``: a written recording starts
at the same instant as a real one would (2023-11-14), and reading it back gives ``time - time[0]``.
Kinematic messages are serialised vectorised (:mod:`ringseg.io.codec`) and checked against
``rosbags``' own serialiser on the first and last message of every topic.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from ringseg.core.atomic import atomic_path
from ringseg.core.errors import InputFileError, ParameterError
from ringseg.core.model import JOINT_NAMES, RGBDFrame, Trace
from ringseg.io.codec import layout_for
from ringseg.io.labels import labels_path_for, parse_segments, write_labels
from ringseg.io.messages import camera_messages, joint_state, pose_stamped, stamp_msg
from ringseg.io.ros1write import write_ros1
from ringseg.io.validate import check_frames, check_trace

WRITE_EPOCH_NS = 1_700_000_000 * 1_000_000_000
FORMATS = ("ros1", "mcap", "ros2-mcap", "ros2-sqlite3")
#: frame ids written in headers: measured_cp is in the board frame for twin recordings (docs/conventions.md).
BASE_FRAME, LOCAL_FRAME = "board", "{arm}_rcm"


def format_for(path: str | Path, fmt: str | None = None) -> str:
    """The output format for ``path``: ``fmt`` when given, else from the suffix (see the module docstring)."""
    if fmt is not None:
        if fmt not in FORMATS:
            raise ParameterError("fmt", f"expected one of {', '.join(FORMATS)}, got {fmt!r}")
        return fmt
    suffix = Path(path).suffix.lower()
    if suffix == ".bag":
        return "ros1"
    if suffix == ".mcap":
        return "mcap"
    if suffix == "":
        return "ros2-mcap"
    raise ParameterError(str(path), "expected a .bag or .mcap file, or a folder name without a suffix "
                                    "(ROS 2 bag folder); or give fmt=")


#: A kinematic topic to write: (topic, msgtype, encode) where ``encode(a, b)`` gives the serialised
#: messages of samples a..b as a (b - a, L) uint8 array (made block by block, never for the whole trace).
KinematicTopic = tuple[str, str, Callable[[int, int], np.ndarray]]


def kinematic_topics(trace: Trace, stamps: np.ndarray, typestore: Any, ros1: bool) -> list[KinematicTopic]:
    """(topic, msgtype, encode) for every arm quantity present; the first and last message of each
    are checked against ``rosbags``' serialiser here."""
    out = []
    zero = stamp_msg(typestore, 0)
    for arm, a in trace.arms.items():
        items: list[tuple[str, Any, str, Callable[[int, int], dict[str, np.ndarray]]]] = []
        if a.joints is not None:
            items.append((f"/{arm}/measured_js", joint_state(typestore, zero, JOINT_NAMES, 6),
                          "sensor_msgs/msg/JointState", lambda i, j, a=a: {"position": a.joints[i:j]}))
        if a.jaw is not None:
            items.append((f"/{arm}/jaw/measured_js", joint_state(typestore, zero, ("jaw",), 1),
                          "sensor_msgs/msg/JointState", lambda i, j, a=a: {"position": a.jaw[i:j, None]}))
        if a.position is not None and a.orientation is not None:
            items.append((f"/{arm}/measured_cp", pose_stamped(typestore, zero, BASE_FRAME),
                          "geometry_msgs/msg/PoseStamped",
                          lambda i, j, a=a: {"pose": np.hstack([a.position[i:j], a.orientation[i:j]])}))
        if a.local_position is not None and a.local_orientation is not None:
            items.append((f"/{arm}/local/measured_cp", pose_stamped(typestore, zero, LOCAL_FRAME.format(arm=arm)),
                          "geometry_msgs/msg/PoseStamped",
                          lambda i, j, a=a: {"pose": np.hstack([a.local_position[i:j], a.local_orientation[i:j]])}))
        for topic, template, msgtype, values in items:
            lay = layout_for(typestore, template, msgtype, ros1)
            assert lay is not None, msgtype

            def encode(i: int, j: int, lay: Any = lay, values: Callable = values) -> np.ndarray:
                fields = dict(values(i, j), sec=stamps[i:j] // 1_000_000_000, nsec=stamps[i:j] % 1_000_000_000)
                if "seq" in lay.fields:
                    fields["seq"] = np.arange(i, j)
                return lay.encode(fields)

            for k in {0, len(stamps) - 1}:
                _check_against_rosbags(typestore, template, msgtype, ros1, encode(k, k + 1), k, stamps[k],
                                       values(k, k + 1), topic)
            out.append((topic, msgtype, encode))
    return out


def _check_against_rosbags(typestore: Any, template: Any, msgtype: str, ros1: bool, buf: np.ndarray, i: int,
                           ns: int, fields: dict[str, np.ndarray], topic: str) -> None:
    """The vectorised bytes ``buf`` (1, L) of message ``i`` (stamp ``ns``, values ``fields``) must equal
    ``rosbags``' serialisation."""
    import dataclasses

    serialize = typestore.serialize_ros1 if ros1 else typestore.serialize_cdr
    header = dataclasses.replace(template.header, stamp=stamp_msg(typestore, int(ns)))
    if "seq" in {f.name for f in dataclasses.fields(header)}:
        header = dataclasses.replace(header, seq=i)
    if "position" in fields:
        msg = dataclasses.replace(template, header=header, position=np.asarray(fields["position"][0], float))
    else:
        p = np.asarray(fields["pose"][0], float)
        T = typestore.types
        pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]),
                                           orientation=T["geometry_msgs/msg/Quaternion"](x=p[3], y=p[4], z=p[5],
                                                                                         w=p[6]))
        msg = dataclasses.replace(template, header=header, pose=pose)
    if bytes(serialize(msg, msgtype)) != buf[0].tobytes():
        raise RuntimeError(f"{topic}: vectorised serialisation differs from rosbags' (message {i})")


def write_recording(trace: Trace, path: str | Path, *, frames: Iterable[RGBDFrame] = (), fmt: str | None = None) -> Path:
    """Write ``trace`` (and camera ``frames``) as a recording with dVRK 2.x topics; returns the path.

    Topics per arm present: ``/PSMn/measured_js`` (6 joints, dVRK >= 2.3 names),
    ``/PSMn/jaw/measured_js``, ``/PSMn/measured_cp``, ``/PSMn/local/measured_cp``; frames as
    ``/camera/color/image_raw`` (rgb8), ``/camera/aligned_depth_to_color/image_raw`` (16UC1 mm) and
    ``/camera/color/camera_info`` at each frame's own stamp. Written atomically (nothing is left
    behind on error); the labels sidecar is written when ``trace.segments`` is set.
    """
    path = Path(path)
    fmt = format_for(path, fmt)
    frames = list(frames)
    check_trace(trace, str(path))
    check_frames(frames, str(path))
    if trace.segments is not None:
        parse_segments({"segments": [s.to_dict() for s in trace.segments]}, str(labels_path_for(path)))
    if path.is_dir() or (fmt.startswith("ros2") and path.exists()):
        raise InputFileError(path, "exists already; a recording folder is never overwritten (remove it first)")
    ros1 = fmt == "ros1"
    typestore = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    t0 = float(trace.time[0])
    stamps = WRITE_EPOCH_NS + np.round((trace.time - t0) * 1e9).astype(np.int64)
    topics = kinematic_topics(trace, stamps, typestore, ros1)
    cams = camera_messages(typestore, frames, [WRITE_EPOCH_NS + int(round((f.time - t0) * 1e9)) for f in frames], ros1)
    with atomic_path(path, suffix="" if fmt.startswith("ros2") else None) as tmp:
        if ros1:
            write_ros1(tmp, typestore, stamps, topics, cams)
        elif fmt == "mcap":
            with tempfile.TemporaryDirectory(dir=path.parent, prefix=f".{path.name}.") as d:
                inner = Path(d) / "bag"
                _write_ros2(inner, typestore, stamps, topics, cams, StoragePlugin.MCAP)
                os.replace(inner / "bag.mcap", tmp)
        else:
            plugin = StoragePlugin.MCAP if fmt == "ros2-mcap" else StoragePlugin.SQLITE3
            _write_ros2(tmp, typestore, stamps, topics, cams, plugin)
    if trace.segments is not None:
        write_labels(labels_path_for(path), trace.segments)
    return path


#: Samples whose messages are serialised at once when writing through ``rosbags`` (a few MB).
WRITE_BLOCK = 4096


def _write_all(writer: Any, conns: list, stamps: np.ndarray, topics: Sequence[KinematicTopic], cams: Sequence) -> None:
    """Every message in time order, block by block of :data:`WRITE_BLOCK` samples: at equal stamps the
    kinematic topics in their order, then the camera messages (stamps are strictly increasing)."""
    k, n = len(topics), len(stamps)
    cam_ns = np.array([c[2] for c in cams], np.int64)
    cam_order = np.lexsort((np.arange(len(cams)), cam_ns))
    cam_at = np.searchsorted(stamps, cam_ns[cam_order], side="right")  # written after row cam_at - 1
    write = writer.write
    ci = 0

    def cams_before(row: int) -> None:
        nonlocal ci
        while ci < len(cam_order) and cam_at[ci] <= row:
            c = int(cam_order[ci])
            write(conns[k + c], int(cam_ns[c]), cams[c][3])
            ci += 1

    for a in range(0, n, WRITE_BLOCK):
        write_rows(write, conns, stamps, topics, a, min(n, a + WRITE_BLOCK), cams_before)
    cams_before(n)


def write_rows(write: Callable[[Any, int, bytes], Any], conns: list, stamps: np.ndarray,
               topics: Sequence[KinematicTopic], a: int, b: int,
               before_row: Callable[[int], None] | None = None) -> None:
    """The kinematic messages of samples ``a..b`` (stamps in ns) through ``write(conn, ns, bytes)``, in
    time order and at equal stamps in the topics' order; ``before_row(r)`` runs before row ``r``."""
    bufs = [enc(a, b) for _, _, enc in topics]
    for r in range(a, b):
        if before_row is not None:
            before_row(r)
        t = int(stamps[r])
        for s, buf in enumerate(bufs):
            write(conns[s], t, buf[r - a].tobytes())


def connections(add: Any, typestore: Any, topics: Sequence, cams: Sequence) -> list:
    """One writer connection per message source of ``topics`` then ``cams`` (a topic shared by sources is added once)."""
    by_topic: dict[str, Any] = {}
    conns = []
    for topic, msgtype, *_ in list(topics) + list(cams):
        if topic not in by_topic:
            by_topic[topic] = add(topic, msgtype, typestore=typestore)
        conns.append(by_topic[topic])
    return conns


def _write_ros2(tmp: Path, typestore: Any, stamps: np.ndarray, topics: Sequence, cams: Sequence,
                plugin: StoragePlugin) -> None:
    with Writer2(tmp, version=9, storage_plugin=plugin) as w:
        conns = connections(w.add_connection, typestore, topics, cams)
        _write_all(w, conns, stamps, topics, cams)
