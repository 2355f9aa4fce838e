"""The twin's world: two PSMs, the board, its pegs and rings in headless PyBullet, with the ring rules.

The board is loaded by :mod:`twin.board`, the rings move by :mod:`twin.ring_rules` (grasp, follow,
extraction, release, fall, rest; docs/twin.md) and the scene camera renders in layers
(:mod:`twin.layers`). The world holds the arms: what each was set to and its jaw-pivot pose.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pybullet as pb

from ringseg.core.errors import MissingArmError, ParameterError
from ringseg.core.model import JOINT_NAMES, ObjectPoses, RGBDFrame
from ringseg.io.scene import Scene
from twin import camera
from twin import robot as rb
from twin.board import load_board
from twin.layers import LayeredRenderer
from twin.poses import pose_from_pybullet
from twin.ring_rules import PHYSICS_DT, Ring, RingRules

GRAVITY = -9.81


class World:
    """A headless PyBullet world built from a :class:`~ringseg.io.scene.Scene` (board frame = world frame).

    Use as a context manager, or call :meth:`close`.
    """

    def __init__(self, scene: Scene, *, gui: bool = False, psm_urdf: Path | None = None):
        self.scene = scene
        #: the arms' URDF: None for the primitive one the camera renders (twin.robot.PSM_CAMERA_URDF)
        self.psm_urdf = psm_urdf
        self.client = pb.connect(pb.GUI if gui else pb.DIRECT)
        #: render in layers (a cached static image + a window of what moves); False: one whole render
        self.layered = not gui
        self._tmp = tempfile.TemporaryDirectory(prefix="ringseg-twin-")
        try:
            self._build()
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------------------------ building
    def _build(self) -> None:
        c, s = self.client, self.scene
        pb.setGravity(0, 0, GRAVITY, physicsClientId=c)
        pb.setPhysicsEngineParameter(fixedTimeStep=PHYSICS_DT, physicsClientId=c)
        self.robots: dict[str, rb.LoadedRobot] = {}
        self.names: dict[int, str] = {}
        for arm, T in s.board_from_rcm.items():
            self.robots[arm] = rb.load_robot(c, arm, np.asarray(T, float), urdf=self.psm_urdf or rb.PSM_CAMERA_URDF)
            self.names[self.robots[arm].body] = arm
        board = load_board(c, s, Path(self._tmp.name))
        self.names.update(board.names())
        self.plate, self.table, self.pegs = board.plate, board.table, dict(board.pegs)
        rings = {}
        for color, body in board.rings.items():
            where = s.layout[color]
            rings[color] = Ring(body=body, status=f"peg:{where}" if isinstance(where, str) else "base")
        self.ring_rules = RingRules(c, s, rings)
        #: colour -> :class:`twin.ring_rules.Ring` (body id and state)
        self.rings: dict[str, Ring] = self.ring_rules.rings
        self._q: dict[str, np.ndarray] = {a: np.zeros(6) for a in self.robots}
        self._violating: dict[str, bool] = {a: False for a in self.robots}
        self._drawn: dict[str, bool] = {a: True for a in self.robots}  # jaws and mimics match q
        self._pivot: dict[str, tuple | None] = {a: None for a in self.robots}
        self._jaw: dict[str, float | None] = {a: None for a in self.robots}
        self._prev_jaw: dict[str, float | None] = {a: None for a in self.robots}
        out = s.ring_radius + s.tube_radius
        self.layers = LayeredRenderer(c, s, self.names, self.robots, (out, out, s.tube_radius))
        self.time = 0.0

    @property
    def ring_version(self) -> int:
        """Incremented whenever a ring may have moved or changed status."""
        return self.ring_rules.version

    def close(self) -> None:
        """Disconnect from PyBullet and remove the generated files."""
        if getattr(self, "client", None) is not None and pb.isConnected(self.client):
            pb.disconnect(self.client)
        self.client = None  # type: ignore[assignment]
        if getattr(self, "_tmp", None) is not None:
            self._tmp.cleanup()
            self._tmp = None  # type: ignore[assignment]

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------------------------ arms
    def robot(self, arm: str) -> rb.LoadedRobot:
        try:
            return self.robots[arm]
        except KeyError:
            raise MissingArmError(arm, f"no arm {arm!r} in the scene (arms: {', '.join(self.robots)})") from None

    def set_arm(self, arm: str, q: np.ndarray, jaw: float | None) -> int:
        """Put ``arm`` at joints ``q`` (6,) (rad, insertion m) with total jaw angle ``jaw`` (rad; None when
        unknown: drawn closed, never grasps or releases). Poses follow ``q`` exactly; joints outside the
        limits are clamped only for drawing (in :meth:`render`); returns how many were outside them.
        The ring rules act at the next :meth:`step`."""
        r = self.robot(arm)
        n = rb.set_joints(r, q, jaw)
        self._arm_was_set(arm, np.array(q, dtype=float), jaw, n)
        self._drawn[arm] = True
        return n

    def _arm_was_set(self, arm: str, q: np.ndarray, jaw: float | None, n_violations: int) -> None:
        self._q[arm] = q
        self._jaw[arm] = None if jaw is None or not math.isfinite(jaw) else float(jaw)
        self._violating[arm] = n_violations > 0
        self._pivot[arm] = None

    def set_arm_prepared(self, arm: str, q: np.ndarray, jaw: float | None, indices: list[int],
                         values: list[list[float]], n_violations: int) -> None:
        """:meth:`set_arm` with the PyBullet joint values already made by :func:`twin.robot.joint_table`
        (the replay's fast path; ``values`` as ``resetJointStatesMultiDof`` takes them). With the six DH
        joints only, the jaws and parallelogram are brought up to date when the world is rendered."""
        pb.resetJointStatesMultiDof(self.robots[arm].body, indices, values, physicsClientId=self.client)
        self._arm_was_set(arm, q, jaw, n_violations)
        self._drawn[arm] = len(indices) > len(JOINT_NAMES)  # more than the DH joints: jaws and mimics too

    def drawn_joints(self, arm: str) -> np.ndarray:
        """(6,) the joints as drawn: the last ``q`` given, clamped to the limits."""
        from twin.kinematics import JOINT_LIMITS

        self.robot(arm)
        return np.clip(self._q[arm], JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1])

    def jaw(self, arm: str) -> float | None:
        """The last jaw angle given to ``arm`` (rad), or None."""
        self.robot(arm)
        return self._jaw[arm]

    def jaw_pivot_pose(self, arm: str) -> np.ndarray:
        """(4, 4) jaw-pivot pose (what ``measured_cp`` reports) in the board frame, read from PyBullet."""
        pos, quat = self.jaw_pivot_raw(arm)
        return pose_from_pybullet(pos, quat, self.client)

    def jaw_pivot_raw(self, arm: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The jaw-pivot position (3,) and quaternion (x, y, z, w) in the board frame, from PyBullet."""
        raw = self._pivot.get(arm)
        if raw is None:
            r = self.robot(arm)
            raw = self._pivot[arm] = rb.link_pos_quat(r, r.jaw_pivot)
        return raw

    def tip_pose(self, arm: str) -> np.ndarray:
        """(4, 4) pose of the tool tip link (10.2 mm beyond the jaw pivot) in the board frame."""
        r = self.robot(arm)
        return rb.link_pose(r, r.tip)

    # ------------------------------------------------------------------------------------ rings
    def step(self, dt: float) -> None:
        """Advance the world by ``dt`` seconds: apply the grasp/release rules, move held rings with their
        jaw, and simulate falling rings (PyBullet steps of 1/240 s, only while a ring falls)."""
        if not math.isfinite(dt) or dt < 0:
            raise ParameterError("dt", f"expected a time step >= 0 s, got {dt!r}")
        self.time += dt
        self.ring_rules.step(dt, self._jaw, self._prev_jaw, self.jaw_pivot_pose)
        self._prev_jaw = dict(self._jaw)

    # ------------------------------------------------------------------------------------ truth
    def ring_states(self) -> dict[str, tuple[np.ndarray, str]]:
        """Ring colour -> ((4, 4) pose in the board frame, status ``peg:<id>`` | ``held:<arm>`` |
        ``falling`` | ``base``)."""
        return {c: (self.ring_rules.pose(r), r.status) for c, r in self.rings.items()}

    def ring_arrays(self) -> dict[str, tuple[tuple[float, ...], tuple[float, ...], str]]:
        """Ring colour -> (centre (3,), quaternion (x, y, z, w), status): :meth:`ring_states` without
        building matrices (fast, for replay)."""
        return self.ring_rules.arrays()

    def object_poses(self) -> ObjectPoses:
        """The ground truth of Table I: ring centres, peg tips, base centre (board frame, m)."""
        s = self.scene
        rings = {c: self.ring_rules.pose(r)[:3, 3] for c, r in self.rings.items()}
        pegs = {pid: s.peg_tip(pid).copy() for pid in s.pegs}
        conf = {f"ring:{c}": 1.0 for c in rings} | {f"peg:{p}": 1.0 for p in pegs} | {"base": 1.0}
        return ObjectPoses(rings=rings, pegs=pegs, base=s.base_center, ring_radius=s.ring_radius, confidence=conf)

    # ------------------------------------------------------------------------------------ camera
    def _render_layered(self, with_segmentation: bool):
        """rgb, depth (m), ids (None unless ``with_segmentation``) by :class:`twin.layers.LayeredRenderer`:
        the board, pegs and resting rings from its cached layer, the arms and moving rings rendered alone."""
        resting = [r.body for r in self.rings.values() if r.holder is None and r.status != "falling"]
        moving_rings = [r.body for r in self.rings.values() if r.holder is not None or r.status == "falling"]
        return self.layers.render(fixed=[self.plate, *self.pegs.values(), *resting], resting_rings=resting,
                                  moving=[r.body for r in self.robots.values()] + moving_rings,
                                  moving_rings=moving_rings, with_segmentation=with_segmentation)

    def render(self, noise=None, seed: int | None = None, with_segmentation: bool = False):
        """Render the scene camera: an :class:`RGBDFrame` (``time`` = world time, ``board_from_camera``
        set); with ``with_segmentation`` a tuple ``(frame, twin.camera.Segmentation)``. ``noise`` is a
        :class:`twin.camera.DepthNoise` (None: exact depth), seeded by ``seed``."""
        for a, drawn in self._drawn.items():
            if not drawn:
                rb.set_joints(self.robots[a], self._q[a], self._jaw[a])
                self._drawn[a] = True
        clamped = [a for a, bad in self._violating.items() if bad]
        for a in clamped:
            rb.set_joints(self.robots[a], self._q[a], self._jaw[a], clamp=True)
        try:
            if self.layered:
                rgb, depth, seg = self._render_layered(with_segmentation)
            else:
                rgb, depth, seg = camera.render_arrays(self.client, self.scene.camera, self.scene.board_from_camera)
        finally:
            for a in clamped:
                rb.set_joints(self.robots[a], self._q[a], self._jaw[a])
        if noise is not None:
            depth = noise.apply(depth, np.random.default_rng(seed))
        frame = RGBDFrame(time=self.time, rgb=rgb, depth_m=depth, intrinsics=self.scene.camera,
                          board_from_camera=np.array(self.scene.board_from_camera, float))
        if not with_segmentation:
            return frame
        return frame, camera.Segmentation(ids=seg, names=dict(self.names))

    @property
    def body_names(self) -> Mapping[int, str]:
        """PyBullet body id -> object name (``PSM1``, ``base``, ``table``, ``peg:grey0``, ``ring:red``)."""
        return dict(self.names)
