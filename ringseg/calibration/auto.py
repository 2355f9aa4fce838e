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
from ringseg.calibration.touches import MIN_SPREAD_M, Touch, scene_points
from ringseg.io.scene import Scene

#: A still tip moves slower than this (m/s) ...
STILL_SPEED_MPS = 0.003
#: ... for at least this long (s).
MIN_STILL_S = 0.5
#: A still farther than this (m) from every scene point under the current pose is no touch.
GATE_M = 0.03


def still_spans(tips: np.ndarray, time: np.ndarray, speed_mps: float = STILL_SPEED_MPS,
                min_s: float = MIN_STILL_S) -> list[tuple[float, float]]:
    """(start, end) spans (s) in which the tip ``tips`` (n, 3) m on ``time`` (n,) s moves slower than
    ``speed_mps`` for at least ``min_s``; speeds over a 0.2 s window (noise averaged out)."""
    n = len(time)
    if n < 3:
        return []
    dt = float(np.median(np.diff(time)))
    w = max(1, int(round(0.1 / dt)))
    lo, hi = np.clip(np.arange(n) - w, 0, n - 1), np.clip(np.arange(n) + w, 0, n - 1)
    speed = np.linalg.norm(tips[hi] - tips[lo], axis=1) / np.maximum(time[hi] - time[lo], dt)
    still = speed < speed_mps
    spans, i = [], 0
    while i < n:
        if still[i]:
            j = i
            while j + 1 < n and still[j + 1]:
                j += 1
            if time[j] - time[i] >= min_s:
                spans.append((float(time[i]), float(time[j])))
            i = j + 1
        else:
            i += 1
    return spans


def find_touches(scene: Scene, tips_rcm: Mapping[str, np.ndarray], time: np.ndarray,
                 gate_m: float = GATE_M, rounds: int = 20) -> list[Touch]:
    """The touches of each arm of ``tips_rcm`` (arm -> (n, 3) jaw tips, RCM frame, m, on ``time``):
    its stills matched to the scene's points (see the module's text); each point touched once (the
    closest still keeps it)."""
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
        out += [Touch(spans[s][0], spans[s][1], names[k], arm) for s, k in sorted(match.items())]
    return out
