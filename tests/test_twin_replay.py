"""Replay: FK parity on real recordings, base-frame estimation, missing arms, limits, times, rings."""

from __future__ import annotations

import numpy as np
import pytest

from ringseg.core.errors import InputFileError, ParameterError
from ringseg.core.model import ArmTrace, Provenance, Trace
from ringseg.core.rotations import quat_from_matrix
from ringseg.io.scene import default_scene
from twin import fk_parity as fp
from twin.kinematics import fk
from twin.replay import replay


@pytest.fixture(scope="module")
def scene():
    return default_scene()


def _print_parity(recording: str, st) -> None:
    """Print one arm's FK parity figures (shown with ``pytest -s``)."""
    tol = st.timing_tolerant
    print(f"\n{recording}, {st.samples} samples: max {st.max_position_error_mm:.4f} mm, median "
          f"{st.median_position_error_mm:.6f} mm, max {st.max_orientation_error_mrad:.3f} mrad (median "
          f"{st.median_orientation_error_mrad:.4f}), {st.samples_over_bounds} beyond 0.1 mm / 1 mrad as paired; "
          f"within {1000 * tol['tolerance_s']:.1f} ms of pairing: max {tol['max_position_error_mm']:.4f} mm, "
          f"{tol['max_orientation_error_mrad']:.3f} mrad")


def test_fk_parity_on_classic_tool_csv(shared, scene):
    trace = fp.read_joint_pose_csv(shared("dvrk", "classic_tool_fixed.csv"))
    assert len(trace.time) == 4506
    result = replay(trace, scene, progress=False)
    # the twin (PyBullet) is the DH model exactly
    T_rcm = np.linalg.inv(scene.board_from_rcm["PSM1"]) @ result.jaw_pivot["PSM1"]
    assert np.abs(T_rcm - fk(trace.arms["PSM1"].joints)).max() < 2e-6
    st = fp.fk_parity(trace, result, scene)["PSM1"]
    tol = st.timing_tolerant
    _print_parity("classic_tool_fixed.csv", st)
    assert st.samples == 4506 and st.reference == "local/measured_cp"
    assert st.max_position_error_mm <= 0.1
    assert st.median_position_error_mm < 0.005 and st.median_orientation_error_mrad < 0.05
    # the rows beyond 1 mrad are rows whose pose and joints were not logged at the same instant
    assert st.samples_over_bounds < 0.02 * st.samples
    assert tol["max_position_error_mm"] <= 0.1 and tol["max_orientation_error_mrad"] <= 1.0
    assert tol["samples_over_bounds"] == 0
    assert result.limit_violations["PSM1"] > 0  # wrist_yaw reaches 1.402 > 1.396 in this file: counted
    assert result.missing_arms == ("PSM2",)


def test_fk_parity_on_real_bag_with_base_frame(shared, scene):
    from ringseg.io import read_recording

    trace = read_recording(shared("dvrk", "pitch_exp_traj_01_test_cropped.bag"))
    result = replay(trace, scene, progress=False)
    assert result.missing_arms == ("PSM1",) and list(result.jaw_pivot) == ["PSM2"]
    st = fp.fk_parity(trace, result, scene)["PSM2"]
    tol = st.timing_tolerant
    _print_parity("pitch_exp_traj_01_test_cropped.bag", st)
    assert st.reference.startswith("measured_cp") and st.base_frame is not None
    B = np.array(st.base_frame)
    assert np.allclose(B[:3, :3].T @ B[:3, :3], np.eye(3), atol=1e-9)
    assert st.median_position_error_mm < 0.001 and st.median_orientation_error_mrad < 0.05
    assert st.samples_over_bounds <= 0.005 * st.samples
    assert tol["max_position_error_mm"] <= 0.1 and tol["max_orientation_error_mrad"] <= 1.0


def _twin_trace(scene, n=300, seed=0, with_local=False):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 100.0
    q = np.column_stack([0.4 * np.sin(t + 1), 0.3 * np.sin(0.7 * t), 0.12 + 0.03 * np.sin(t), np.sin(t),
                         0.5 * np.sin(2 * t), 0.5 * np.cos(2 * t)]) + rng.normal(0, 1e-4, (n, 6))
    T = scene.board_from_rcm["PSM1"] @ fk(q)
    F = fk(q)
    arm = ArmTrace(name="PSM1", joints=q, jaw=np.full(n, 0.8), position=T[:, :3, 3],
                   orientation=quat_from_matrix(T[:, :3, :3]),
                   local_position=F[:, :3, 3] if with_local else None,
                   local_orientation=quat_from_matrix(F[:, :3, :3]) if with_local else None)
    return Trace(time=t, arms={"PSM1": arm})


