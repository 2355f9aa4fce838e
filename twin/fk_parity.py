"""FK parity: does the twin put the jaw pivot where the real robot said it was?

For every sample, the twin's jaw-pivot pose (read back from PyBullet after replaying the joints) is
compared with the recorded Cartesian pose: ``local/measured_cp`` (relative to the RCM) when the
recording has it, else ``measured_cp`` after estimating the constant base frame
``B = measured_cp * FK(q)^-1`` robustly over the recording (dvrk.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ringseg.core.errors import InputFileError, ParameterError
from ringseg.core.model import ArmTrace, Provenance, Trace
from ringseg.core.rotations import pose_matrix, rotation_angle_between


@dataclass(frozen=True)
class ParityStats:
    """Per-arm FK parity figures (the ``fk_parity.json`` entry of ``ringseg replay``)."""

    samples: int
    max_position_error_mm: float
    median_position_error_mm: float
    max_orientation_error_mrad: float
    median_orientation_error_mrad: float
    reference: str  # "local/measured_cp" or "measured_cp (base frame estimated)"
    base_frame: list | None = None  # the estimated 4x4 base frame, rows
    #: samples beyond 0.1 mm or 1 mrad as paired
    samples_over_bounds: int = 0
    #: the same figures when each recorded pose may belong to any instant within ``tolerance_s`` of its
    #: sample (the pairing offset the reader met, or half a sample without stamps); see docs/twin.md
    timing_tolerant: dict | None = None
    #: per-sample errors (not written to JSON): time (s), as paired, and timing-tolerant
    time: np.ndarray | None = field(default=None, repr=False, compare=False)
    position_error_mm: np.ndarray | None = field(default=None, repr=False, compare=False)
    orientation_error_mrad: np.ndarray | None = field(default=None, repr=False, compare=False)
    tolerant_position_error_mm: np.ndarray | None = field(default=None, repr=False, compare=False)
    tolerant_orientation_error_mrad: np.ndarray | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict:
        """The JSON entry: every figure, no per-sample array."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name not in _PER_SAMPLE}


_PER_SAMPLE = frozenset({"time", "position_error_mm", "orientation_error_mrad", "tolerant_position_error_mm",
                         "tolerant_orientation_error_mrad"})

#: The acceptance bounds of FK parity.
BOUND_MM, BOUND_MRAD = 0.1, 1.0


