"""Least-squares rigid registration (Kabsch/Umeyama without scale) of paired 3-D points."""

from __future__ import annotations

import numpy as np

from ringseg.core.errors import ParameterError


def rigid_fit(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rigid transform T (4, 4) minimising sum |R src_i + t - dst_i|^2, and each point's residual
    |T src_i - dst_i| (n,) in the units of the points.

    ``src``, ``dst``: (n, 3) paired points, n >= 3. The rotation is the SVD solution (Kabsch; a
    reflection is turned into the nearest rotation), the translation maps the centroids.
    """
    p, q = np.asarray(src, dtype=float), np.asarray(dst, dtype=float)
    if p.shape != q.shape or p.ndim != 2 or p.shape[1] != 3 or len(p) < 3:
        raise ParameterError("points", f"expected two (n, 3) arrays with n >= 3, got {p.shape} and {q.shape}")
    pc, qc = p.mean(axis=0), q.mean(axis=0)
    H = (p - pc).T @ (q - qc)
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
    R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, qc - R @ pc
    res = np.linalg.norm(p @ R.T + T[:3, 3] - q, axis=1)
    return T, res


def spread_off_line(points: np.ndarray) -> float:
    """RMS distance (units of the points) of ``points`` (n, 3) from their best-fit line: 0 for
    collinear points (a rotation about that line would be undetermined)."""
    x = np.asarray(points, dtype=float)
    s = np.linalg.svd(x - x.mean(axis=0), compute_uv=False)
    return float(np.sqrt((s[1:] ** 2).sum() / len(x))) if len(x) >= 2 else 0.0
