"""Touches found without a touch file (``calibrate --auto``): the moments a jaw tip is still at a
point of the scene's known geometry.

A still is a span of at least :data:`MIN_STILL_S` in which the tip's speed stays under
:data:`STILL_SPEED_MPS`. Each arm's stills are matched to the scene's named points
(:func:`ringseg.calibration.touches.scene_points`) by iterated nearest points (ICP): under the
current ``board_from_rcm`` each still takes its nearest point within :data:`GATE_M`, the pose is
re-fitted to the matches, and again until the matches stay the same. The starting pose is the
scene's, so a scene within a few centimetres and degrees of the truth converges.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ringseg.calibration.rigid import rigid_fit, spread_off_line
from ringseg.calibration.touches import MAX_RESIDUAL_M, MIN_SPREAD_M, Touch, scene_points
from ringseg.io.scene import Scene

#: A still tip moves slower than this (m/s) ...
STILL_SPEED_MPS = 0.003
#: ... for at least this long (s).
MIN_STILL_S = 0.5
#: A still farther than this (m) from every scene point under the current pose is no touch.
GATE_M = 0.03


def tip_speed(tips: np.ndarray, time: np.ndarray, min_s: float = MIN_STILL_S) -> np.ndarray:
    """(n,) speed (m/s) of the tip ``tips`` (n, 3) m on ``time`` (n,) s: its least-squares slope over
    ``min_s`` (a still lasts that long; a Savitzky-Golay first derivative of order 1). White sensor
    noise of sigma m per sample leaves about 3.5 sigma / (min_s^1.5 rate^0.5) m/s per axis on it
    (0.3 mm/s for 0.3 mm at 100 Hz), where a 0.2 s central difference leaves 7 sigma per second (2.1 mm/s)."""
    from scipy.signal import savgol_filter

    n = len(time)
    dt = float(np.median(np.diff(time)))
    w = max(3, min(2 * round(min_s / dt / 2) + 1, n if n % 2 else n - 1))
    return np.linalg.norm(savgol_filter(np.asarray(tips, dtype=float), w, 1, deriv=1, delta=dt, axis=0,
                                        mode="interp"), axis=1)


def slow_runs(tips: np.ndarray, time: np.ndarray, speed_mps: float = STILL_SPEED_MPS,
              window_s: float = MIN_STILL_S) -> list[tuple[float, float]]:
    """Every (start, end) span (s) of consecutive samples at which the tip ``tips`` (n, 3) m on
    ``time`` (n,) s moves slower than ``speed_mps`` (:func:`tip_speed` over ``window_s``)."""
    if len(time) < 3:
        return []
    still = np.concatenate([[False], tip_speed(tips, time, window_s) < speed_mps, [False]])
    edges = np.flatnonzero(np.diff(still.astype(int)))
    return [(float(time[a]), float(time[b - 1])) for a, b in zip(edges[::2], edges[1::2])]


def still_spans(tips: np.ndarray, time: np.ndarray, speed_mps: float = STILL_SPEED_MPS,
                min_s: float = MIN_STILL_S) -> list[tuple[float, float]]:
    """The :func:`slow_runs` of the tip ``tips`` (n, 3) m on ``time`` (n,) s lasting at least ``min_s``."""
    return [(a, b) for a, b in slow_runs(tips, time, speed_mps, min_s) if b - a >= min_s]


def find_touches(scene: Scene, tips_rcm: Mapping[str, np.ndarray], time: np.ndarray,
                 gate_m: float = GATE_M, rounds: int = 20) -> list[Touch]:
    """The touches of each arm of ``tips_rcm`` (arm -> (n, 3) jaw tips, RCM frame, m, on ``time``):
    its stills matched to the scene's points (see the module's text), one still per point while
    matching (the closest keeps it). Once 3 or more non-collinear points fix the pose, a touch is
    every still within :data:`~ringseg.calibration.touches.MAX_RESIDUAL_M` of a point under it: a
    point touched again counts again, a rest above a point (within the gate, not on it) does not."""
    names, pts = zip(*scene_points(scene).items())
    P = np.array(pts)
    out: list[Touch] = []
    for arm, tips in tips_rcm.items():
        if arm not in scene.board_from_rcm:
            continue
        spans = still_spans(tips, time)
        if not spans:
            continue
        meds = np.array([np.median(tips[(time >= a) & (time <= b)], axis=0) for a, b in spans])
        T = np.asarray(scene.board_from_rcm[arm], dtype=float)
        match: dict[int, int] = {}
        for _ in range(rounds):
            board = meds @ T[:3, :3].T + T[:3, 3]
            d = np.linalg.norm(board[:, None, :] - P[None], axis=2)
            new: dict[int, int] = {}
            for s in np.argsort(d.min(axis=1)):
                k = int(np.argmin(d[s]))
                if d[s, k] <= gate_m and k not in new.values():
                    new[int(s)] = k
            if new == match:
                break
            match = new
            if len(match) >= 3 and spread_off_line(P[list(match.values())]) >= MIN_SPREAD_M:
                T, _ = rigid_fit(meds[list(match)], P[list(match.values())])
        if len(match) >= 3 and spread_off_line(P[list(match.values())]) >= MIN_SPREAD_M:
            d = np.linalg.norm((meds @ T[:3, :3].T + T[:3, 3])[:, None, :] - P[None], axis=2)
            match = {s: int(np.argmin(d[s])) for s in range(len(spans)) if d[s].min() <= MAX_RESIDUAL_M}
        out += [Touch(spans[s][0], spans[s][1], names[k], arm) for s, k in sorted(match.items())]
    return out


def no_touch_reason(scene: Scene, tips_rcm: Mapping[str, np.ndarray], time: np.ndarray,
                    gate_m: float = GATE_M) -> str:
    """Why :func:`find_touches` finds no touch, per arm, in one line: never still (with its slowest
    speed), or still only away from the scene's points (with the nearest distance under the scene's pose)."""
    P = np.array(list(scene_points(scene).values()))
    parts = []
    for arm, tips in tips_rcm.items():
        spans = still_spans(tips, time)
        if not spans:
            longest = max((b - a for a, b in slow_runs(tips, time)), default=0.0)
            parts.append(f"{arm} is never still: slower than {1000 * STILL_SPEED_MPS:.0f} mm/s for at most "
                         f"{longest:.2f} s at a time (a touch rests {MIN_STILL_S} s or more)")
            continue
        T = np.asarray(scene.board_from_rcm[arm], dtype=float)
        meds = np.array([np.median(tips[(time >= a) & (time <= b)], axis=0) for a, b in spans]) @ T[:3, :3].T + T[:3, 3]
        near = 1000 * float(np.linalg.norm(meds[:, None, :] - P[None], axis=2).min())
        parts.append(f"{arm} is still {len(spans)} times, at best {near:.0f} mm from a point of the scene "
                     f"(a touch is within {1000 * gate_m:.0f} mm)")
    return "; ".join(parts)
