"""The twin's single-pose conversions give the library's values bit for bit."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest
from scipy.spatial.transform import Rotation

from ringseg.core.rotations import quat_from_matrix
from twin.poses import pose_from_pybullet, quat_of_rotation, quat_of_rows


def _rotations() -> np.ndarray:
    rng = np.random.default_rng(11)
    R = Rotation.random(6000, random_state=rng).as_matrix()
    products = R[:3000] @ R[3000:]  # what a held ring's pose is: a product of two rotations
    # near each of Markley's four branches: large x, y or z, and large w (about the identity)
    axes = [Rotation.from_rotvec(np.outer(rng.uniform(3.0, 3.14, 500), ax)).as_matrix()
            for ax in np.eye(3)]
    small = Rotation.from_rotvec(rng.normal(0, 1e-3, (500, 3))).as_matrix()
    return np.concatenate([R, products, *axes, small, np.eye(3)[None], np.diag([1.0, -1.0, -1.0])[None]])


def test_quaternions_equal_quat_from_matrix_bit_for_bit():
    R = _rotations()
    want = quat_from_matrix(R)
    got = np.array([quat_of_rotation(r) for r in R])
    assert got.shape == want.shape and np.array_equal(got, want)
    poses = np.zeros((len(R), 4, 4))  # the rows of a pose, as a held ring's is handed over
    poses[:, :3, :3], poses[:, :3, 3], poses[:, 3, 3] = R, 0.25, 1.0
    assert np.array_equal(np.array([quat_of_rows(T.tolist()) for T in poses]), want)


@pytest.mark.filterwarnings("ignore:invalid value encountered")
def test_matrices_not_orthonormal_take_the_library_path():
    rng = np.random.default_rng(2)
    R = Rotation.random(50, random_state=rng).as_matrix() + rng.normal(0, 1e-4, (50, 3, 3))
    assert np.array_equal(np.array([quat_of_rotation(r) for r in R]), quat_from_matrix(R))
    for bad in (np.diag([1.0, 1.0, -1.0]), np.full((3, 3), np.nan)):  # a reflection; no matrix at all
        with pytest.raises(Exception) as library:
            quat_from_matrix(bad)
        with pytest.raises(type(library.value)):
            quat_of_rotation(bad)
    T = np.eye(4)
    T[:3, :3] = R[0]
    assert np.array_equal(quat_of_rows(T.tolist()), quat_from_matrix(R[0]))


def test_pose_from_pybullet_is_its_rotation_beside_the_position():
    client = pb.connect(pb.DIRECT)
    try:
        q = Rotation.from_rotvec([0.3, -0.2, 1.1]).as_quat().tolist()
        T = pose_from_pybullet((0.1, -0.2, 0.3), q, client)
        R = np.reshape(pb.getMatrixFromQuaternion(q, physicsClientId=client), (3, 3))
    finally:
        pb.disconnect(client)
    assert T.shape == (4, 4) and T.dtype == np.float64
    assert np.array_equal(T[:3, :3], R) and np.array_equal(T[:3, 3], [0.1, -0.2, 0.3])
    assert np.array_equal(T[3], [0, 0, 0, 1])
    assert np.abs(T[:3, :3] - Rotation.from_quat(q).as_matrix()).max() < 1e-12
