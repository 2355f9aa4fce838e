"""ROS 1 / ROS 2 readers on the real dVRK bag, and writer round trips (both formats, with camera frames)."""

from __future__ import annotations

import numpy as np
import pytest

from twin.example import example_trace
from ringseg.core.model import JOINT_NAMES_LEGACY
from ringseg.io import read_recording, rgbd_frame_at, write_recording
from ringseg.io.codec import layout_for
from ringseg.io.messages import joint_state, pose_stamped, stamp_msg
from tests.conftest import shared_path, write_ros1_bag

REAL_BAG = ("dvrk", "pitch_exp_traj_01_test_cropped.bag")


@pytest.fixture(scope="module")
def example():
    return example_trace(seconds=3.0, frames_hz=2.0)


def test_real_bag_reads_as_one_arm_psm2():
    tr = read_recording(shared_path(*REAL_BAG))
    assert list(tr.arms) == ["PSM2"]
    arm = tr.arms["PSM2"]
    assert len(tr.time) == 3420 and arm.joints.shape == (3420, 6)
    assert tr.duration == pytest.approx(34.4, abs=0.05)
    assert (len(tr.time) - 1) / tr.duration == pytest.approx(99.3, abs=0.5)
    assert arm.joint_names_recorded == JOINT_NAMES_LEGACY
    assert tr.source.dvrk_version == "2.x (<= 2.2 joint names)"
    assert arm.has_cartesian and not arm.has_jaw
    assert "PSM2: jaw" in tr.source.missing and "PSM1: arm absent" in tr.source.missing
    assert tr.source.used_topics == {"PSM2/joints": "/PSM2/measured_js", "PSM2/cp": "/PSM2/measured_cp"}
    assert tr.source.topics["/PSM2/measured_cv"] == ("geometry_msgs/msg/TwistStamped", 3421)
    # every pose is paired with a stamp within one period, quaternions unit and sign-continuous
    assert 0 < tr.source.pairing_max_offset_s < 0.011
    assert np.allclose(np.linalg.norm(arm.orientation, axis=1), 1.0, atol=1e-6)
    assert (np.einsum("ij,ij->i", arm.orientation[1:], arm.orientation[:-1]) > 0).all()
    assert np.all(np.diff(tr.time) > 0) and tr.time[0] == 0.0


def test_real_bag_setpoint_topics():
    tr = read_recording(shared_path(*REAL_BAG), source="setpoint")
    assert tr.source.used_topics["PSM2/joints"] == "/PSM2/setpoint_js"
    measured = read_recording(shared_path(*REAL_BAG))
    # setpoint and measured joints of a tracking arm stay close, but are not the same numbers
    d = np.abs(tr.arms["PSM2"].joints[:3000] - measured.arms["PSM2"].joints[:3000])
    assert 0 < np.median(d) < 0.02


@pytest.mark.parametrize("name", ["run.bag", "run.mcap", "run_folder"])
def test_round_trip_two_arms_with_frames(tmp_path, example, name):
    trace, frames = example
    out = write_recording(trace, tmp_path / name, frames=frames)
    back = read_recording(out)
    assert back.source.format == {"run.bag": "ros1", "run.mcap": "mcap", "run_folder": "ros2-mcap"}[name]
    np.testing.assert_allclose(back.time, trace.time, atol=1e-9, rtol=0)
    for arm in ("PSM1", "PSM2"):
        a, b = trace.arms[arm], back.arms[arm]
        for field in ("joints", "jaw", "position", "orientation", "local_position", "local_orientation"):
            np.testing.assert_array_equal(getattr(b, field), getattr(a, field), err_msg=f"{arm}.{field}")
    assert back.segments == trace.segments
    assert back.source.missing == () and back.source.gaps == () and back.source.warnings == ()
    assert back.source.dvrk_version == "2.x (>= 2.3 joint names)"
    kinds = {s.topic: s.kind for s in back.cameras}
    assert kinds == {"/camera/aligned_depth_to_color/image_raw": "depth", "/camera/color/camera_info": "camera_info",
                     "/camera/color/image_raw": "color"}
    loaders = {type(s.loader).__name__ for s in back.cameras}
    assert loaders == ({"_Ros1Loader"} if name == "run.bag" else {"_Loader"})  # ROS 1: straight from the chunk
    for f in (frames[0], frames[-1]):
        got = rgbd_frame_at(back, f.time + 0.01)
        assert got.time == pytest.approx(f.time, abs=1e-9)
        np.testing.assert_array_equal(got.rgb, f.rgb)
        np.testing.assert_allclose(got.depth_m, f.depth_m, atol=0.0005 + 1e-7)  # 16UC1 keeps millimetres
        assert got.intrinsics == f.intrinsics and got.board_from_camera is None


