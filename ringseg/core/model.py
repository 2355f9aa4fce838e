"""The data model every stage shares: execution traces, arms, camera streams, segments, object poses.

Units everywhere: seconds (float64), metres, radians, quaternions as (x, y, z, w).
Frames: an arm's ``position``/``orientation`` are in the frame its recording gives
(``measured_cp``: the arm's base frame, which for recordings made by the twin is the board frame);
``local_position``/``local_orientation`` are relative to the arm's remote centre of motion (RCM).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ringseg.core.errors import MissingArmError

#: Arm names the readers recognise, in the order they fill the two signature slots.
ARM_NAMES: tuple[str, ...] = ("PSM1", "PSM2", "PSM3")

#: Joint names of one PSM (dVRK >= 2.3 spelling), in the order of ``ArmTrace.joints`` columns.
JOINT_NAMES: tuple[str, ...] = ("yaw", "pitch", "insertion", "roll", "wrist_pitch", "wrist_yaw")

#: dVRK <= 2.2 spelling of the same joints.
JOINT_NAMES_LEGACY: tuple[str, ...] = tuple(f"outer_{n}" for n in JOINT_NAMES)

#: Per-arm columns of the paper's kinematic signature.
ARM_FEATURES: tuple[str, ...] = ("x", "y", "z", "qx", "qy", "qz", "qw", "jaw")

#: The project's six action ids, in the paper's order.
ACTIONS: tuple[str, ...] = ("move_ring", "move_peg", "move_center", "grasp", "extract", "release")

#: Actions the paper calls short (gripper actions and extract).
SHORT_ACTIONS: frozenset[str] = frozenset({"grasp", "extract", "release"})

#: Ring and coloured-peg colours of the ring-transfer board.
COLORS: tuple[str, ...] = ("red", "green", "blue", "yellow")

#: Peg ids of the ring-transfer board: a peg of each ring colour and four grey pegs.
PEG_IDS: tuple[str, ...] = COLORS + tuple(f"grey{i}" for i in range(4))

#: The jaw angle below which a gripper counts as closed (rad), from the paper.
JAW_CLOSED_RAD: float = float(np.pi / 8)


def feature_names(arms: tuple[str, str] = ("PSM1", "PSM2")) -> list[str]:
    """Names of the 16 signature columns for the two arm slots, e.g. ``PSM1_x`` ... ``PSM2_jaw``."""
    return [f"{arm}_{c}" for arm in arms for c in ARM_FEATURES]


@dataclass(frozen=True)
class ArmTrace:
    """One arm's samples on the trace's common time base (n samples).

    Attributes:
        name: arm name, e.g. ``"PSM1"``.
        joints: (n, 6) joint values in ``JOINT_NAMES`` order (rad, insertion in m), or None.
        jaw: (n,) total jaw opening angle (rad), or None when the recording has no jaw topic.
        position: (n, 3) tool (jaw pivot) position in m, or None.
        orientation: (n, 4) tool quaternion (x, y, z, w), sign-continuous, or None.
        local_position: (n, 3) the same pose relative to the RCM (``local/measured_cp``), or None.
        local_orientation: (n, 4), or None.
        joint_names_recorded: the joint names as the recording spells them.
    """

    name: str
    joints: np.ndarray | None = None
    jaw: np.ndarray | None = None
    position: np.ndarray | None = None
    orientation: np.ndarray | None = None
    local_position: np.ndarray | None = None
    local_orientation: np.ndarray | None = None
    joint_names_recorded: tuple[str, ...] = ()

    @property
    def has_jaw(self) -> bool:
        return self.jaw is not None

    @property
    def has_cartesian(self) -> bool:
        return self.position is not None and self.orientation is not None

    def pose_arrays(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The pose used for the signature: ``(position (n,3), orientation (n,4))``, base frame first."""
        if self.has_cartesian:
            return self.position, self.orientation  # type: ignore[return-value]
        if self.local_position is not None and self.local_orientation is not None:
            return self.local_position, self.local_orientation
        return None


@dataclass(frozen=True)
class CameraStream:
    """An index of one camera topic: message times and how to decode a frame when asked.

    Attributes:
        topic: the topic name.
        msgtype: the ROS message type, e.g. ``sensor_msgs/msg/Image``.
        kind: ``"color"``, ``"depth"``, ``"camera_info"``, ``"compressed"`` or ``"pointcloud"``.
        times: (m,) header stamps in seconds on the trace's clock.
        encoding: the image encoding when known (``rgb8``, ``bgr8``, ``16UC1``, ``32FC1``), else "".
        loader: ``loader(i)`` decodes message i (an image array, a dict for camera info, or an
            (k, 6) xyzrgb array for a cloud). Not part of equality.
    """

    topic: str
    msgtype: str
    kind: str
    times: np.ndarray
    encoding: str = ""
    loader: Callable[[int], Any] | None = field(default=None, compare=False, repr=False)

    def frame(self, i: int) -> Any:
        """Decode message ``i`` of this stream (lazily, from the recording)."""
        if self.loader is None:
            raise MissingArmError(self.topic, "this camera stream has no decoder attached")
        return self.loader(i)

    def nearest(self, t: float) -> int:
        """Index of the message whose stamp is nearest to time ``t`` (s)."""
        i = int(np.searchsorted(self.times, t))
        if i <= 0:
            return 0
        if i >= len(self.times):
            return len(self.times) - 1
        return i if abs(self.times[i] - t) < abs(self.times[i - 1] - t) else i - 1


