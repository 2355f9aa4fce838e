"""Forward kinematics of a Classic PSM with a Large Needle Driver (modified DH, Craig), in numpy.

Facts from ``../shared/reference/dvrk.md``. Vectorised over samples: ``q`` is (n, 6) or (6,).
Poses are relative to the arm's remote centre of motion (RCM), positions in metres, at the jaw
pivot (what ``local/measured_cp`` reports).
"""

from __future__ import annotations

import numpy as np

#: (alpha, a, d, theta offset, prismatic) per joint: yaw, pitch, insertion, roll, wrist_pitch, wrist_yaw.
DH_CLASSIC_LND: tuple[tuple[float, float, float, float, bool], ...] = (
    (np.pi / 2, 0.0, 0.0, np.pi / 2, False),
    (-np.pi / 2, 0.0, 0.0, -np.pi / 2, False),
    (np.pi / 2, 0.0, -0.4318, 0.0, True),
    (0.0, 0.0, 0.4162, 0.0, False),
    (-np.pi / 2, 0.0, 0.0, -np.pi / 2, False),
    (-np.pi / 2, 0.0091, 0.0, -np.pi / 2, False),
)

#: Constant rotation from the last DH frame to the reported tool frame (z along the jaws).
TOOL_ROTATION = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])

#: Distance from the jaw pivot to the jaw tip along the tool z axis (m).
TIP_OFFSET_M = 0.0102

#: Joint limits (lower, upper) in JOINT_NAMES order; insertion in m.
JOINT_LIMITS = np.array([[-1.588, 1.588], [-0.925, 0.925], [0.0, 0.240],
                         [-4.538, 4.538], [-1.396, 1.396], [-1.396, 1.396]])

#: Jaw (total opening angle) limits in rad.
JAW_LIMITS = (-0.698, 1.396)


def _mdh(alpha: float, a: float, theta: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(n, 4, 4) RotX(alpha) TransX(a) RotZ(theta) TransZ(d)."""
    n = theta.shape[0]
    ca, sa = np.cos(alpha), np.sin(alpha)
    ct, st = np.cos(theta), np.sin(theta)
    T = np.zeros((n, 4, 4))
    T[:, 0, 0], T[:, 0, 1], T[:, 0, 3] = ct, -st, a
    T[:, 1, 0], T[:, 1, 1], T[:, 1, 2], T[:, 1, 3] = st * ca, ct * ca, -sa, -sa * d
    T[:, 2, 0], T[:, 2, 1], T[:, 2, 2], T[:, 2, 3] = st * sa, ct * sa, ca, ca * d
    T[:, 3, 3] = 1.0
    return T


def fk(q: np.ndarray, dh: tuple = DH_CLASSIC_LND) -> np.ndarray:
    """Jaw-pivot pose(s) relative to the RCM: (n, 4, 4) for q (n, 6), or (4, 4) for q (6,)."""
    q = np.asarray(q, dtype=float)
    single = q.ndim == 1
    Q = np.atleast_2d(q)
    if Q.shape[1] != 6:
        raise ValueError(f"expected joint values of shape (n, 6), got {q.shape}")
    T = np.broadcast_to(np.eye(4), (Q.shape[0], 4, 4)).copy()
    for j, (alpha, a, d, off, prismatic) in enumerate(dh):
        theta = np.full(Q.shape[0], off) if prismatic else Q[:, j] + off
        dd = Q[:, j] + d if prismatic else np.full(Q.shape[0], d)
        T = T @ _mdh(alpha, a, theta, dd)
    T[:, :3, :3] = T[:, :3, :3] @ TOOL_ROTATION
    return T[0] if single else T


def tip_from_pivot(T: np.ndarray) -> np.ndarray:
    """Jaw-tip pose(s) from jaw-pivot pose(s): TIP_OFFSET_M further along the tool z axis."""
    off = np.eye(4)
    off[2, 3] = TIP_OFFSET_M
    return T @ off


def drawn_joints(q: np.ndarray, jaw: np.ndarray | float | None, clamp: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The joint values the twin draws: ``q`` (..., 6) clamped to JOINT_LIMITS when ``clamp``, and the
    half jaw angle (...) each jaw link turns by (rad): the total opening clamped to [0, max], a missing
    (None) or non-finite jaw drawn closed."""
    q = np.asarray(q, dtype=float)
    qc = np.clip(q, JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1]) if clamp else q
    if jaw is None:
        theta = np.zeros(q.shape[:-1])
    else:
        j = np.asarray(jaw, dtype=float)
        theta = np.clip(np.where(np.isfinite(j), j, 0.0), 0.0, JAW_LIMITS[1])
    return qc, theta / 2
