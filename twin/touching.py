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
from twin.motion import ArmState, min_jerk, samples, synthesize, tool_rotation
from twin.noise import perturb_poses


def touching_trace(scene: Scene, arm: str, points: Sequence[np.ndarray], rate: float = 100.0,
                   move_s: float = 1.5, hold_s: float = 1.0, lift_m: float = 0.02,
                   noise_beta: float | None = None, joint_noise: float = 0.0, drift_at_touch: bool = False,
                   seed: int = 0) -> tuple[Trace, list[tuple[float, float]]]:
    """``arm`` of ``scene`` touches ``points`` (board frame, m) in turn with its jaw tip: from
    ``lift_m`` above each, down, still for ``hold_s``, up, over to the next (each move ``move_s``),
    jaws closed, one orientation throughout. ``noise_beta``: the twin's sensor noise
    (:func:`twin.noise.perturb_poses`, the slow operator-like drift of Test B) on the poses before IK.
    The drift is the operator's (the paper's human-like variability): it fades out as the tip descends
    onto the point it aims at, and while the tip rests on the point the contact holds it there, so the
    drift only turns the tool about its tip (:func:`hold_tip_in_contact`). ``drift_at_touch``: keep
    the drift on the tip through the touches too, as a slow measurement drift the touch cannot see
    (the worst case for calibration). ``joint_noise``: white encoder noise on the recorded joints, its standard deviation in rad (and in
    mm for the insertion, so 1e-3 is 1 mrad and 1 um). Returns the trace (joints, RCM-frame and
    board-frame poses, ``rate`` Hz) and each touch's (start, end) span in s."""
    T_rcm = np.asarray(scene.board_from_rcm[arm], dtype=float)
    pts = [np.asarray(p, dtype=float) for p in points]
    R = tool_rotation(T_rcm, np.mean(pts, axis=0))
    offset = R[:, 2] * TIP_OFFSET_M   # the pivot sits this far behind the tip
    up = np.array([0.0, 0.0, lift_m])
    start = ArmState(pts[0] + up - offset, R, JAW_CLOSED_RAD / 2)
    subs, spans, downs, t = [], [], [], 0.5
    here = pts[0] + up
    for k, p in enumerate(pts):
        if k:
            subs.append((t, move_s, (p + up) - here))
            t += move_s
        subs.append((t, move_s, -up))
        downs.append(t)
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
        clean = Tb
        Tb, jaw = perturb_poses(Tb, jaw, rate, noise_beta, np.random.default_rng(seed))
        if not drift_at_touch:
            t_s = np.arange(1, n + 1) / rate   # synthesize's sample times
            contact = sum(min_jerk((t_s - d) / move_s) - min_jerk((t_s - d - move_s - hold_s) / move_s) for d in downs)
            Tb = hold_tip_in_contact(clean, Tb, contact)
    q = ik(np.linalg.inv(T_rcm)[None] @ Tb, where=arm)
    if joint_noise:
        scale = np.array([1.0, 1.0, 1e-3, 1.0, 1.0, 1.0]) * joint_noise
        q = q + np.random.default_rng(seed + 1).normal(size=q.shape) * scale
    time = np.arange(n) / rate
    src = Provenance(path="<touching execution>", format="memory", rates_hz={"twin": rate},
                     missing=tuple(f"{a}: arm absent" for a in ("PSM1", "PSM2") if a != arm))
    return Trace(time=time, arms={arm: arm_trace(arm, q, jaw, T_rcm)}, source=src), spans


def hold_tip_in_contact(clean: np.ndarray, noisy: np.ndarray, contact: np.ndarray) -> np.ndarray:
    """Jaw-pivot poses (n, 4, 4) with ``noisy``'s rotations whose jaw tips are ``contact`` (n,) of the
    way (0 free, 1 in contact) from ``noisy``'s tip to ``clean``'s: in contact the tip stays on the
    point and the drift turns the tool about it."""
    def tips(T: np.ndarray) -> np.ndarray:
        return T[:, :3, 3] + T[:, :3, 2] * TIP_OFFSET_M

    out = np.array(noisy, dtype=float, copy=True)
    out[:, :3, 3] -= np.asarray(contact, dtype=float)[:, None] * (tips(noisy) - tips(clean))
    return out
