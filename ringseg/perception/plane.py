"""The board plane by RANSAC (vectorised numpy), and the base centre p_b from the plate's outline."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ringseg.perception.fitting import cross_rows


@dataclass(frozen=True)
class PlaneFit:
    """Plane n . x = d (unit ``normal`` with n_z >= 0, board frame), its inliers and RMS (m)."""

    normal: np.ndarray
    d: float
    inliers: np.ndarray
    rms: float

    @property
    def tilt_rad(self) -> float:
        """Angle between the plane's normal and the board's z axis."""
        return float(np.arccos(np.clip(self.normal[2], -1.0, 1.0)))


def fit_plane(points: np.ndarray, threshold: float = 0.002, iterations: int = 48, max_score_points: int = 800,
              rng: np.random.Generator | None = None) -> PlaneFit | None:
    """RANSAC plane through (n, 3) points (m): ``iterations`` 3-point hypotheses scored at once on at
    most ``max_score_points`` of the points, the best refined by least squares on its inliers.
    None when fewer than 3 points."""
    pts = np.asarray(points, dtype=float)
    if len(pts) < 3:
        return None
    rng = rng or np.random.default_rng(0)
    sub = pts if len(pts) <= max_score_points else pts[rng.choice(len(pts), max_score_points, replace=False)]
    idx = rng.integers(0, len(sub), size=(iterations, 3))
    a, b, c = sub[idx[:, 0]], sub[idx[:, 1]], sub[idx[:, 2]]
    n = cross_rows(b - a, c - a)
    norm = np.linalg.norm(n, axis=1)
    ok = norm > 1e-12
    if not np.any(ok):
        return None
    n = n[ok] / norm[ok, None]
    d = np.einsum("ij,ij->i", n, a[ok])
    counts = (np.abs(sub @ n.T - d) < threshold).sum(axis=0)
    best = int(np.argmax(counts))
    inl = np.abs(pts @ n[best] - d[best]) < threshold
    q = pts[inl]
    centroid = q.mean(axis=0)
    _, _, vt = np.linalg.svd(q - centroid, full_matrices=False)
    normal = vt[2] if vt[2][2] >= 0 else -vt[2]
    dd = float(normal @ centroid)
    inl = np.abs(pts @ normal - dd) < threshold
    rms = float(np.sqrt(np.mean((pts[inl] @ normal - dd) ** 2))) if inl.any() else float("nan")
    return PlaneFit(normal=normal, d=dd, inliers=inl, rms=rms)


def plate_centre(points: np.ndarray, plane: PlaneFit, threshold: float = 0.002) -> np.ndarray | None:
    """Centre (3,) of the smallest rectangle enclosing those of ``points`` (e.g. the plate's outline)
    within ``threshold`` of the plane, on the plane (m); None when fewer than 3 are."""
    q = points[np.abs(points @ plane.normal - plane.d) < threshold]
    if len(q) < 3:
        return None
    rect = cv2.minAreaRect(q[:, :2].astype(np.float32))
    cx, cy = rect[0]
    n = plane.normal
    cz = (plane.d - n[0] * cx - n[1] * cy) / n[2] if abs(n[2]) > 1e-9 else float(np.mean(q[:, 2]))
    return np.array([cx, cy, cz], dtype=float)
