"""Rotation helpers shared by every stage (thin wrappers over ``scipy.spatial.transform.Rotation``).

Quaternions are (x, y, z, w). Arrays are vectorised over a leading sample axis.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def continuous_quaternions(q: np.ndarray) -> np.ndarray:
    """Flip quaternion signs so consecutive samples have a non-negative dot product: (n, 4) -> (n, 4).

    q and -q are the same rotation; sign flips create fake peaks in derivatives.
    """
    q = np.array(q, dtype=float, copy=True)
    if len(q) < 2:
        return q
    dots = np.einsum("ij,ij->i", q[1:], q[:-1])
    flips = np.concatenate([[False], dots < 0])
    sign = np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)
    q *= sign[:, None]  # in place on the copy: a long recording's quaternions are not held three times
    return q


def canonical_quaternions(q: np.ndarray) -> np.ndarray:
    """Signs made continuous, then the whole trace's sign fixed: (n, 4) -> (n, 4).

    Continuity alone leaves the trace's overall sign to whatever its first sample had, and a
    matrix -> quaternion conversion picks that sign from the largest component, which noise can
    swap when two components are close (|x| ~ |y| ~ 0.7 for a tool pointing down): the same motion
    then gives features of opposite sign in two recordings. The trace is flipped so that its mean
    quaternion has w > 0 (ties broken by x, then y, then z), the usual canonical form applied to the
    trace as a whole. A trace whose mean rotation is 180 degrees from the identity stays ambiguous.
    """
    q = continuous_quaternions(q)
    if not len(q):
        return q
    mean = q.mean(axis=0)[[3, 0, 1, 2]]
    nonzero = np.flatnonzero(np.abs(mean) > 1e-12)
    if len(nonzero) and mean[nonzero[0]] < 0:
        q = -q
    return q


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 4) quaternions (x, y, z, w)."""
    R = np.asarray(R, dtype=float)
    return Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat().reshape(R.shape[:-2] + (4,))


def matrix_from_quat(q: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions (x, y, z, w) -> (..., 3, 3) rotation matrices."""
    q = np.asarray(q, dtype=float)
    return Rotation.from_quat(q.reshape(-1, 4)).as_matrix().reshape(q.shape[:-1] + (3, 3))


def pose_matrix(position: np.ndarray, quaternion: np.ndarray) -> np.ndarray:
    """(..., 3) positions and (..., 4) quaternions -> (..., 4, 4) homogeneous transforms."""
    position = np.asarray(position, dtype=float)
    T = np.zeros(position.shape[:-1] + (4, 4))
    T[..., :3, :3] = matrix_from_quat(quaternion)
    T[..., :3, 3] = position
    T[..., 3, 3] = 1.0
    return T


def rotation_angle_between(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """Angle (rad) of the rotation taking Ra to Rb, for (..., 3, 3) arrays."""
    Rrel = np.einsum("...ji,...jk->...ik", Ra, Rb)
    c = (np.trace(Rrel, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arccos(np.clip(c, -1.0, 1.0))
