"""Single-pose conversions for the twin's per-sample loops, equal bit for bit to the library's.

:func:`ringseg.core.rotations.quat_from_matrix` (scipy's ``Rotation.from_matrix``) costs ~0.2 ms a
call in its checks and array handling, more than the rest of a replayed sample. For one orthonormal
matrix :func:`quat_of_rotation` computes the same quaternion with the same floating-point operations
in the same order (Markley's method: the largest of the trace and the diagonal picks the formula, then
the quaternion is normalised) in plain Python floats; any other matrix goes to ``quat_from_matrix``.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb

from ringseg.core.rotations import quat_from_matrix

#: Rows orthonormal within these (Gram matrix off-diagonal, diagonal), well inside scipy's own test
#: (1e-12 absolute, 1e-5 relative), so both take the matrix as it is (no SVD).
_OFF_DIAGONAL, _DIAGONAL = 1e-13, 1e-6


def quat_of_rotation(R: np.ndarray) -> list[float]:
    """(x, y, z, w) of a (3, 3) rotation matrix: ``list(quat_from_matrix(R))`` exactly, faster."""
    return quat_of_rows(np.asarray(R, dtype=float).tolist())


def quat_of_rows(m: list[list[float]]) -> list[float]:
    """:func:`quat_of_rotation` of the rotation held by the first three columns of the first three rows
    ``m`` (Python floats, e.g. a (4, 4) pose's ``tolist()``)."""
    (a, b, c, *_), (d, e, f, *_), (g, h, i, *_) = m[:3]
    o1, o2, o3 = a * d + b * e + c * f, a * g + b * h + c * i, d * g + e * h + f * i
    n1, n2, n3 = a * a + b * b + c * c, d * d + e * e + f * f, g * g + h * h + i * i
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if not (abs(o1) <= _OFF_DIAGONAL and abs(o2) <= _OFF_DIAGONAL and abs(o3) <= _OFF_DIAGONAL
            and abs(n1 - 1.0) <= _DIAGONAL and abs(n2 - 1.0) <= _DIAGONAL and abs(n3 - 1.0) <= _DIAGONAL
            and det > 0.5):
        return [float(v) for v in quat_from_matrix(np.array([row[:3] for row in m[:3]], dtype=float))]
    trace = a + e + i
    choice, best = 0, a
    if e > best:
        choice, best = 1, e
    if i > best:
        choice, best = 2, i
    if trace > best:
        choice = 3
    if choice == 3:
        q = [h - f, c - g, d - b, 1 + trace]
    else:
        q = [0.0, 0.0, 0.0, 0.0]
        x = choice
        y = (x + 1) % 3
        z = (y + 1) % 3
        q[x] = 1 - trace + 2 * m[x][x]
        q[y] = m[y][x] + m[x][y]
        q[z] = m[z][x] + m[x][z]
        q[3] = m[z][y] - m[y][z]
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return [q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm]


def pose_from_pybullet(position, quaternion, client: int) -> np.ndarray:
    """(4, 4) pose of a PyBullet position (3,) and quaternion (x, y, z, w): PyBullet's rotation matrix
    (``getMatrixFromQuaternion``, row-major) beside the position."""
    r = pb.getMatrixFromQuaternion(quaternion, physicsClientId=client)
    x, y, z = position
    return np.array(((r[0], r[1], r[2], x), (r[3], r[4], r[5], y), (r[6], r[7], r[8], z), (0.0, 0.0, 0.0, 1.0)))