@dataclass(frozen=True)
class Segment:
    """One action segment: ``[start, end]`` in seconds on the trace's clock.

    ``action`` is one of :data:`ACTIONS` for ring-transfer labels, or a dataset's own id (JIGSAWS
    gestures such as ``"G1"`` are kept as they are). ``object`` and ``color`` may be None.
    """

    start: float
    end: float
    arm: str
    action: str
    object: str | None = None
    color: str | None = None

    @property
    def duration(self) -> float:
        return self.end - self.start

    def to_dict(self) -> dict[str, Any]:
        return {"start": self.start, "end": self.end, "arm": self.arm, "action": self.action,
                "object": self.object, "color": self.color}


@dataclass(frozen=True)
class Provenance:
    """Where a trace came from.

    Attributes:
        path: the recording's path as given.
        format: ``"ros1"``, ``"ros2-sqlite3"``, ``"ros2-mcap"``, ``"mcap"``, ``"jigsaws"``, ``"csv"``, ``"memory"``.
        topics: topic -> (message type, message count), every topic of the recording.
        used_topics: role -> topic actually read, e.g. ``"PSM1/joints" -> "/PSM1/measured_js"``.
        dvrk_version: a guess such as ``"2.x (<= 2.2 joint names)"`` or ``"1.x"``, or "".
        rates_hz: topic -> median message rate (Hz).
        pairing_tolerance_s: the largest stamp difference accepted when pairing topics (s).
        pairing_max_offset_s: the largest stamp difference actually met (s).
        gaps: (topic, start s, length s) for gaps longer than the threshold.
        warnings: what the reader fixed and said (sorted stamps, dropped duplicates ...).
        missing: what identification needs and the recording lacks (e.g. ``"PSM2: jaw"``).
        labels_error: ``(where, what)`` of the labels sidecar beside the recording that could not be
            read (None: it was read, or there is none); what needs labels raises it, the rest goes on without labels.
    """

    path: str
    format: str
    topics: Mapping[str, tuple[str, int]] = field(default_factory=dict)
    used_topics: Mapping[str, str] = field(default_factory=dict)
    dvrk_version: str = ""
    rates_hz: Mapping[str, float] = field(default_factory=dict)
    pairing_tolerance_s: float = 0.0
    pairing_max_offset_s: float = 0.0
    gaps: tuple[tuple[str, float, float], ...] = ()
    warnings: tuple[str, ...] = ()
    missing: tuple[str, ...] = ()
    labels_error: tuple[str, str] | None = None


def arm_columns(slot: int) -> slice:
    """The 8 signature columns of arm slot 0 or 1: x, y, z, qx, qy, qz, qw, jaw."""
    return slice(8 * slot, 8 * slot + 8)


@dataclass(frozen=True)
class Signature:
    """The paper's 16-feature kinematic signature of a trace.

    Attributes:
        time: (n,) seconds.
        values: (n, 16) PSM-slot-1 x, y, z, qx, qy, qz, qw, jaw then slot 2 the same. Columns of a
            missing quantity are NaN (never zero-filled) and listed in ``missing``.
        arms: the arms in the two slots, e.g. ``("PSM1", "PSM2")``.
        missing: names of NaN columns (``feature_names(arms)`` spelling).
    """

    time: np.ndarray
    values: np.ndarray
    arms: tuple[str, str]
    missing: tuple[str, ...] = ()

    @property
    def names(self) -> list[str]:
        return feature_names(self.arms)


