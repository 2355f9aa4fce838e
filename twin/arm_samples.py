"""One arm's samples while a scenario is performed: the commanded jaw-pivot path with the operator's
tremor, solved into joints by inverse kinematics; and the recorded quantities of an arm's joints."""

from __future__ import annotations

import numpy as np

from ringseg.core.model import ArmTrace
from ringseg.core.rotations import continuous_quaternions, quat_from_matrix
from twin import motion as mo
from twin.ik import ik
from twin.kinematics import fk
from twin.operators import Operator

#: Sample rate of performed executions (Hz).
RATE_HZ = 100.0


class ArmSamples:
    """One arm's commanded samples so far (jaw-pivot positions, rotations, jaw angles at ``RATE_HZ``,
    board frame) and its inverse-kinematics state (the joints solved so far)."""

    def __init__(self, name: str, T_rcm: np.ndarray, start: mo.ArmState, op: Operator, rng: np.random.Generator):
        self.name, self.T_rcm, self.T_inv = name, T_rcm, np.linalg.inv(T_rcm)
        self.state = start
        self.p: list[np.ndarray] = [start.p[None]]
        self.R: list[np.ndarray] = [start.R[None]]
        self.jaw: list[np.ndarray] = [np.array([start.jaw])]
        self.q: list[np.ndarray] = []
        self.tremor = mo.tremor(int(4000 * RATE_HZ / 10), RATE_HZ, op, rng)
        self.k = 0  # samples so far (excluding sample 0)
        self.q_last = None
        self.q.append(self._solve(start.p[None], start.R[None], 0))

    def _solve(self, p: np.ndarray, R: np.ndarray, k0: int) -> np.ndarray:
        n = len(p)
        idx = np.arange(k0, k0 + n) % len(self.tremor)
        T = np.zeros((n, 4, 4))
        T[:, :3, :3] = R
        T[:, :3, 3] = p + self.tremor[idx]
        T[:, 3, 3] = 1.0
        local = self.T_inv[None] @ T
        q = ik(local, q_ref=self.q_last, where=f"{self.name} at t={k0 / RATE_HZ:.2f} s")
        self.q_last = q[-1]
        return q

    def append(self, m: mo.Motion) -> np.ndarray:
        q = self._solve(m.p, m.R, self.k + 1)
        self.p.append(m.p)
        self.R.append(m.R)
        self.jaw.append(m.jaw)
        self.q.append(q)
        self.k += len(m)
        self.state = m.end
        return q

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.concatenate(self.q), np.concatenate(self.jaw)


def arm_trace(name: str, q: np.ndarray, jaw: np.ndarray, board_from_rcm: np.ndarray) -> ArmTrace:
    """An arm's recorded quantities from joints (n, 6) and jaw (n,): ``local`` = FK(q) (RCM frame),
    ``position/orientation`` = board_from_rcm * FK(q) (the board frame), quaternions sign-continuous."""
    local = fk(q)
    board = np.asarray(board_from_rcm, dtype=float)[None] @ local
    return ArmTrace(name=name, joints=q, jaw=np.asarray(jaw, dtype=float), position=board[:, :3, 3],
                    orientation=continuous_quaternions(quat_from_matrix(board[:, :3, :3])),
                    local_position=local[:, :3, 3],
                    local_orientation=continuous_quaternions(quat_from_matrix(local[:, :3, :3])))
