"""The PyBullet world: arms at the scene's RCM poses, FK read back, ring rules and truth."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from ringseg.core.errors import MissingArmError, ParameterError
from ringseg.core.model import ObjectPoses
from ringseg.io.scene import default_scene
from twin.kinematics import JOINT_LIMITS, fk, tip_from_pivot
from twin.world import World


@pytest.fixture(scope="module")
def scene():
    return default_scene()


def test_jaw_pivot_pose_is_rcm_times_fk(scene):
    rng = np.random.default_rng(3)
    with World(scene) as w:
        for arm in ("PSM1", "PSM2"):
            for q in rng.uniform(JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1], size=(20, 6)):
                assert w.set_arm(arm, q, 0.3) == 0
                T = w.jaw_pivot_pose(arm)
                assert np.abs(T - scene.board_from_rcm[arm] @ fk(q)).max() < 1e-6
    assert w.client is None


def test_limits_counted_and_clamped_for_drawing(scene):
    with World(scene) as w:
        q = np.array([0.0, 1.2, 0.3, 0.0, 0.0, 0.0])  # pitch and insertion beyond their limits
        assert w.set_arm("PSM1", q, -0.5) == 2
        # poses follow the recorded joints exactly; only the drawing is clamped
        assert np.abs(w.jaw_pivot_pose("PSM1") - scene.board_from_rcm["PSM1"] @ fk(q)).max() < 1e-6
        assert np.array_equal(w.drawn_joints("PSM1"), [0.0, 0.925, 0.24, 0.0, 0.0, 0.0])
        w.render()  # drawn clamped, then put back
        assert np.abs(w.tip_pose("PSM1") - scene.board_from_rcm["PSM1"] @ tip_from_pivot(fk(q))).max() < 1e-6
        r = w.robot("PSM1")
        assert pb.getJointState(r.body, r.joints["jaw_1"], physicsClientId=w.client)[0] == 0.0
        with pytest.raises(MissingArmError, match="PSM3"):
            w.set_arm("PSM3", q, 0.0)
        with pytest.raises(ParameterError, match="6 finite"):
            w.set_arm("PSM1", q[:5], 0.0)
        for dt in (-0.01, float("nan"), float("inf")):
            with pytest.raises(ParameterError, match="time step"):
                w.step(dt)
        assert w.time == 0.0


def test_initial_rings_and_truth(scene):
    with World(scene) as w:
        states = w.ring_states()
        assert {c: st for c, (_, st) in states.items()} == {c: f"peg:{p}" for c, p in scene.layout.items()}
        truth = w.object_poses()
        assert isinstance(truth, ObjectPoses) and truth.ring_radius == scene.rr
        for color, peg in scene.layout.items():
            assert np.allclose(truth.rings[color], [*scene.peg_tip(peg)[:2], scene.tube_radius])
            assert np.allclose(states[color][0][:3, :3], np.eye(3))
        assert np.allclose(truth.pegs["grey2"], scene.peg_tip("grey2")) and np.allclose(truth.base, 0)


def _down(arm_side: float) -> np.ndarray:
    """Jaws pointing straight down (tool z = -board z)."""
    return np.column_stack([[arm_side, 0, 0], [0, -arm_side, 0], [0, 0, -1.0]])


def _go(w: World, arm: str, pivot_xyz, jaw: float, steps: int = 1, dt: float = 0.02) -> None:
    """Put ``arm``'s jaw pivot at ``pivot_xyz`` (board frame), jaws down, and step."""
    from twin.ik import ik

    s = w.scene
    T = np.eye(4)
    T[:3, :3] = _down(s.arm_side(arm))
    T[:3, 3] = pivot_xyz
    q = ik(np.linalg.inv(s.board_from_rcm[arm]) @ T)
    w.set_arm(arm, q, jaw)
    for _ in range(steps):
        w.step(dt)


def _path(w: World, arm: str, a, b, jaw: float, n: int = 10) -> None:
    for s in np.linspace(0, 1, n):
        _go(w, arm, (1 - s) * np.asarray(a, float) + s * np.asarray(b, float), jaw)


