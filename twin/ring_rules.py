"""The ring rules of a twin world (docs/twin.md): grasp, follow, extraction, release, fall and rest.

A ring is grasped when an arm's jaw closes below pi/8 with its jaw pivot within rr of the ring centre;
it then follows the jaw (rigidly, as it was when grasped); it is released when the jaw opens; a
released ring falls under gravity (PyBullet dynamics) and comes to rest on a peg when dropped over it,
on the base otherwise. A held ring that sat on a peg cannot leave it sideways: its centre stays within
the hole's clearance of the peg axis until it is above the peg tip (extraction).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from ringseg.core.model import JAW_CLOSED_RAD
from ringseg.io.scene import Scene
from twin.poses import pose_from_pybullet, quat_of_rows

PHYSICS_DT = 1.0 / 240.0
#: A released ring is at rest when slower than these for REST_STEPS physics steps.
REST_SPEED, REST_SPIN, REST_STEPS = 0.01, 1.0, 12
#: A falling ring is declared at rest after this long whatever its speed (s).
MAX_FALL_S = 3.0


@dataclass
class Ring:
    """One ring's body and state: ``status`` ``peg:<id>`` | ``held:<arm>`` | ``falling`` | ``base``."""

    body: int
    status: str
    holder: str | None = None
    offset: np.ndarray | None = None  # jaw_pivot -> ring, while held
    threaded: str | None = None  # the peg a held ring still surrounds
    calm: int = 0
    fall_time: float = 0.0


