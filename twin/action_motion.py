"""The motions of one action of a plan, made from the twin world's state as a person would: where to
take a ring, where to bring it, the operator's durations and wrist poses (:mod:`twin.motion` builds
the paths). Also the slip of ``fallen``: the gripper loosening in the middle of a move to a peg."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ringseg.io.scene import Scene
from twin import motion as mo
from twin.arm_samples import RATE_HZ, ArmSamples
from twin.execution import ExecutionError
from twin.operators import Operator
from twin.planner import Action
from twin.world import World

#: Hand-over point: ring centre above the board centre (m).
CENTER_Z = 0.032
#: Ring centre above a peg tip when it is let go (m), and extraction lift (m).
DROP_ABOVE_TIP = 0.006
EXTRACT_LIFT = 0.03


class ActionMotions:
    """Makes the motions of actions for the arms of a run (their current states) from the world.

    Attributes:
        base_rings: the rings that started on the base (no lift over a peg when first taken).
    """

    def __init__(self, scene: Scene, op: Operator, rng: np.random.Generator, world: World,
                 arms: Mapping[str, ArmSamples]):
        self.scene, self.op, self.rng, self.world, self.arms = scene, op, rng, world, arms
        self.base_rings = {r for r, w in scene.layout.items() if not isinstance(w, str)}

    def ring(self, ring: str) -> tuple[np.ndarray, str]:
        """(4, 4) pose and status of ``ring`` in the world."""
        return self.world.ring_states()[ring]

    def offset(self, arm: str, ring: str) -> np.ndarray:
        """Ring centre in the jaw-pivot frame of ``arm`` (m), from the world."""
        T_ring, _ = self.ring(ring)
        return (np.linalg.inv(self.world.jaw_pivot_pose(arm)) @ T_ring)[:3, 3]

    def _toward(self, arm: str, point: np.ndarray) -> np.ndarray:
        d = self.arms[arm].T_rcm[:2, 3] - point[:2]
        return np.append(d / max(np.linalg.norm(d), 1e-9), 0.0)

    def _grasp_point(self, arm: str, centre: np.ndarray, lift: float = 0.008) -> np.ndarray:
        """Where the jaw pivot takes a ring: on the arm's side of the ring, clear of the peg through it."""
        d = self._toward(arm, centre)
        pegs = np.array([p[:2] for p in self.scene.pegs.values()])
        for ang in (0.0, 0.6, -0.6, 1.2, -1.2):
            c, s_ = np.cos(ang), np.sin(ang)
            g = centre + 0.6 * self.scene.ring_radius * np.array([c * d[0] - s_ * d[1], s_ * d[0] + c * d[1], 0.0])
            if np.min(np.linalg.norm(pegs - g[:2], axis=1)) > self.scene.peg_radius + 0.004:
                break
        return g + np.array([0.0, 0.0, lift])

    def _rot(self, arm: str, point: np.ndarray, bend: float = 0.5) -> np.ndarray:
        return mo.tool_rotation(self.arms[arm].T_rcm, point, bend, extra=self.rng.normal(0, self.op.wrist_sd, 3))

    def motion(self, act: Action, prev: Action | None) -> tuple[mo.Motion, dict[str, mo.Motion] | None]:
        """The acting arm's motion for ``act`` and, for a hand-over, the receiving arm's."""
        arm, op, rng, rate = self.arms[act.arm], self.op, self.rng, RATE_HZ
        s = arm.state
        if act.action == "move_ring":
            T_ring, _ = self.ring(act.ring)
            g = self._grasp_point(act.arm, T_ring[:3, 3])
            pause, dur = op.timing("move_ring", float(np.linalg.norm(g - s.p)), rng)
            return mo.move_to(s, g, self._rot(act.arm, g), dur, rate, op, rng, approach_m=0.02,
                              jaw_goal=None if s.jaw > 0.6 else op.jaw_open, pause=pause), None
        if act.action == "grasp":
            T_ring, status = self.ring(act.ring)
            pause, dur = op.timing("grasp", 0.0, rng)
            if status.startswith("held:"):  # hand-over at the centre
                g = self._grasp_point(act.arm, T_ring[:3, 3], lift=0.004)
                dur += 0.3
                return mo.grasp(s, g, dur, rate, op, rng, goal_R=self._rot(act.arm, g, 0.3), pause=pause), None
            return mo.grasp(s, s.p + rng.normal(0, 0.0005, 3), dur, rate, op, rng, pause=pause), None
        if act.action == "extract":
            pause, dur = op.timing("extract", 0.0, rng)
            return mo.extract(s, EXTRACT_LIFT, dur, rate, op, rng, pause=pause), None
        if act.action in ("move_center", "move_peg"):
            off = self.offset(act.arm, act.ring)
            if act.action == "move_center":
                X = np.array([0.0, 0.0, CENTER_Z]) + rng.normal(0, 0.002, 3)
                approach = 0.0
            else:
                X = self.scene.peg_tip(act.peg) + np.array([0.0, 0.0, DROP_ABOVE_TIP])
                approach = 0.015
            R_goal = self._rot(act.arm, X, 0.3 if act.action == "move_center" else 0.5)
            goal = X - R_goal @ off
            lift = 0.03 if (prev is not None and prev.action == "grasp" and prev.ring == act.ring
                            and prev.arm == act.arm and self._was_on_base(act.ring)) else 0.0
            pause, dur = op.timing(act.action, float(np.linalg.norm(goal - s.p)) + lift, rng)
            m = mo.move_to(s, goal, R_goal, dur, rate, op, rng, approach_m=approach, lift_m=lift, pause=pause)
            if act.action != "move_center":
                return m, None
            # the receiving arm comes to wait near the centre, jaw open, while the ring is brought
            other = [a for a in self.arms if a != act.arm][0]
            g_b = self._grasp_point(other, X, lift=0.004)
            wait = g_b + 0.012 * self._toward(other, X) + np.array([0.0, 0.0, 0.01])
            ob = self.arms[other].state
            recv = mo.move_to(ob, wait, self._rot(other, wait, 0.3), len(m) / rate, rate, op, rng,
                              jaw_goal=None if ob.jaw > 0.6 else op.jaw_open)
            return m, {other: recv}
        if act.action == "release":
            back = None
            if act.ring is not None:
                back = np.array([0.0, 0.0, 0.015]) + 0.01 * self._toward(act.arm, s.p)
            pause, dur = op.timing("release", 0.0, rng)
            return mo.release(s, dur, rate, op, rng, retract=back, pause=pause), None
        raise ExecutionError(act.action, "unknown action")

    def _was_on_base(self, ring: str) -> bool:
        return ring in self.base_rings

    def with_slip(self, act: Action, m: mo.Motion) -> tuple[mo.Motion, bool]:
        """Loosen the gripper mid-move where the ring is farthest from every peg; the operator stops."""
        off = self.offset(act.arm, act.ring)
        centres = m.p + np.einsum("nij,j->ni", m.R, off)
        n = len(m)
        lo, hi = int(0.3 * n), int(0.75 * n)
        pegs = np.array([p[:2] for p in self.scene.pegs.values()])
        clear = np.min(np.linalg.norm(centres[lo:hi, None, :2] - pegs[None], axis=2), axis=1)
        ks = lo + int(np.argmax(clear))
        stop = min(n, ks + int(self.rng.uniform(0.5, 0.9) * RATE_HZ))
        p, R, jaw = m.p[:stop].copy(), m.R[:stop].copy(), m.jaw[:stop].copy()
        # the operator stops: keep the velocity decaying after the slip
        v = m.p[ks] - m.p[ks - 1]
        decay = np.exp(-np.arange(1, stop - ks + 1) / (0.15 * RATE_HZ))
        p[ks:] = m.p[ks] + np.cumsum(decay)[:, None] * v[None]
        R[ks:] = m.R[ks]
        t = np.arange(stop - ks) / RATE_HZ
        jaw[ks:] = mo.JAW_HOLD_RAD + (self.op.jaw_open * 0.7 - mo.JAW_HOLD_RAD) * mo.min_jerk(t / 0.2)
        return mo.Motion(p, R, jaw), True
