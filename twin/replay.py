"""Replay a trace in the twin: every sample's arm joints onto the PSMs, the ring rules stepped along,
jaw-pivot poses read back from PyBullet, ring poses and states recorded; RGB-D frames at chosen times."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ringseg.core.errors import ParameterError
from ringseg.core.model import ObjectPoses, RGBDFrame, Trace
from ringseg.core.progress import progress as progress_bar
from ringseg.core.rotations import continuous_quaternions, pose_matrix
from ringseg.io.scene import Scene
from twin import robot as rb
from twin.kinematics import JOINT_LIMITS
from twin.world import World


@dataclass(frozen=True)
class ReplayResult:
    """What the twin saw at every sample of a trace (board frame, m).

    Attributes:
        time: (n,) the trace's time base (s).
        rings: ring colour -> (n, 7) centre position and quaternion (x, y, z, w), sign-continuous.
        ring_status: ring colour -> n statuses (``peg:<id>``, ``held:<arm>``, ``falling``, ``base``).
        jaw_pivot: arm -> (n, 4, 4) jaw-pivot pose read back from PyBullet (replayed arms only; empty
            when the replay was asked for no pivots).
        limit_violations: arm -> number of samples with at least one joint outside the limits.
        missing_arms: scene arms the trace does not drive (no arm, or no joints): left parked at q = 0.
        ignored_arms: trace arms the scene has no PSM for.
        frames: requested time -> rendered :class:`RGBDFrame` (or (frame, Segmentation)).
        pegs: peg id -> (3,) tip; ``ring_radius`` rr (both from the scene, constant).
    """

    time: np.ndarray
    rings: Mapping[str, np.ndarray]
    ring_status: Mapping[str, list[str]]
    jaw_pivot: Mapping[str, np.ndarray]
    limit_violations: Mapping[str, int]
    missing_arms: tuple[str, ...]
    ignored_arms: tuple[str, ...] = ()
    frames: Mapping[float, object] = field(default_factory=dict)
    pegs: Mapping[str, np.ndarray] = field(default_factory=dict)
    ring_radius: float = 0.0

    def index_at(self, t: float) -> int:
        """The last sample at or before time ``t`` (s); :class:`ParameterError` outside the recording."""
        if not np.isfinite(t) or t < self.time[0] or t > self.time[-1]:
            raise ParameterError(f"time {t}", f"outside the recording [{self.time[0]:.3f}, {self.time[-1]:.3f}] s")
        return int(np.searchsorted(self.time, t, side="right") - 1)

    def object_poses(self, i: int) -> ObjectPoses:
        """The truth at sample ``i`` as :class:`ObjectPoses`."""
        rings = {c: a[i, :3].copy() for c, a in self.rings.items()}
        conf = {f"ring:{c}": 1.0 for c in rings} | {f"peg:{p}": 1.0 for p in self.pegs} | {"base": 1.0}
        return ObjectPoses(rings=rings, pegs={k: v.copy() for k, v in self.pegs.items()}, base=np.zeros(3),
                           ring_radius=self.ring_radius, confidence=conf)


def check_times(trace: Trace, times: Sequence[float]) -> list[float]:
    """The requested times, checked to lie within the recording (no extrapolation), sorted."""
    if len(trace.time) == 0:
        raise ParameterError(trace.source.path, "the trace has no samples")
    t0, t1 = float(trace.time[0]), float(trace.time[-1])
    out = []
    for t in times:
        if not np.isfinite(t) or t < t0 or t > t1:
            raise ParameterError(f"time {t}", f"outside the recording [{t0:.3f}, {t1:.3f}] s (no extrapolation)")
        out.append(float(t))
    return sorted(out)


def driven_arms(trace: Trace, scene: Scene) -> tuple[list[str], tuple[str, ...], tuple[str, ...]]:
    """(replayed arms, scene arms missing from the trace, trace arms the scene lacks)."""
    replayed = [a for a in scene.arms if a in trace.arms and trace.arms[a].joints is not None]
    missing = tuple(a for a in scene.arms if a not in replayed)
    ignored = tuple(a for a in trace.arms if a not in scene.board_from_rcm)
    return replayed, missing, ignored


def replay(trace: Trace, scene: Scene, *, progress: bool = True, render_at: Sequence[float] = (),
           noise=None, seed: int | None = None, with_segmentation: bool = False,
           pivots: bool = True) -> ReplayResult:
    """Replay ``trace`` in a fresh :class:`World` of ``scene``.

    Arms are driven from ``ArmTrace.joints`` and ``ArmTrace.jaw`` (no jaw: the ring rules never fire for
    that arm). ``render_at`` times (s, within the recording, else :class:`ParameterError` before any
    work) are rendered with the joints interpolated linearly between the neighbouring samples and the
    rings as at the sample before; ``noise``/``with_segmentation`` as :meth:`World.render`, the k-th frame's
    noise seeded by ``seed + k``. ``pivots`` False leaves ``jaw_pivot`` empty: an arm is then posed in
    PyBullet only at the samples where a ring rule or a render reads it (the rings and frames are
    the same).
    """
    times = check_times(trace, render_at)
    arms, missing, ignored = driven_arms(trace, scene)
    n = len(trace.time)
    for a in arms:
        j = trace.arms[a].joints
        if j.shape != (n, 6):
            raise ParameterError(f"{trace.source.path}: {a} joints", f"expected shape ({n}, 6), got {j.shape}")
    joints = {a: np.asarray(trace.arms[a].joints, float) for a in arms}
    jaws = {a: (np.asarray(trace.arms[a].jaw, float) if trace.arms[a].jaw is not None else None) for a in arms}
    for a in arms:
        if jaws[a] is not None and jaws[a].shape != (n,):
            raise ParameterError(f"{trace.source.path}: {a} jaw", f"expected shape ({n},), got {jaws[a].shape}")
        if not np.all(np.isfinite(joints[a])):
            bad = int(np.argwhere(~np.isfinite(joints[a]))[0, 0])
            raise ParameterError(f"{trace.source.path}: {a} joints", f"expected finite joint values, sample {bad} is not")
    pivot_list: dict[str, list] = {a: [] for a in arms}
    bad_rows = {a: (joints[a] < JOINT_LIMITS[:, 0]) | (joints[a] > JOINT_LIMITS[:, 1]) for a in arms}
    violations = {a: int(bad_rows[a].any(axis=1).sum()) for a in arms}
    ring_pos: dict[str, np.ndarray] = {}
    status: dict[str, list[str]] = {}
    frames: dict[float, object] = {}
    pending = list(times)
    t = trace.time
    with World(scene) as world:
        for a in missing:
            world.set_arm(a, np.zeros(6), None)
        tables = {a: rb.joint_table(world.robots[a], joints[a], jaws[a], dh_only=True) for a in arms}
        # per arm: name, joint indices, the values' rows, joints, jaws and violation counts (Python lists)
        drive = [(a, tables[a][0], tables[a][1].tolist(), joints[a], None if jaws[a] is None else jaws[a].tolist(),
                  bad_rows[a].sum(axis=1).tolist()) for a in arms]
        dts = np.diff(np.asarray(t, float), prepend=float(t[0])).tolist()
        t_list = np.asarray(t, float).tolist()
        # ring rows are recorded only when something changed: per ring, the rows' 7 values one after
        # another and their statuses; ``rows`` the row of each sample
        version, rows, n_rows = -1, [], 0
        flat: dict[str, list[float]] = {c: [] for c in scene.layout}
        names: dict[str, list[str]] = {c: [] for c in scene.layout}
        for i in progress_bar(range(n), desc="replay", total=n, enabled=None if progress else False):
            for a, idx, values, q, jaw, n_bad in drive:  # values as resetJointStatesMultiDof takes them
                world.set_arm_prepared(a, q[i], None if jaw is None else jaw[i], idx, [[v] for v in values[i]],
                                       n_bad[i])
            world.step(dts[i])
            for a in arms if pivots else ():
                pos, quat = world.jaw_pivot_raw(a)
                pivot_list[a].append(pos + quat)
            if world.ring_version != version:
                version = world.ring_version
                arrays = world.ring_arrays()
                for c, values_c in flat.items():
                    pos, quat, st = arrays[c]
                    values_c += pos
                    values_c += quat
                    names[c].append(st)
                n_rows += 1
            rows.append(n_rows - 1)
            while pending and (i == n - 1 or pending[0] < t_list[i + 1]):
                at = pending.pop(0)
                k_seed = None if seed is None else seed + len(frames)  # each frame its own noise, reproducibly
                frames[at] = _render_between(world, trace, arms, joints, jaws, i, at, noise, k_seed, with_segmentation)
    rows_ = np.asarray(rows, dtype=int)
    for c in scene.layout:
        ring_pos[c] = np.array(flat[c], dtype=float).reshape(-1, 7)[rows_]
        status[c] = [names[c][r] for r in rows]
    rings = {c: np.hstack([p[:, :3], continuous_quaternions(p[:, 3:])]) for c, p in ring_pos.items()}
    pivot_raw = {a: np.asarray(p, dtype=float).reshape(n, 7) for a, p in pivot_list.items() if pivots}
    pivots = {a: pose_matrix(p[:, :3], p[:, 3:]) for a, p in pivot_raw.items()}
    return ReplayResult(time=np.asarray(t, float), rings=rings, ring_status=status, jaw_pivot=pivots,
                        limit_violations=violations, missing_arms=missing, ignored_arms=ignored, frames=frames,
                        pegs={p: scene.peg_tip(p) for p in scene.pegs}, ring_radius=scene.ring_radius)


def _render_between(world: World, trace: Trace, arms, joints, jaws, i: int, t: float, noise, seed,
                    with_segmentation: bool):
    """Render at time t in [t_i, t_{i+1}): arms interpolated, then put back at sample i."""
    tt = trace.time
    w = 0.0 if i + 1 >= len(tt) else (t - tt[i]) / (tt[i + 1] - tt[i])
    k = min(i + 1, len(tt) - 1)
    for a in arms:
        jaw = None if jaws[a] is None else float((1 - w) * jaws[a][i] + w * jaws[a][k])
        world.set_arm(a, (1 - w) * joints[a][i] + w * joints[a][k], jaw)
    out = world.render(noise=noise, seed=seed, with_segmentation=with_segmentation)
    frame = out[0] if with_segmentation else out
    frame = RGBDFrame(time=t, rgb=frame.rgb, depth_m=frame.depth_m, intrinsics=frame.intrinsics,
                      board_from_camera=frame.board_from_camera)
    for a in arms:
        world.set_arm(a, joints[a][i], None if jaws[a] is None else float(jaws[a][i]))
    return (frame, out[1]) if with_segmentation else frame