def _pick_red(w: World):
    """PSM1 grasps the red ring on grey0 and lifts it 35 mm above the peg; returns the lifted pivot."""
    s = w.scene
    centre = s.initial_ring_center("red")
    grasp = centre + [0.010, 0.0, 0.004]  # on the tube, 10.8 mm from the centre (< rr)
    _go(w, "PSM1", grasp + [0, 0, 0.03], 1.0)
    _path(w, "PSM1", grasp + [0, 0, 0.03], grasp, 1.0)
    assert w.ring_states()["red"][1] == "peg:grey0"
    _go(w, "PSM1", grasp, 0.1)  # close: grasp
    assert w.ring_states()["red"][1] == "held:PSM1"
    top = grasp + [0, 0, 0.035]
    _path(w, "PSM1", grasp, top, 0.1)
    pose = w.ring_states()["red"][0]
    assert pose[2, 3] > s.peg_height + s.tube_radius
    assert np.allclose(pose[:2, 3], centre[:2], atol=1e-6)  # it went straight up with the jaw
    return top


def _settle(w: World, arm: str, pivot, color: str, seconds: float = 1.5) -> str:
    _go(w, arm, pivot, 1.0)  # open: release
    for _ in range(int(seconds / 0.02)):
        w.step(0.02)
        if w.ring_states()[color][1] != "falling":
            break
    return w.ring_states()[color][1]


def test_grasp_lift_carry_release_onto_a_coloured_peg(scene):
    with World(scene) as w:
        top = _pick_red(w)
        blue = scene.peg_tip("blue")
        above = np.array([blue[0] + 0.010, blue[1], top[2]])
        _path(w, "PSM1", top, above, 0.1)
        status = _settle(w, "PSM1", above, "red")
        assert status == "peg:blue"
        pose = w.ring_states()["red"][0]
        clearance = scene.ring_radius - scene.tube_radius - scene.peg_radius
        assert np.linalg.norm(pose[:2, 3] - blue[:2]) <= clearance + 1e-3
        assert abs(pose[2, 3] - scene.tube_radius) < 1.5e-3  # resting on the plate around the peg
        assert np.arccos(min(1.0, abs(pose[2, 2]))) < 0.1  # lying flat
        assert np.linalg.norm(w.object_poses().rings["red"] - pose[:3, 3]) == 0
        # the others never moved
        for c in ("green", "blue", "yellow"):
            assert w.ring_states()[c][1] == f"peg:{scene.layout[c]}"


def test_release_elsewhere_ends_on_the_base(scene):
    with World(scene) as w:
        top = _pick_red(w)
        away = np.array([-0.045, 0.015, top[2]])  # between pegs, no peg under the ring
        _path(w, "PSM1", top, away, 0.1)
        assert _settle(w, "PSM1", away, "red") == "base"
        pose = w.ring_states()["red"][0]
        assert abs(pose[2, 3] - scene.tube_radius) < 1.5e-3
        assert np.linalg.norm(pose[:2, 3] - (away[:2] - [0.010, 0])) < 0.01


def test_ring_on_a_peg_leaves_it_only_upwards(scene):
    with World(scene) as w:
        s = scene
        centre = s.initial_ring_center("red")
        grasp = centre + [0.010, 0.0, 0.004]
        _go(w, "PSM1", grasp + [0, 0, 0.03], 1.0)
        _go(w, "PSM1", grasp, 1.0)
        _go(w, "PSM1", grasp, 0.0)
        _path(w, "PSM1", grasp, grasp + [0.03, 0.0, 0.0], 0.0)  # drag sideways at the bottom
        pose = w.ring_states()["red"][0]
        clearance = s.ring_radius - s.tube_radius - s.peg_radius
        assert np.linalg.norm(pose[:2, 3] - centre[:2]) == pytest.approx(clearance, abs=1e-6)
        assert w.ring_states()["red"][1] == "held:PSM1"


