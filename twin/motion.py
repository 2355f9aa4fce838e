"""Human-like Cartesian motion of one PSM's jaw pivot, in the board frame.

A movement is a superposition of minimum-jerk sub-movements (Flash and Hogan 1985; overlapping
sub-movements give the smooth, slightly curved paths people make): a transport to a via point
above the goal, an approach (descent) that starts before the transport ends, sometimes a small
corrective sub-movement at the end. Orientation turns along a minimum-jerk slerp; the jaw opens
and closes along minimum-jerk profiles. The action builders (:func:`move_to`, :func:`grasp`,
:func:`extract`, :func:`release`, :func:`hold`) turn one planned action into samples at a fixed
rate, lasting exactly the duration the operator profile draws.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from twin.kinematics import fk
from twin.operators import Operator

#: Jaw angle while holding a ring (rad): not 0, the ring is between the jaws (the paper's footnote).
JAW_HOLD_RAD = 0.22


@dataclass(frozen=True)
class ArmState:
    """Jaw-pivot pose in the board frame: position p (3,) m, rotation R (3, 3), jaw angle (rad)."""

    p: np.ndarray
    R: np.ndarray
    jaw: float


@dataclass(frozen=True)
class Motion:
    """Samples of one arm over one segment (n samples after its start): p (n, 3), R (n, 3, 3), jaw (n,)."""

    p: np.ndarray
    R: np.ndarray
    jaw: np.ndarray

    @property
    def end(self) -> ArmState:
        return ArmState(self.p[-1].copy(), self.R[-1].copy(), float(self.jaw[-1]))

    def __len__(self) -> int:
        return len(self.jaw)


def min_jerk(s: np.ndarray) -> np.ndarray:
    """Minimum-jerk position profile 10 s^3 - 15 s^4 + 6 s^5 on s clipped to [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return np.clip(s ** 3 * (10.0 - 15.0 * s + 6.0 * s * s), 0.0, 1.0)


def _ramp(t: np.ndarray, t0: float, dur: float) -> np.ndarray:
    return min_jerk((t - t0) / max(dur, 1e-9))


def synthesize(n: int, rate: float, start: ArmState, subs: list[tuple[float, float, np.ndarray]],
               turns: list[tuple[float, float, np.ndarray]], jaws: list[tuple[float, float, float]]) -> Motion:
    """Samples at t = 1/rate .. n/rate after ``start``.

    Args:
        subs: position sub-movements (t0 s, duration s, displacement (3,) m), superposed.
        turns: orientation changes (t0, duration, goal rotation (3, 3)), applied in order.
        jaws: jaw changes (t0, duration, goal angle rad), applied in order.
    """
    t = np.arange(1, n + 1) / rate
    p = np.tile(np.asarray(start.p, dtype=float), (n, 1))
    for t0, dur, dp in subs:
        p += _ramp(t, t0, dur)[:, None] * np.asarray(dp, dtype=float)[None, :]
    R = np.tile(np.asarray(start.R, dtype=float), (n, 1, 1))
    current = np.asarray(start.R, dtype=float)
    for t0, dur, goal in turns:
        s = _ramp(t, t0, dur)
        slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([current, goal])))
        active = t > t0
        R[active] = slerp(s[active]).as_matrix()
        current = np.asarray(goal, dtype=float)
    jaw = np.full(n, float(start.jaw))
    level = float(start.jaw)
    for t0, dur, goal in jaws:
        s = _ramp(t, t0, dur)
        active = t > t0
        jaw[active] = level + (goal - level) * s[active]
        level = goal
    return Motion(p, R, jaw)


def samples(duration: float, rate: float) -> int:
    """Number of samples of a segment lasting ``duration`` s (at least 2)."""
    return max(2, int(round(duration * rate)))