def test_vectorised_layout_matches_rosbags(tmp_path):
    from rosbags.typesys import Stores, get_typestore

    for store, ros1 in ((Stores.ROS1_NOETIC, True), (Stores.ROS2_HUMBLE, False)):
        ts = get_typestore(store)
        for msg, mt in ((joint_state(ts, stamp_msg(ts, 0), ("a", "bb", "ccc"), 3), "sensor_msgs/msg/JointState"),
                        (pose_stamped(ts, stamp_msg(ts, 0), "board"), "geometry_msgs/msg/PoseStamped")):
            lay = layout_for(ts, msg, mt, ros1)
            raw = np.frombuffer(bytes((ts.serialize_ros1 if ros1 else ts.serialize_cdr)(msg, mt)), np.uint8)
            dec = lay.decode(raw[None])
            assert dec is not None and dec["sec"][0, 0] == 0
            broken = raw.copy()
            broken[-1 if ros1 else 12] ^= 0xFF  # a structural byte (frame id / name) differs: refused
            if lay.mask[len(raw) - 1 if ros1 else 12]:
                assert lay.decode(broken[None]) is None


def test_rgbd_frame_at_names_the_missing_topic(tmp_path, example):
    trace, _ = example
    back = read_recording(write_recording(trace, tmp_path / "nocam.bag"))
    from ringseg.core.errors import TopicError

    with pytest.raises(TopicError, match="no colour image topic"):
        rgbd_frame_at(back, 1.0)


def test_ros1_streaming_pass_matches_rosbags_on_the_real_bag():
    from rosbags.highlevel import AnyReader

    from ringseg.io.ros1scan import Ros1Bag

    path = shared_path(*REAL_BAG)
    with AnyReader([path]) as r:
        rtopics = {n: (i.msgtype, i.msgcount) for n, i in r.topics.items()}
        theirs = {}
        for c, t, raw in r.messages():
            theirs.setdefault(c.id, []).append((t, bytes(raw)))
    bag = Ros1Bag(path)
    try:
        assert bag.topics == rtopics
        ids = {c.id for c in bag.connections}
        ours, blocks = {}, {}
        for cid, t, raw in bag.messages(ids):  # one record at a time
            ours.setdefault(cid, []).append((t, bytes(raw)))
        n_blocks = 0
        for cid, t, raw in bag.messages(ids, block_ids=ids):  # whole chunks through the index records
            n_blocks += t is None
            rows = [r.tobytes() for r in raw] if t is None else [bytes(raw)]
            blocks.setdefault(cid, []).extend(rows)
    finally:
        bag.close()
    assert {k: sorted(v) for k, v in ours.items()} == {k: sorted(v) for k, v in theirs.items()}
    assert {k: sorted(v) for k, v in blocks.items()} == {k: sorted(b for _, b in v) for k, v in theirs.items()}
    assert n_blocks == 5 * len(ids)  # 5 chunks, every topic of the real recorder came as blocks


@pytest.mark.parametrize("compression", ["lz4", "bz2"])
def test_compressed_ros1_bags(tmp_path, example, compression):
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag1 import Writer

    trace, _ = example
    plain = write_recording(trace, tmp_path / "plain.bag")
    packed = tmp_path / "packed.bag"
    w = Writer(packed)
    w.set_compression(getattr(Writer.CompressionFormat, compression.upper()))
    with AnyReader([plain]) as r, w:
        conns = {c.id: w.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data, md5sum=c.digest) for c in r.connections}
        for c, t, raw in r.messages():
            w.write(conns[c.id], t, raw)
    assert packed.stat().st_size < 0.8 * plain.stat().st_size  # the chunks really are compressed
    a, b = read_recording(plain), read_recording(packed)
    np.testing.assert_array_equal(a.time, b.time)
    np.testing.assert_array_equal(a.arms["PSM2"].local_orientation, b.arms["PSM2"].local_orientation)