def test_closed_jaw_does_not_grab_and_hand_over_moves_the_ring(scene):
    with World(scene) as w:
        s = scene
        centre = s.initial_ring_center("red")
        grasp = centre + [0.010, 0.0, 0.004]
        _go(w, "PSM1", grasp + [0, 0, 0.03], 0.0)  # closed before arriving
        _path(w, "PSM1", grasp + [0, 0, 0.03], grasp, 0.0)
        assert w.ring_states()["red"][1] == "peg:grey0"
        # PSM1 takes it up to the centre, PSM2 closes on it, PSM1 opens: PSM2 holds it
        _go(w, "PSM1", grasp, 1.0)
        _go(w, "PSM1", grasp, 0.1)
        mid = np.array([0.0, 0.01, 0.05])
        _path(w, "PSM1", grasp, grasp + [0, 0, 0.04], 0.1)
        _path(w, "PSM1", grasp + [0, 0, 0.04], mid, 0.1)
        ring_c = w.ring_states()["red"][0][:3, 3]
        _go(w, "PSM2", ring_c + [0, -0.012, 0], 1.0)
        _go(w, "PSM2", ring_c + [0, -0.012, 0], 0.1)
        assert w.ring_states()["red"][1] == "held:PSM2"
        _go(w, "PSM1", mid, 1.0)  # PSM1 opens: nothing falls
        assert w.ring_states()["red"][1] == "held:PSM2"


def test_fast_path_draws_jaws_and_mimics_when_rendering(scene):
    from twin import robot as rb

    with World(scene) as w:
        r = w.robot("PSM1")
        q = np.array([0.1, 0.3, 0.1, 0.2, 0.1, -0.1])
        idx, vals = rb.joint_table(r, q[None], None, dh_only=True)
        w.set_arm_prepared("PSM1", q, 0.9, idx, vals[0, :, None].tolist(), 0)
        assert np.abs(w.jaw_pivot_pose("PSM1") - scene.board_from_rcm["PSM1"] @ fk(q)).max() < 1e-6

        def state(name):
            return pb.getJointState(r.body, r.joints[name], physicsClientId=w.client)[0]

        assert state("jaw_1") == 0.0 and state("pitch_back") == 0.0  # not drawn yet
        w.render()
        assert state("jaw_1") == pytest.approx(0.45) and state("jaw_2") == pytest.approx(-0.45)
        assert state("pitch_back") == pytest.approx(0.3) and state("pitch_top") == pytest.approx(-0.3)


def test_world_without_arms_renders_only_the_board(scene):
    import dataclasses

    with World(dataclasses.replace(scene, board_from_rcm={})) as w:
        assert w.robots == {}
        w.step(0.01)
        frame, seg = w.render(with_segmentation=True)
        assert not any(name.startswith("PSM") for name in seg.visible())
        assert {f"ring:{c}" for c in scene.layout} <= set(seg.visible())


def test_release_off_centre_over_a_peg_still_threads_it(scene):
    with World(scene) as w:
        top = _pick_red(w)
        yellow = scene.peg_tip("yellow")
        above = np.array([yellow[0] + 0.010 + 0.006, yellow[1] - 0.003, top[2]])  # ring 6.7 mm off the axis
        _path(w, "PSM1", top, above, 0.1, n=15)
        assert _settle(w, "PSM1", above, "red") == "peg:yellow"
        pose = w.ring_states()["red"][0]
        assert pose[2, 3] < scene.peg_height and np.linalg.norm(pose[:2, 3] - yellow[:2]) < 0.010


def test_ring_physics_is_deterministic(scene):
    finals = []
    for _ in range(2):
        with World(scene) as w:
            top = _pick_red(w)
            away = np.array([-0.04, 0.02, top[2]])
            _path(w, "PSM1", top, away, 0.1, n=5)
            _settle(w, "PSM1", away, "red")
            finals.append(w.ring_states()["red"][0])
    assert np.array_equal(finals[0], finals[1])
