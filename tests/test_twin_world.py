"""The PyBullet world: arms at the scene's RCM poses, FK read back, ring rules and truth."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from ringseg.errors import MissingArmError, ParameterError
from ringseg.model import ObjectPoses
from twin.kinematics import JOINT_LIMITS, fk
from twin.scene import default_scene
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
        clamped = np.array([0.0, 0.925, 0.24, 0.0, 0.0, 0.0])
        assert np.abs(w.jaw_pivot_pose("PSM1") - scene.board_from_rcm["PSM1"] @ fk(clamped)).max() < 1e-6
        r = w.robot("PSM1")
        assert pb.getJointState(r.body, r.joints["jaw_1"], physicsClientId=w.client)[0] == 0.0
        with pytest.raises(MissingArmError, match="PSM3"):
            w.set_arm("PSM3", q, 0.0)
        with pytest.raises(ParameterError, match="6 finite"):
            w.set_arm("PSM1", q[:5], 0.0)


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