def tool_rotation(board_from_rcm: np.ndarray, point: np.ndarray, bend: float = 0.5,
                  extra: np.ndarray | None = None) -> np.ndarray:
    """A natural grasping orientation (board frame) of the jaws at ``point`` (board frame, m).

    The jaws point between the shaft direction (RCM -> point) and straight down, ``bend`` of the way
    down; the roll is that of a straight wrist turned by the smallest rotation. ``extra`` is a
    small rotation vector (rad) added on top (operator variability).
    """
    Tinv = np.linalg.inv(board_from_rcm)
    local = Tinv[:3, :3] @ np.asarray(point, dtype=float) + Tinv[:3, 3]
    u = local / np.linalg.norm(local)
    q1, q2 = np.arctan2(u[0], -u[2]), -np.arcsin(np.clip(u[1], -1, 1))
    R_straight = board_from_rcm[:3, :3] @ fk(np.array([q1, q2, 0.1, 0.0, 0.0, 0.0]))[:3, :3]
    z0 = R_straight[:, 2]
    down = np.array([0.0, 0.0, -1.0])
    z1 = (1 - bend) * z0 + bend * down
    z1 /= np.linalg.norm(z1)
    axis = np.cross(z0, z1)
    ang = np.arctan2(np.linalg.norm(axis), float(np.dot(z0, z1)))
    rot = Rotation.from_rotvec(axis / max(np.linalg.norm(axis), 1e-12) * ang)
    if extra is not None:
        rot = Rotation.from_rotvec(extra) * rot
    return (rot * Rotation.from_matrix(R_straight)).as_matrix()


def move_to(start: ArmState, goal: np.ndarray, goal_R: np.ndarray, duration: float, rate: float,
            op: Operator, rng: np.random.Generator, approach_m: float = 0.0, lift_m: float = 0.0,
            jaw_goal: float | None = None, pause: float = 0.0) -> Motion:
    """A transport from ``start`` to ``goal`` (board frame, m) lasting ``duration`` s.

    ``lift_m``: rise first (leaving a peg or the base); ``approach_m``: arrive from that height
    above the goal (a via point above rings and pegs). Starts still for ``pause`` s; may end
    with a corrective sub-movement; the jaw moves to ``jaw_goal`` during the move (operator timing).
    """
    n = samples(duration, rate)
    T = n / rate
    t0 = min(pause, 0.6 * T)
    move_T = T - t0
    goal = np.asarray(goal, dtype=float)
    p0 = np.asarray(start.p, dtype=float)
    via_hi = goal + np.array([0.0, 0.0, approach_m])
    subs: list[tuple[float, float, np.ndarray]] = []
    correct = rng.random() < op.correction_p
    main_T = move_T * (0.82 if correct else 1.0)
    err = np.zeros(3)
    if correct:
        err = rng.normal(0.0, op.correction_m, 3) * np.array([1.0, 1.0, 0.4])
    t = t0
    if lift_m > 0:
        subs.append((t, 0.35 * main_T, np.array([0.0, 0.0, lift_m])))
        t += 0.2 * main_T
    end_transport = t0 + (0.75 if approach_m > 0 else 1.0) * main_T
    start_hi = p0 + np.array([0.0, 0.0, lift_m])
    d = via_hi - start_hi
    subs.append((t, end_transport - t, d + (err if approach_m == 0 else 0.0)))
    dist = float(np.linalg.norm(d))
    if dist > 1e-4:  # bell-shaped lateral deviation: out and back
        side = np.cross(d / dist, [0.0, 0.0, 1.0])
        if np.linalg.norm(side) < 1e-6:
            side = np.array([1.0, 0.0, 0.0])
        side = side / np.linalg.norm(side) * op.curvature * dist * rng.normal(1.0, 0.3) * rng.choice([-1, 1])
        half = (end_transport - t) / 2
        subs += [(t, half, side), (t + half, half, -side)]
    if approach_m > 0:
        a0 = t0 + 0.55 * main_T
        subs.append((a0, t0 + main_T - a0, goal - via_hi + err))
    if correct:
        subs.append((t0 + main_T - 0.05 * move_T, T - (t0 + main_T - 0.05 * move_T), -err))
    turns = [(t0, 0.9 * move_T, np.asarray(goal_R, dtype=float))]
    jaws = []
    if jaw_goal is not None:
        js = t0 + op.jaw_lead * 0.8 * move_T
        jaws.append((js, min(op.jaw_s * 1.5, T - js), jaw_goal))
    return synthesize(n, rate, start, subs, turns, jaws)


