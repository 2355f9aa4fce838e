"""Peg recognition by RANSAC (vectorised numpy): vertical capped cylinders ending at a tip, in the
board-frame points of one colour (m).

Hypotheses (vertical axes through random points) are scored all at once as (K, N) arrays; the best
few are refined in turn (top face, side circle) until one is accepted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ringseg.perception.fitting import differences, subset


@dataclass(frozen=True)
class PegFit:
    """A vertical peg: ``tip`` (3,) p_pc (axis x, y and the top's z), inlier mask, RMS of the side
    points' distance to the cylinder (m), visible ``extent`` in z (m), ``confidence`` in [0, 1]."""

    tip: np.ndarray
    inliers: np.ndarray
    rms: float
    extent: float
    confidence: float


def _contiguous_top(z: np.ndarray, gap: float) -> float:
    """Top of the run of z values that starts at the lowest and has no gap larger than ``gap``."""
    zs = np.sort(z)
    breaks = np.nonzero(np.diff(zs) > gap)[0]
    return float(zs[breaks[0]] if len(breaks) else zs[-1])


def _top_mode(z: np.ndarray, start: float, bandwidth: float, iterations: int = 8) -> float:
    """Mean-shift (Gaussian kernel) from ``start`` down to the density mode of the flat top face."""
    m = start
    for _ in range(iterations):
        w = np.exp(-0.5 * ((z - m) / bandwidth) ** 2)
        if w.sum() < 1e-9:
            break
        m_new = float(w @ z / w.sum())
        if abs(m_new - m) < 2e-5:
            return m_new
        m = m_new
    return m


def _circle_fixed_radius(xy: np.ndarray, a0: np.ndarray, radius: float, iterations: int = 8) -> tuple[np.ndarray, float]:
    """Gauss-Newton centre (2,) of a circle of known radius through (n, 2) points; and the RMS (m)."""
    a = a0.astype(float).copy()
    for _ in range(iterations):
        d = xy - a
        rho = np.maximum(np.linalg.norm(d, axis=1), 1e-9)
        r = rho - radius
        J = -d / rho[:, None]
        A = J.T @ J
        g = -(J.T @ r)
        det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        if abs(det) < 1e-18:
            break
        step = np.array([A[1, 1] * g[0] - A[0, 1] * g[1], A[0, 0] * g[1] - A[1, 0] * g[0]]) / det
        a += step
        if np.linalg.norm(step) < 1e-6:
            break
    rho = np.linalg.norm(xy - a, axis=1)
    return a, float(np.sqrt(np.mean((rho - radius) ** 2)))


def fit_peg(points: np.ndarray, peg_radius: float, search_radius: float, *, candidates: int = 32,
            min_points: int = 12, min_extent: float = 0.006, max_height: float = 0.08,
            peg_height: float | None = None, height_tolerance: float = 0.004,
            bottom_fraction: float = 0.6, gap: float = 0.008, max_rms: float = 0.0012,
            top_band: float = 0.0012, min_top_points: int = 6, max_score_points: int = 400,
            camera_xy: np.ndarray | None = None, tries: int = 4,
            rng: np.random.Generator | None = None) -> tuple[PegFit | None, str]:
    """Find one vertical peg in (N, 3) points: (fit, "") or (None, why not).

    RANSAC over vertical axes: ``candidates`` axes through random points' x, y (points near
    ``peg_height`` when it is given), each scored by the points within ``search_radius`` of it in
    x, y. The best ``tries`` distinct axes are refined in turn until one is accepted: the top is the end of the
    contiguous run of z from the lowest point (a gap > ``gap`` ends it), the tip's z the density mode
    of the flat top face (mean shift of width ``top_band``), the axis x, y the centroid of the top
    face (alone when it is fully seen, ``3 * min_top_points``), else averaged with a fixed-radius
    circle fit to the side points (started on the far side of the
    points as seen from ``camera_xy``).

    Accepted when the top face is a disc of the peg's radius (or, seen from the side, the visible
    part spans ``min_extent`` and reaches down towards the board), the side fits a cylinder
    (``max_rms``), and the tip is within ``height_tolerance`` of ``peg_height`` when that is given.
    """
    n = len(points)
    if n < min_points:
        return None, f"too few points ({n} < {min_points})"
    rng = rng or np.random.default_rng(0)
    pool = points
    if peg_height is not None:
        pool = points[np.abs(points[:, 2] - peg_height) < height_tolerance]
        if len(pool) == 0:
            return None, f"no points near the pegs' height ({peg_height * 1e3:.0f} mm)"
    cand = pool[rng.choice(len(pool), size=min(candidates, len(pool)), replace=False), :2]
    sub = points[subset(n, max_score_points, rng)]
    diff = differences(sub[:, :2], cand)
    score = (np.einsum("knj,knj->kn", diff, diff) < search_radius ** 2).sum(axis=1) * (n / len(sub))
    why = "no vertical cylinder among the points"
    tried: list[np.ndarray] = []
    for k in np.argsort(-score, kind="stable"):
        if score[k] < min_points or len(tried) >= tries:
            break
        if any(np.sum((cand[k] - t) ** 2) < peg_radius ** 2 for t in tried):
            continue
        tried.append(cand[k])
        fit, why = _peg_at(points, cand[k], peg_radius, search_radius, min_points=min_points,
                           min_extent=min_extent, max_height=max_height, peg_height=peg_height,
                           height_tolerance=height_tolerance, bottom_fraction=bottom_fraction, gap=gap,
                           max_rms=max_rms, top_band=top_band, min_top_points=min_top_points,
                           camera_xy=camera_xy)
        if fit is not None:
            return fit, ""
    return None, why


def _peg_at(points: np.ndarray, a: np.ndarray, peg_radius: float, search_radius: float, *, min_points: int,
            min_extent: float, max_height: float, peg_height: float | None, height_tolerance: float,
            bottom_fraction: float, gap: float, max_rms: float, top_band: float, min_top_points: int,
            camera_xy: np.ndarray | None, core_margin: float = 0.0015) -> tuple[PegFit | None, str]:
    """Refine and check the peg hypothesis whose axis passes near (x, y) = ``a`` (see :func:`fit_peg`).

    Only points within ``peg_radius + core_margin`` of the axis count as the peg's (a ring around
    the peg, even off-centre, stays outside); same-coloured points at the tip's height around that
    core mean the "top face" is part of something wider (a ring held at the pegs' height).
    """
    z = points[:, 2]
    xy = points[:, :2]
    da = xy - a
    near = np.einsum("nj,nj->n", da, da) < search_radius ** 2
    q = points[near]
    if len(q) < min_points:
        return None, f"too few points on the peg ({len(q)} < {min_points})"
    if peg_height is not None:  # the flat top nearest the nominal height
        band = q[np.abs(q[:, 2] - peg_height) < height_tolerance, 2]
        if len(band) == 0:
            return None, f"no points near the pegs' height ({peg_height * 1e3:.0f} mm)"
        z_tip = _top_mode(band, peg_height, top_band)
    else:
        z_top = _contiguous_top(q[:, 2], gap)
        z_tip = _top_mode(q[q[:, 2] <= z_top + 1e-9, 2], z_top, top_band)
    core_r2 = (peg_radius + core_margin) ** 2
    rms, n_top = 0.0, 0
    for it in range(2):
        top = near & (np.abs(z - z_tip) < 2 * top_band)
        n_top = int(top.sum())
        a_top = xy[top].mean(axis=0) if n_top >= min_top_points else None
        guess = a_top if a_top is not None else a
        dg = xy - guess
        core = np.einsum("nj,nj->n", dg, dg) < core_r2
        side = core & (z < z_tip - 2 * top_band)
        n_side = int(side.sum()) if n_top < 3 * min_top_points else 0  # a full top face places the axis alone
        if n_side >= 8:
            start = a_top
            if start is None:
                c = xy[side].mean(axis=0)
                away = c - camera_xy if camera_xy is not None else np.zeros(2)
                nrm = np.linalg.norm(away)
                start = c + (np.pi / 4) * peg_radius * away / nrm if nrm > 1e-9 else c
            a_side, rms = _circle_fixed_radius(xy[side], start, peg_radius)
            w_top = n_top if a_top is not None else 0
            a = (a_side * n_side + (a_top * w_top if a_top is not None else 0.0)) / (n_side + w_top)
        elif a_top is not None:
            a, rms = a_top, 0.0
        else:
            return None, "neither a top face nor a side of a cylinder"
        da = xy - a
        d2 = np.einsum("nj,nj->n", da, da)
        core = d2 < core_r2
        zc = z[core & (z <= z_tip + 2 * top_band)]
        if len(zc) == 0:
            return None, "no points on the refined axis"
        z_tip = _top_mode(zc, z_tip, top_band)
        near = d2 < search_radius ** 2
        if n_side < 8:
            break  # the top face alone placed the axis: a second pass changes nothing
    top = core & (np.abs(z - z_tip) < 2 * top_band)
    n_top = int(top.sum())
    inl = core & (z <= z_tip + 2 * top_band)
    zq = z[inl]
    extent = float(z_tip - zq.min())
    has_top = n_top >= min_top_points
    around = int((near & ~core & (np.abs(z - z_tip) < 2 * top_band)).sum())
    if z_tip > max_height:
        return None, f"cylinder top at {z_tip * 1e3:.0f} mm is above the highest peg ({max_height * 1e3:.0f} mm)"
    if peg_height is not None and abs(z_tip - peg_height) > height_tolerance:
        return None, (f"cylinder top at {z_tip * 1e3:.1f} mm, a peg's is at {peg_height * 1e3:.1f} "
                      f"+- {height_tolerance * 1e3:.0f} mm")
    if has_top and around > max(4, 0.25 * n_top):
        return None, f"the top face continues beyond a peg's radius ({around} points around it)"
    if not has_top and (extent < min_extent or zq.min() > bottom_fraction * z_tip):
        return None, f"no top face and the side spans {extent * 1e3:.1f} mm from {zq.min() * 1e3:.0f} mm"
    if rms > max_rms:
        return None, f"points do not fit a vertical cylinder (rms {rms * 1e3:.2f} mm)"
    evidence = min(1.0, n_top / (3 * min_top_points)) if has_top else min(1.0, extent / (3 * min_extent))
    conf = float(evidence * np.clip(1 - rms / (2 * max_rms), 0, 1) * min(1.0, int(inl.sum()) / (3 * min_points)))
    return PegFit(tip=np.array([a[0], a[1], z_tip]), inliers=inl, rms=rms, extent=extent, confidence=conf), ""
