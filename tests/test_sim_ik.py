"""Inverse kinematics of the PSM against twin.kinematics.fk: exact, continuous, loud when unreachable."""

from __future__ import annotations

import numpy as np
import pytest

from twin.ik import UnreachableError, ik
from twin.kinematics import JOINT_LIMITS, fk


def _random_joints(n, seed=0):
    rng = np.random.default_rng(seed)
    lo, hi = JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1]
    q = rng.uniform(0.9 * lo, 0.9 * hi, (n, 6))
    q[:, 2] = rng.uniform(0.04, 0.23, n)  # the wrist in front of the RCM
    q[:, 3] = rng.uniform(-3.0, 3.0, n)
    return q


def test_ik_inverts_fk_over_the_workspace():
    q = _random_joints(3000)
    for i in range(0, 3000, 300):  # one at a time, the roll seeded near the truth
        assert np.allclose(ik(fk(q[i]), q_ref=q[i]), q[i], atol=1e-9)
    q_all = ik(fk(q), q_ref=q[0])  # vectorised: positions and rotations reproduced exactly
    assert np.allclose(fk(q_all), fk(q), atol=1e-9)


def test_known_pose_from_the_dvrk_notes():
    # dvrk.md: q = (-0.5236, 0, 0.12, 0, 0, 0) gives about (-0.0568, 0, -0.0983) in the RCM frame
    T = fk(np.array([-0.5236, 0.0, 0.12, 0.0, 0.0, 0.0]))
    assert np.allclose(T[:3, 3], [-0.0568, 0.0, -0.0983], atol=2e-4)
    assert np.allclose(ik(T), [-0.5236, 0.0, 0.12, 0.0, 0.0, 0.0], atol=1e-9)


def test_shaft_passes_through_the_rcm():
    q = _random_joints(50, seed=3)
    q_ik = ik(fk(q), q_ref=q[0])
    # the wrist-pitch point (straight wrist, no 9.1 mm offset) lies on the line through the origin
    straight = q_ik.copy()
    straight[:, 3:] = 0.0
    w = fk(straight)[:, :3, 3]
    shaft = np.stack([np.sin(q_ik[:, 0]) * np.cos(q_ik[:, 1]), -np.sin(q_ik[:, 1]),
                      -np.cos(q_ik[:, 0]) * np.cos(q_ik[:, 1])], axis=1)
    assert np.allclose(np.cross(w, shaft), 0.0, atol=1e-12)


def test_roll_is_continuous_along_a_path():
    q = np.zeros((400, 6))
    q[:, 2] = 0.12
    q[:, 3] = np.linspace(-4.0, 4.0, 400)  # more than a full turn
    q_ik = ik(fk(q), q_ref=q[0])
    assert np.max(np.abs(np.diff(q_ik[:, 3]))) < 0.05
    assert np.allclose(q_ik, q, atol=1e-9)


def test_unreachable_targets_fail_loudly():
    T = fk(np.array([0.0, 0.0, 0.12, 0.0, 0.0, 0.0]))
    far = T.copy()
    far[:3, 3] = [0.0, 0.0, -0.4]  # deeper than the insertion limit
    with pytest.raises(UnreachableError, match=r"PSM1: target 0 .*insertion = 0\.40.*outside \[0\.0, 0\.24\]"):
        ik(far, where="PSM1")
    side = fk(np.array([0.0, 0.0, 0.12, 0.0, 0.0, 0.0]))
    side[:3, 3] = [0.0, 0.15, -0.05]  # pitch beyond its limit
    with pytest.raises(UnreachableError, match="pitch"):
        ik(side)
    bent = fk(np.array([0.0, 0.0, 0.12, 0.0, 0.0, 0.0]))
    bent[:3, :3] = bent[:3, :3] @ np.diag([1.0, -1.0, -1.0])  # jaws pointing back up the shaft
    with pytest.raises(UnreachableError, match="wrist_pitch|wrist_yaw"):
        ik(bent)
    with pytest.raises(UnreachableError, match="finite"):
        ik(np.full((4, 4), np.nan))