@dataclass(frozen=True)
class Trace:
    """An execution trace: arms, camera streams and labels on one strictly increasing time base.

    Attributes:
        time: (n,) seconds, strictly increasing, float64.
        arms: arm name -> :class:`ArmTrace`, every array with n rows.
        cameras: camera stream indexes (times on the same clock).
        segments: ground-truth action segments, or None when no labels were found.
        source: :class:`Provenance`.
    """

    time: np.ndarray
    arms: Mapping[str, ArmTrace]
    cameras: tuple[CameraStream, ...] = ()
    segments: tuple[Segment, ...] | None = None
    source: Provenance = field(default_factory=lambda: Provenance(path="<memory>", format="memory"))

    @property
    def duration(self) -> float:
        """Duration in seconds (last minus first stamp)."""
        return float(self.time[-1] - self.time[0]) if len(self.time) else 0.0

    @property
    def rate_hz(self) -> float:
        """Median sample rate in Hz."""
        return float(1.0 / np.median(np.diff(self.time))) if len(self.time) > 1 else 0.0

    def arm(self, name: str) -> ArmTrace:
        """The arm called ``name``; :class:`MissingArmError` naming the arms present otherwise."""
        try:
            return self.arms[name]
        except KeyError:
            raise MissingArmError(self.source.path, f"no arm {name!r} in the trace "
                                  f"(arms present: {', '.join(self.arms) or 'none'})") from None

    def default_slots(self) -> tuple[str, str]:
        """The two arms that fill the signature's slots: PSM1 and PSM2 unless only others exist."""
        present = [a for a in ARM_NAMES if a in self.arms] + [a for a in self.arms if a not in ARM_NAMES]
        if "PSM1" in self.arms or "PSM2" in self.arms or len(present) < 2:
            return ("PSM1", "PSM2")
        return (present[0], present[1])

    def signature(self, arms: tuple[str, str] | None = None, allow_missing: bool = False) -> Signature:
        """The (n, 16) kinematic signature (see :class:`Signature`).

        Raises :class:`MissingArmError` when an arm, its pose or its jaw is missing, unless
        ``allow_missing``; then those columns are NaN and named in ``Signature.missing``.
        """
        arms = arms or self.default_slots()
        n = len(self.time)
        values = np.full((n, 16), np.nan)
        missing: list[str] = []
        for slot, name in enumerate(arms):
            cols = arm_columns(slot)
            names = feature_names(arms)[cols]
            arm = self.arms.get(name)
            pose = arm.pose_arrays() if arm is not None else None
            if pose is not None:
                values[:, 8 * slot:8 * slot + 3] = pose[0]
                values[:, 8 * slot + 3:8 * slot + 7] = pose[1]
            else:
                missing.extend(names[:7])
            if arm is not None and arm.jaw is not None:
                values[:, 8 * slot + 7] = arm.jaw
            else:
                missing.append(names[7])
        if missing and not allow_missing:
            raise MissingArmError(self.source.path, "the kinematic signature needs "
                                  f"{', '.join(missing)} (arms present: {', '.join(self.arms) or 'none'})")
        return Signature(time=self.time, values=values, arms=tuple(arms), missing=tuple(missing))  # type: ignore[arg-type]


@dataclass(frozen=True)
class ObjectPoses:
    """Where the ring-transfer objects are at one instant, in the board frame (m).

    The Table I quantities of the paper. An object that is not known (hidden, outside the view,
    not detected) is absent from its mapping, never guessed.

    Attributes:
        rings: ring colour -> (3,) ring centre p_rc.
        pegs: peg id -> (3,) peg tip p_pc. Coloured pegs are named by colour, grey pegs
            ``grey0`` ... ``grey3``; :func:`peg_color` gives a peg's colour.
        base: (3,) centre of the board p_b, or None.
        ring_radius: rr (m).
        confidence: object id (``ring:red``, ``peg:grey0``, ``base``) -> [0, 1]; 1 for truth.
    """

    rings: Mapping[str, np.ndarray]
    pegs: Mapping[str, np.ndarray]
    base: np.ndarray | None
    ring_radius: float
    confidence: Mapping[str, float] = field(default_factory=dict)


def peg_color(peg_id: str) -> str:
    """Colour of a peg id: ``"grey2" -> "grey"``, ``"red" -> "red"``."""
    return peg_id.rstrip("0123456789")


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of a colour (and aligned depth) stream, OpenCV convention, pixels."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def matrix(self) -> np.ndarray:
        """The 3x3 camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class RGBDFrame:
    """One colour frame with aligned metric depth.

    Attributes:
        time: stamp in seconds on the trace's clock.
        rgb: (h, w, 3) uint8, RGB order.
        depth_m: (h, w) float32 depth along the optical axis in metres; 0 or NaN where unknown.
        intrinsics: :class:`CameraIntrinsics` of both images.
        board_from_camera: (4, 4) pose of the camera (OpenCV axes: x right, y down, z forward) in
            the board frame, or None when not calibrated.
    """

    time: float
    rgb: np.ndarray
    depth_m: np.ndarray
    intrinsics: CameraIntrinsics
    board_from_camera: np.ndarray | None = None


@dataclass(frozen=True)
class AuthorsSegments:
    """The segments of one execution in the authors' format.

    Attributes:
        folder: where they were read from.
        coeffs: (N, 16, 6) polynomial coefficients, highest degree first.
        atoms: N frozensets of fluent atoms holding at each segment's start.
        actions: N action ids (:data:`ringseg.core.model.ACTIONS`).
        arms: N arm names of the action (``"PSM1"``/``"PSM2"``).
        raw_actions: N action terms as written (``move(psm1,ring,yellow)``).
    """

    folder: Path
    coeffs: np.ndarray
    atoms: tuple[frozenset, ...]
    actions: tuple[str, ...]
    arms: tuple[str, ...]
    raw_actions: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.actions)