class RingRules:
    """The rings of one PyBullet client and the rules that move them.

    Attributes:
        rings: colour -> :class:`Ring`.
        version: incremented whenever a ring may have moved or changed status.
    """

    def __init__(self, client: int, scene: Scene, rings: Mapping[str, Ring]):
        self.client, self.scene = client, scene
        self.rings: dict[str, Ring] = dict(rings)
        self.version = 0
        self._cache: dict[int, tuple] = {}  # body -> PyBullet's (position, quaternion) since the last move
        self._pending = 0.0  # simulated time owed to falling rings (s)

    # ------------------------------------------------------------------------------------ poses
    def pose(self, ring: Ring) -> np.ndarray:
        """(4, 4) pose of ``ring`` in the board frame, read from PyBullet."""
        pos, orn = pb.getBasePositionAndOrientation(ring.body, physicsClientId=self.client)
        return pose_from_pybullet(pos, orn, self.client)

    def _put(self, ring: Ring, m: list[list[float]]) -> None:
        """Move ``ring`` to the pose whose rows are ``m`` (a (4, 4) pose's ``tolist()``), at rest."""
        self._cache.pop(ring.body, None)
        self.version += 1
        pb.resetBasePositionAndOrientation(ring.body, [m[0][3], m[1][3], m[2][3]], quat_of_rows(m),
                                           physicsClientId=self.client)
        pb.resetBaseVelocity(ring.body, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)

    def _collide(self, ring: Ring, on: bool) -> None:
        pb.setCollisionFilterGroupMask(ring.body, -1, 1 if on else 0, 1 if on else 0, physicsClientId=self.client)

    def arrays(self) -> dict[str, tuple[tuple[float, ...], tuple[float, ...], str]]:
        """Ring colour -> (centre (3,), quaternion (x, y, z, w), status), as PyBullet reports them."""
        out = {}
        for c, r in self.rings.items():
            raw = self._cache.get(r.body)
            if raw is None:
                raw = self._cache[r.body] = pb.getBasePositionAndOrientation(r.body, physicsClientId=self.client)
            out[c] = (raw[0], raw[1], r.status)
        return out

    def falling(self) -> bool:
        """True while some ring falls."""
        return any(r.status == "falling" for r in self.rings.values())

    # ------------------------------------------------------------------------------------ rules
    def step(self, dt: float, jaws: Mapping[str, float | None], previous: Mapping[str, float | None],
             pivot: Callable[[str], np.ndarray]) -> None:
        """Apply the rules for ``dt`` (s) with the arms' jaw angles now and at the last step (rad; None:
        unknown) and ``pivot(arm)`` the (4, 4) jaw-pivot pose: releases and grasps, held rings moved
        with their jaw, falling rings simulated (PyBullet steps of 1/240 s, only while a ring falls)."""
        rings = self.rings.values()
        for arm, jaw in jaws.items():
            if jaw is None:
                continue
            if jaw >= JAW_CLOSED_RAD:
                for ring in rings:
                    if ring.holder == arm:
                        self._release(ring)
            else:
                was = previous[arm]
                if was is None or was >= JAW_CLOSED_RAD:
                    self._try_grasp(arm, pivot(arm))
        falling = False
        for ring in rings:  # following a jaw changes no status
            if ring.holder is not None:
                self._follow(ring, pivot(ring.holder))
            if ring.status == "falling":
                falling = True
        if falling:
            self._pending += dt
            while self._pending >= PHYSICS_DT and falling:
                pb.stepSimulation(physicsClientId=self.client)
                self._cache.clear()
                self.version += 1
                self._pending -= PHYSICS_DT
                self._check_rest()
                falling = self.falling()
        if not falling:
            self._pending = 0.0

    def _try_grasp(self, arm: str, pivot: np.ndarray) -> None:
        best, best_d = None, self.scene.ring_radius
        for ring in self.rings.values():
            d = float(np.linalg.norm(self.pose(ring)[:3, 3] - pivot[:3, 3]))
            if d < best_d:
                best, best_d = ring, d
        if best is None:
            return
        if best.holder is None:
            best.threaded = best.status[4:] if best.status.startswith("peg:") else None
        best.holder = arm
        best.status = f"held:{arm}"
        self.version += 1
        best.offset = np.linalg.inv(pivot) @ self.pose(best)
        self._collide(best, False)

    def _release(self, ring: Ring) -> None:
        ring.holder, ring.offset, ring.threaded = None, None, None
        ring.status, ring.calm, ring.fall_time = "falling", 0, 0.0
        self.version += 1
        pb.resetBaseVelocity(ring.body, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)
        self._collide(ring, True)

    def _follow(self, ring: Ring, pivot: np.ndarray) -> None:
        T = pivot @ ring.offset
        s = self.scene
        if ring.threaded is not None:
            tip = s.peg_tip(ring.threaded)
            if T[2, 3] >= tip[2] + s.tube_radius:
                ring.threaded = None  # extracted: free from now on
            else:  # still around the peg: it can only slide along it
                h = T[:2, 3] - tip[:2]
                clearance = s.ring_radius - s.tube_radius - s.peg_radius
                n = float(np.linalg.norm(h))
                if n > clearance:
                    T[:2, 3] = tip[:2] + h * (clearance / n)
        m = T.tolist()
        if s.tube_radius > m[2][3]:  # max(z, tube radius), in Python floats
            m[2][3] = float(s.tube_radius)
        self._put(ring, m)

    def _check_rest(self) -> None:
        for ring in self.rings.values():
            if ring.status != "falling":
                continue
            ring.fall_time += PHYSICS_DT
            v, w = pb.getBaseVelocity(ring.body, physicsClientId=self.client)
            ring.calm = ring.calm + 1 if np.linalg.norm(v) < REST_SPEED and np.linalg.norm(w) < REST_SPIN else 0
            if ring.calm >= REST_STEPS or ring.fall_time >= MAX_FALL_S:
                ring.status = self._resting_status(self.pose(ring)[:3, 3])
                self.version += 1

    def _resting_status(self, centre: np.ndarray) -> str:
        """``peg:<id>`` when a peg passes through the ring's hole, else ``base``."""
        s = self.scene
        for pid, tip in s.pegs.items():
            if np.linalg.norm(centre[:2] - tip[:2]) < s.ring_radius - s.tube_radius and centre[2] < tip[2]:
                return f"peg:{pid}"
        return "base"