def test_vectorised_ros1_writer_equals_rosbags_writer(tmp_path, example):
    """rosbags reads our ROS 1 bag message for message like one written by rosbags' own Writer."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    from ringseg.io.messages import camera_messages
    from ringseg.io.ros1write import write_ros1
    from ringseg.io.writers import WRITE_EPOCH_NS, kinematic_topics

    trace, frames = example
    ts = get_typestore(Stores.ROS1_NOETIC)
    stamps = WRITE_EPOCH_NS + np.round(trace.time * 1e9).astype(np.int64)
    topics = kinematic_topics(trace, stamps, ts, True)
    edge = [-500_000_000, int(trace.time[-1] * 1e9) + 10**9]  # before the first and after the last sample
    cams = camera_messages(ts, frames, [WRITE_EPOCH_NS + int(round(f.time * 1e9)) + 3 for f in frames], True)
    cams += camera_messages(ts, frames[:2], [WRITE_EPOCH_NS + e for e in edge], True)
    write_ros1(tmp_path / "ours.bag", ts, stamps, topics, cams, chunk_bytes=20_000)  # many chunks
    with Writer(tmp_path / "oracle.bag") as w:
        conns = {}
        for topic, mt, *_ in topics + cams:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, mt, typestore=ts)
        items = [(int(t), k, topic, enc(i, i + 1).tobytes()) for k, (topic, _, enc) in enumerate(topics)
                 for i, t in enumerate(stamps)] + [(t, len(topics) + k, topic, data)
                                                   for k, (topic, _, t, data) in enumerate(cams)]
        for t, _, topic, data in sorted(items):
            w.write(conns[topic], t, data)

    def content(path):
        with AnyReader([path]) as r:
            meta = {c.topic: (c.msgtype, c.digest, c.msgdef.data) for c in r.connections}
            msgs = sorted((c.topic, t, bytes(raw)) for c, t, raw in r.messages())
            for c, _, raw in r.messages():  # every message also deserialises
                r.deserialize(raw, c.msgtype)
        return meta, msgs

    assert content(tmp_path / "ours.bag") == content(tmp_path / "oracle.bag")
    from ringseg.io.ros1scan import Ros1Bag

    bag = Ros1Bag(tmp_path / "ours.bag")
    assert len(bag.chunks) > 10
    bag.close()
    back = read_recording(tmp_path / "ours.bag", labels=False)
    np.testing.assert_array_equal(back.arms["PSM1"].joints, trace.arms["PSM1"].joints)


def test_dvrk_1x_topics_transform_stamped_and_jaw_in_the_joint_state(tmp_path):
    import dataclasses

    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    T = ts.types
    n, e = 30, 1_500_000_000 * 10**9
    names = [*JOINT_NAMES_LEGACY, "jaw"]
    js, tf = [], []
    for i in range(n):
        st = stamp_msg(ts, e + i * 5_000_000)
        m = joint_state(ts, st, names, 7)
        js.append((e + i * 5_000_000, dataclasses.replace(m, position=np.arange(7) * 0.1 + i * 1e-3)))
        frame = "base" if i < 20 else "base_renamed"  # the frame id changes: the fast path must refuse it
        tr_ = T["geometry_msgs/msg/Transform"](translation=T["geometry_msgs/msg/Vector3"](x=0.01 * i, y=0.0, z=-0.1),
                                               rotation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=-1.0))
        tf.append((e + i * 5_000_000 + 300_000, T["geometry_msgs/msg/TransformStamped"](
            header=dataclasses.replace(m.header, frame_id=frame, stamp=stamp_msg(ts, e + i * 5_000_000 + 300_000)),
            child_frame_id="tool", transform=tr_)))
    p = write_ros1_bag(tmp_path / "old.bag", {"/dvrk/PSM1/state_joint_current": ("sensor_msgs/msg/JointState", js),
                                         "/dvrk/PSM1/position_cartesian_current": ("geometry_msgs/msg/TransformStamped", tf)})
    tr = read_recording(p)
    a = tr.arms["PSM1"]
    assert tr.source.dvrk_version == "1.x"
    assert tr.source.used_topics == {"PSM1/joints": "/dvrk/PSM1/state_joint_current",
                                     "PSM1/cp": "/dvrk/PSM1/position_cartesian_current"}
    np.testing.assert_allclose(a.joints[5], np.arange(6) * 0.1 + 5e-3)
    np.testing.assert_allclose(a.jaw, 0.6 + np.arange(n) * 1e-3)
    np.testing.assert_allclose(a.position[:, 0], 0.01 * np.arange(n))
    np.testing.assert_allclose(a.orientation, np.tile([0, 0, 0, -1.0], (n, 1)))
    assert tr.source.pairing_max_offset_s == pytest.approx(0.0003)
    assert tr.source.missing == ("PSM2: arm absent",)


def test_ros2_sqlite3_folder_round_trip(tmp_path, example):
    trace, _ = example
    out = write_recording(trace, tmp_path / "sq", fmt="ros2-sqlite3")
    assert (out / "metadata.yaml").exists() and list(out.glob("*.db3"))
    back = read_recording(out)
    assert back.source.format == "ros2-sqlite3"
    np.testing.assert_array_equal(back.arms["PSM2"].local_position, trace.arms["PSM2"].local_position)
    assert back.segments == trace.segments  # the sidecar of a folder: sq.labels.json
    assert (tmp_path / "sq.labels.json").exists()


def test_frames_come_from_the_current_file_after_it_is_rewritten(tmp_path, example):
    import dataclasses

    trace, frames = example
    p = write_recording(trace, tmp_path / "run.bag", frames=frames)
    first = rgbd_frame_at(read_recording(p), 0.0).rgb
    brighter = [dataclasses.replace(f, rgb=255 - f.rgb) for f in frames]
    write_recording(trace, p, frames=brighter)
    again = rgbd_frame_at(read_recording(p), 0.0).rgb
    np.testing.assert_array_equal(again, 255 - first)