def _errors(T_a: np.ndarray, T_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    dp = np.linalg.norm(T_a[..., :3, 3] - T_b[..., :3, 3], axis=-1) * 1000.0
    da = rotation_angle_between(T_a[..., :3, :3], T_b[..., :3, :3]) * 1000.0
    return dp, da


def interpolate_poses(time: np.ndarray, T: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Poses (n, 4, 4) sampled at ``time`` interpolated at times ``at`` (m,) (clamped to the ends):
    positions linearly, rotations along the geodesic."""
    at = np.clip(at, time[0], time[-1])
    k = np.clip(np.searchsorted(time, at, side="right"), 1, len(time) - 1)
    w = (at - time[k - 1]) / np.maximum(time[k] - time[k - 1], 1e-12)
    R0, R1 = T[k - 1, :3, :3], T[k, :3, :3]
    rel = Rotation.from_matrix(np.swapaxes(R0, 1, 2) @ R1).as_rotvec()
    out = np.zeros((len(at), 4, 4))
    out[:, :3, :3] = R0 @ Rotation.from_rotvec(rel * w[:, None]).as_matrix()
    out[:, :3, 3] = (1 - w)[:, None] * T[k - 1, :3, 3] + w[:, None] * T[k, :3, 3]
    out[:, 3, 3] = 1.0
    return out


def tolerant_errors(time: np.ndarray, T_twin: np.ndarray, T_rec: np.ndarray, tolerance_s: float,
                    steps: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample (position mm, orientation mrad) errors when recorded pose i may belong to any instant
    in [t_i - tol, t_i + tol]: the offset (on a grid of 2 * steps + 1) minimising error / bound is chosen."""
    best_score = np.full(len(time), np.inf)
    best_dp, best_da = np.zeros(len(time)), np.zeros(len(time))
    offsets = np.linspace(-tolerance_s, tolerance_s, 2 * steps + 1) if tolerance_s > 0 else np.zeros(1)
    for eps in offsets:
        dp, da = _errors(interpolate_poses(time, T_twin, time + eps), T_rec)
        score = np.maximum(dp / BOUND_MM, da / BOUND_MRAD)
        better = score < best_score
        best_score[better], best_dp[better], best_da[better] = score[better], dp[better], da[better]
    return best_dp, best_da


def _summary(best_dp: np.ndarray, best_da: np.ndarray, tolerance_s: float) -> dict:
    return {"tolerance_s": float(tolerance_s), "max_position_error_mm": float(best_dp.max()),
            "median_position_error_mm": float(np.median(best_dp)), "max_orientation_error_mrad": float(best_da.max()),
            "samples_over_bounds": int(np.count_nonzero((best_dp > BOUND_MM) | (best_da > BOUND_MRAD)))}


def compare_poses(T_twin: np.ndarray, T_rec: np.ndarray, reference: str, base: np.ndarray | None = None,
                  time: np.ndarray | None = None, tolerance_s: float = 0.0) -> ParityStats:
    """Position (mm) and orientation (mrad) differences of two (n, 4, 4) pose arrays (and, given the
    sample ``time``, the timing-tolerant figures within ``tolerance_s``)."""
    if T_twin.shape != T_rec.shape or T_twin.ndim != 3 or len(T_twin) == 0:
        raise ParameterError("fk parity", f"expected two equal (n, 4, 4) pose arrays, got {T_twin.shape} and {T_rec.shape}")
    dp, da = _errors(T_twin, T_rec)
    tol, tdp, tda = None, None, None
    if time is not None and len(time) > 1:
        tdp, tda = tolerant_errors(np.asarray(time, float), T_twin, T_rec, tolerance_s)
        tol = _summary(tdp, tda, tolerance_s)
    return ParityStats(samples=len(dp), max_position_error_mm=float(dp.max()),
                       median_position_error_mm=float(np.median(dp)), max_orientation_error_mrad=float(da.max()),
                       median_orientation_error_mrad=float(np.median(da)), reference=reference,
                       base_frame=None if base is None else np.asarray(base).tolist(),
                       samples_over_bounds=int(np.count_nonzero((dp > BOUND_MM) | (da > BOUND_MRAD))),
                       timing_tolerant=tol, time=None if time is None else np.asarray(time, float),
                       position_error_mm=dp, orientation_error_mrad=da, tolerant_position_error_mm=tdp,
                       tolerant_orientation_error_mrad=tda)


def _project_rotation(M: np.ndarray) -> np.ndarray:
    U, _, Vt = np.linalg.svd(M)
    R = U @ Vt
    if np.linalg.det(R) < 0:
        U[:, -1] *= -1
        R = U @ Vt
    return R


def estimate_base_frame(T_fk: np.ndarray, T_measured: np.ndarray, trim: float = 4.0, iterations: int = 3) -> np.ndarray:
    """The constant (4, 4) base frame B with ``T_measured ~ B @ T_fk`` over (n, 4, 4) poses.

    Rotation: chordal mean of the per-sample ``R_m R_fk^T``; translation and a refined rotation by
    least squares on the positions (Kabsch); samples whose residual exceeds ``trim`` times the median
    are dropped and the fit repeated (robust to a few mis-paired samples).
    """
    R_i = T_measured[:, :3, :3] @ np.swapaxes(T_fk[:, :3, :3], 1, 2)
    keep = np.ones(len(T_fk), bool)
    p_f, p_m = T_fk[:, :3, 3], T_measured[:, :3, 3]
    B = np.eye(4)
    for _ in range(iterations):
        R = _project_rotation(R_i[keep].sum(axis=0))
        if p_f[keep].std(axis=0).max() > 1e-3:  # enough motion: fit the rotation to the positions too
            cf, cm = p_f[keep].mean(axis=0), p_m[keep].mean(axis=0)
            H = (p_f[keep] - cf).T @ (p_m[keep] - cm)
            R = _project_rotation(H.T)
        t = (p_m[keep] - p_f[keep] @ R.T).mean(axis=0)
        B[:3, :3], B[:3, 3] = R, t
        res = np.linalg.norm(p_f @ R.T + t - p_m, axis=1)
        med = float(np.median(res[keep]))
        new_keep = res <= max(trim * med, 1e-6)
        if new_keep.sum() < max(3, len(res) // 2) or np.array_equal(new_keep, keep):
            break
        keep = new_keep
    return B


def parity_for_arm(arm: ArmTrace, T_twin_rcm: np.ndarray, time: np.ndarray | None = None,
                   tolerance_s: float = 0.0) -> ParityStats | None:
    """Parity of one arm given the twin's jaw-pivot poses relative to its RCM (n, 4, 4); None if the
    recording has no Cartesian pose."""
    if arm.local_position is not None and arm.local_orientation is not None:
        T_rec = pose_matrix(arm.local_position, arm.local_orientation)
        return compare_poses(T_twin_rcm, T_rec, "local/measured_cp", time=time, tolerance_s=tolerance_s)
    if arm.position is not None and arm.orientation is not None:
        T_rec = pose_matrix(arm.position, arm.orientation)
        B = estimate_base_frame(T_twin_rcm, T_rec)
        return compare_poses(B @ T_twin_rcm, T_rec, "measured_cp (base frame estimated)", B, time=time,
                             tolerance_s=tolerance_s)
    return None


def pairing_tolerance(trace: Trace) -> float:
    """How far apart (s) a sample's joints and pose may have been taken: the largest pairing offset the
    reader met, or half a sample period when the file has no stamps to pair by."""
    met = float(trace.source.pairing_max_offset_s or 0.0)
    if met > 0:
        return met
    return 0.5 / trace.rate_hz if trace.rate_hz > 0 else 0.0


def fk_parity(trace: Trace, result, scene) -> dict[str, ParityStats]:
    """Arm -> :class:`ParityStats` for every replayed arm of ``result`` (a ``ReplayResult`` of
    ``trace`` in ``scene``) whose recording has Cartesian poses."""
    out = {}
    tol = pairing_tolerance(trace)
    for a, T_board in result.jaw_pivot.items():
        T_rcm = np.linalg.inv(scene.board_from_rcm[a]) @ T_board
        stats = parity_for_arm(trace.arms[a], T_rcm, np.asarray(trace.time, float), tol)
        if stats is not None:
            out[a] = stats
    return out


CLASSIC_CSV_COLUMNS = tuple(f"measured_q{i}" for i in range(1, 7)) + (
    "measured_x", "measured_y", "measured_z", "measured_rx", "measured_ry", "measured_rz")


def read_joint_pose_csv(path: str | Path, arm: str = "PSM1", rate_hz: float = 100.0) -> Trace:
    """A calibration CSV of joints and RCM-frame poses (``measured_q1..q6``, ``measured_x,y,z`` m,
    ``measured_rx,ry,rz`` rotation vector rad; e.g. shared/data/dvrk/classic_tool_fixed.csv) as a
    one-arm :class:`Trace` with joints and ``local_*`` poses. It has no stamps: ``rate_hz`` spaces them."""
    path = Path(path)
    try:
        header = path.read_text(encoding="utf-8").splitlines()[0].split(",")
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError, IndexError) as exc:
        raise InputFileError(path, f"cannot read a joints + pose CSV ({exc})") from None
    cols = {name.strip(): i for i, name in enumerate(header)}
    missing = [c for c in CLASSIC_CSV_COLUMNS if c not in cols]
    if missing:
        raise InputFileError(path, f"expected columns {', '.join(CLASSIC_CSV_COLUMNS)}; missing {', '.join(missing)}")
    v = data[:, [cols[c] for c in CLASSIC_CSV_COLUMNS]]
    if not np.all(np.isfinite(v)):
        raise InputFileError(path, "expected finite numbers in every joint and pose column")
    quat = Rotation.from_rotvec(v[:, 9:12]).as_quat()
    from ringseg.core.rotations import continuous_quaternions
    from ringseg.io.validate import check_plausible

    arm_trace = ArmTrace(name=arm, joints=v[:, :6].copy(), local_position=v[:, 6:9].copy(),
                         local_orientation=continuous_quaternions(quat), joint_names_recorded=CLASSIC_CSV_COLUMNS[:6])
    trace = Trace(time=np.arange(len(v)) / rate_hz, arms={arm: arm_trace},
                  source=Provenance(path=str(path), format="csv",
                                    warnings=(f"no stamps in the file: samples spaced at {rate_hz} Hz",)))
    check_plausible(trace, str(path))  # the bounds every reader applies (huge values never reach the twin)
    return trace


def plot_parity(stats: dict[str, ParityStats], path: str | Path) -> Path:
    """A PNG of each arm's per-sample position (mm) and orientation (mrad) errors over time, as paired
    and timing-tolerant, with the 0.1 mm / 1 mrad bounds (written atomically)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ringseg.core.atomic import write_with

    arms = [a for a, s in stats.items() if s.position_error_mm is not None]
    fig, axes = plt.subplots(2, max(1, len(arms)), figsize=(6 * max(1, len(arms)), 5.5), squeeze=False)
    for k, a in enumerate(arms):
        s = stats[a]
        t = s.time if s.time is not None else np.arange(s.samples)
        for row, (strict, tol, bound, unit) in enumerate([
                (s.position_error_mm, s.tolerant_position_error_mm, BOUND_MM, "position error (mm)"),
                (s.orientation_error_mrad, s.tolerant_orientation_error_mrad, BOUND_MRAD, "orientation error (mrad)")]):
            ax = axes[row, k]
            ax.plot(t, strict, lw=0.7, label="as paired")
            if tol is not None:
                ax.plot(t, tol, lw=0.7, label="within the pairing offset")
            ax.axhline(bound, color="r", ls="--", lw=0.8, label="bound")
            ax.set_yscale("symlog", linthresh=bound / 100)
            ax.set_ylim(bottom=0)
            ax.set_ylabel(unit)
            ax.set_xlabel("time (s)")
            ax.set_title(f"{a}: {s.reference}" if row == 0 else "")
            ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    try:
        return write_with(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    finally:
        plt.close(fig)