def grasp(start: ArmState, goal: np.ndarray, duration: float, rate: float, op: Operator,
          rng: np.random.Generator, goal_R: np.ndarray | None = None, pause: float = 0.0) -> Motion:
    """Close the jaw on a ring at ``goal`` (a short final approach first, then the closing)."""
    n = samples(duration, rate)
    T = n / rate
    t0 = min(pause, 0.6 * T)
    close_T = min(op.jaw_s * rng.uniform(0.8, 1.2), 0.5 * (T - t0))
    reach_T = T - t0 - close_T
    subs = [(t0, reach_T, np.asarray(goal, dtype=float) - start.p)]
    turns = [(t0, reach_T, goal_R)] if goal_R is not None else []
    return synthesize(n, rate, start, subs, turns, [(T - close_T, close_T * 0.98, JAW_HOLD_RAD)])


def extract(start: ArmState, lift_m: float, duration: float, rate: float, op: Operator,
            rng: np.random.Generator, pause: float = 0.0) -> Motion:
    """Lift a held ring straight up off its peg by ``lift_m``."""
    n = samples(duration, rate)
    T = n / rate
    t0 = min(pause, 0.6 * T)
    wobble = rng.normal(0.0, 0.3 * op.correction_m, 3) * np.array([1.0, 1.0, 0.0])
    return synthesize(n, rate, start, [(t0, T - t0, np.array([0.0, 0.0, lift_m]) + wobble)], [], [])


def release(start: ArmState, duration: float, rate: float, op: Operator, rng: np.random.Generator,
            retract: np.ndarray | None = None, pause: float = 0.0) -> Motion:
    """Open the jaw (to the operator's opening), then retract by ``retract`` (m) if given."""
    n = samples(duration, rate)
    T = n / rate
    t0 = min(pause, 0.6 * T)
    open_T = min(op.jaw_s * rng.uniform(0.8, 1.2), 0.6 * (T - t0))
    subs = []
    if retract is not None:
        subs.append((t0 + 0.6 * open_T, T - t0 - 0.6 * open_T, np.asarray(retract, dtype=float)))
    return synthesize(n, rate, start, subs, [], [(t0, open_T, op.jaw_open * rng.uniform(0.9, 1.05))])


def hold(start: ArmState, n: int, rate: float, goal: np.ndarray | None = None, t0: float = 0.0,
         dur: float | None = None) -> Motion:
    """The idle arm: keep still, or drift to ``goal`` (m) between t0 and t0 + dur (s)."""
    subs = []
    if goal is not None:
        dur = dur if dur is not None else n / rate - t0
        subs.append((t0, dur, np.asarray(goal, dtype=float) - start.p))
    return synthesize(n, rate, start, subs, [], [])


def tremor(n: int, rate: float, op: Operator, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) physiological tremor (m): narrow-band around the operator's frequency, slowly modulated."""
    t = np.arange(n) / rate
    out = np.zeros((n, 3))
    for k in range(3):
        for _ in range(3):
            f = op.tremor_hz * rng.uniform(0.85, 1.15)
            out[:, k] += np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
        env = 0.6 + 0.4 * np.sin(2 * np.pi * rng.uniform(0.05, 0.2) * t + rng.uniform(0, 2 * np.pi))
        out[:, k] *= env * op.tremor_m / np.sqrt(3.0)
    return out