def test_base_frame_estimated_robustly(scene):
    trace = _twin_trace(scene)
    arm = trace.arms["PSM1"]
    F = fk(arm.joints)
    M = scene.board_from_rcm["PSM1"] @ F
    M[::20, :3, 3] += 0.01  # 5 % of the poses mis-paired by a centimetre
    B = fp.estimate_base_frame(F, M)
    assert np.abs(B - scene.board_from_rcm["PSM1"]).max() < 1e-9
    result = replay(trace, scene, progress=False)
    st = fp.fk_parity(trace, result, scene)["PSM1"]
    assert st.max_position_error_mm < 1e-3 and st.max_orientation_error_mrad < 0.05
    assert np.allclose(st.base_frame, scene.board_from_rcm["PSM1"], atol=1e-6)


def test_missing_arm_limits_and_times(scene):
    trace = _twin_trace(scene, n=50)
    q = trace.arms["PSM1"].joints.copy()
    q[10:15, 2] = 0.3  # insertion beyond 0.24 m for 5 samples
    trace = Trace(time=trace.time, arms={"PSM1": ArmTrace(name="PSM1", joints=q, jaw=trace.arms["PSM1"].jaw),
                                         "PSM3": ArmTrace(name="PSM3", joints=q)})
    result = replay(trace, scene, progress=False, render_at=[0.0, 0.125, 0.49])
    assert result.limit_violations == {"PSM1": 5}
    assert result.missing_arms == ("PSM2",) and result.ignored_arms == ("PSM3",)
    assert sorted(result.frames) == [0.0, 0.125, 0.49] and result.frames[0.125].time == 0.125
    assert result.index_at(0.125) == 12 and result.index_at(0.49) == 49
    with pytest.raises(ParameterError, match="outside the recording"):
        result.index_at(-0.01)
    assert np.abs(result.jaw_pivot["PSM1"][12] - scene.board_from_rcm["PSM1"] @ fk(q[12])).max() < 1e-6
    for c in scene.layout:
        assert result.rings[c].shape == (50, 7) and set(result.ring_status[c]) == {f"peg:{scene.layout[c]}"}
    short_jaw = Trace(time=trace.time, arms={"PSM1": ArmTrace(name="PSM1", joints=q, jaw=np.zeros(10))})
    with pytest.raises(ParameterError, match=r"PSM1 jaw: expected shape \(50,\)"):
        replay(short_jaw, scene, progress=False)
    with pytest.raises(ParameterError, match=r"outside the recording \[0.000, 0.490\]"):
        replay(trace, scene, progress=False, render_at=[0.6])
    assert fp.fk_parity(trace, result, scene) == {}  # no Cartesian pose in this trace: no parity


def test_frame_between_samples_uses_interpolated_joints(scene):
    trace = _twin_trace(scene, n=20)
    res = replay(trace, scene, progress=False, render_at=[0.055], with_segmentation=True)
    frame, seg = res.frames[0.055]
    assert "PSM1" in seg.visible()
    assert frame.rgb.shape == (480, 640, 3)


def test_replayed_grasp_carries_a_ring_to_a_peg(scene):
    """A trace (joints + jaw, via IK) that picks red off grey0 and drops it over the blue peg."""
    from twin.ik import ik

    centre = scene.initial_ring_center("red")
    blue = scene.peg_tip("blue")
    g = centre + [0.010, 0, 0.004]
    waypoints = [(g + [0, 0, 0.03], 1.0, 20), (g, 1.0, 20), (g, 0.1, 10), (g + [0, 0, 0.035], 0.1, 20),
                 (np.array([blue[0] + 0.010, blue[1], g[2] + 0.035]), 0.1, 30),
                 (np.array([blue[0] + 0.010, blue[1], g[2] + 0.035]), 1.0, 60)]
    # straight segments between waypoints
    pts, jaws = [], []
    prev = waypoints[0][0]
    for p, jaw, k in waypoints:
        for s in np.linspace(0, 1, k):
            pts.append((1 - s) * prev + s * p)
            jaws.append(jaw)
        prev = p
    R = np.column_stack([[1, 0, 0], [0, -1, 0], [0, 0, -1.0]])
    T = np.tile(np.eye(4), (len(pts), 1, 1))
    T[:, :3, :3], T[:, :3, 3] = R, pts
    q = ik(np.linalg.inv(scene.board_from_rcm["PSM1"]) @ T)
    n = len(q)
    trace = Trace(time=np.arange(n) / 50.0, arms={"PSM1": ArmTrace(name="PSM1", joints=q, jaw=np.array(jaws))},
                  source=Provenance(path="<scripted>", format="memory"))
    res = replay(trace, scene, progress=False)
    st = res.ring_status["red"]
    assert st[0] == "peg:grey0" and "held:PSM1" in st and st[-1] == "peg:blue"
    assert np.linalg.norm(res.rings["red"][-1, :2] - blue[:2]) < scene.ring_radius - scene.tube_radius
    assert res.object_poses(n - 1).rings["red"][2] < scene.peg_height


def test_bad_csv_is_named(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("a,b\n1,2\n")
    with pytest.raises(InputFileError, match="missing measured_q1"):
        fp.read_joint_pose_csv(p)
