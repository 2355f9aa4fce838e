"""A scripted touching execution: one arm's jaw tip goes to points of the scene and rests on each
(the recording ``ringseg calibrate`` needs), made with the twin's motion profiles and IK."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ringseg.core.model import JAW_CLOSED_RAD, Provenance, Trace
from ringseg.io.scene import Scene
from twin.execute import arm_trace
from twin.ik import ik
from twin.kinematics import TIP_OFFSET_M
from twin.motion import ArmState, samples, synthesize, tool_rotation
from twin.noise import perturb_poses


def touching_trace(scene: Scene, arm: str, points: Sequence[np.ndarray], rate: float = 100.0,
                   move_s: float = 1.5, hold_s: float = 1.0, lift_m: float = 0.02,
                   noise_beta: float | None = None, joint_noise: float = 0.0,
                   seed: int = 0) -> tuple[Trace, list[tuple[float, float]]]:
    """``arm`` of ``scene`` touches ``points`` (board frame, m) in turn with its jaw tip: from
    ``lift_m`` above each, down, still for ``hold_s``, up, over to the next (each move ``move_s``),
    jaws closed, one orientation throughout. ``noise_beta``: the twin's sensor noise
    (:func:`twin.noise.perturb_poses`, the slow operator-like drift of Test B) on the poses before IK;
    ``joint_noise``: white encoder noise on the recorded joints, its standard deviation in rad (and in
    mm for the insertion, so 1e-3 is 1 mrad and 1 um). Returns the trace (joints, RCM-frame and
    board-frame poses, ``rate`` Hz) and each touch's (start, end) span in s."""
    T_rcm = np.asarray(scene.board_from_rcm[arm], dtype=float)
    pts = [np.asarray(p, dtype=float) for p in points]
    R = tool_rotation(T_rcm, np.mean(pts, axis=0))
    offset = R[:, 2] * TIP_OFFSET_M   # the pivot sits this far behind the tip
    up = np.array([0.0, 0.0, lift_m])
    start = ArmState(pts[0] + up - offset, R, JAW_CLOSED_RAD / 2)
    m, h = samples(move_s, rate), samples(hold_s, rate)
    subs, spans, t = [], [], 0.5
    here = pts[0] + up
    for k, p in enumerate(pts):
        if k:
            subs.append((t, move_s, (p + up) - here))
            t += move_s
        subs.append((t, move_s, -up))
        t += move_s
        spans.append((t + 0.1, t + hold_s - 0.1))
        t += hold_s
        subs.append((t, move_s, up))
        t += move_s
        here = p + up
    n = samples(t + 0.5, rate)
    mo = synthesize(n, rate, start, subs, [], [])
    Tb = np.tile(np.eye(4), (n, 1, 1))
    Tb[:, :3, :3], Tb[:, :3, 3] = mo.R, mo.p
    jaw = mo.jaw
    if noise_beta is not None:
        Tb, jaw = perturb_poses(Tb, jaw, rate, noise_beta, np.random.default_rng(seed))
    q = ik(np.linalg.inv(T_rcm)[None] @ Tb, where=arm)
    if joint_noise:
        scale = np.array([1.0, 1.0, 1e-3, 1.0, 1.0, 1.0]) * joint_noise
        q = q + np.random.default_rng(seed + 1).normal(size=q.shape) * scale
    time = np.arange(n) / rate
    src = Provenance(path="<touching execution>", format="memory", rates_hz={"twin": rate},
                     missing=tuple(f"{a}: arm absent" for a in ("PSM1", "PSM2") if a != arm))
    return Trace(time=time, arms={arm: arm_trace(arm, q, jaw, T_rcm)}, source=src), spans
