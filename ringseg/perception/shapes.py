"""Shape recognition by RANSAC (vectorised numpy): rings (a circle of radius rr in 3-D, seen as the
surface of a torus of tube radius rt) and pegs (vertical capped cylinders ending at a tip).

Both work on the board-frame points of one colour (m). Hypotheses are scored all at once as
(K, N) arrays; the best is refined by least squares on its inliers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RingFit:
    """A ring: ``centre`` (3,) p_rc, unit ``normal`` (3,), inlier mask over the input points, RMS
    distance to the torus surface (m), ``coverage`` = fraction of 16 angular bins around the circle
    holding inliers, ``confidence`` in [0, 1]."""

    centre: np.ndarray
    normal: np.ndarray
    inliers: np.ndarray
    rms: float
    coverage: float
    confidence: float


@dataclass(frozen=True)
class PegFit:
    """A vertical peg: ``tip`` (3,) p_pc (axis x, y and the top's z), inlier mask, RMS of the side
    points' distance to the cylinder (m), visible ``extent`` in z (m), ``confidence`` in [0, 1]."""

    tip: np.ndarray
    inliers: np.ndarray
    rms: float
    extent: float
    confidence: float


def circles_through(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Circles through point triples (K, 3) each: centres (K, 3), unit normals (K, 3), radii (K,).
    Collinear triples give non-finite values."""
    u, v = a - c, b - c
    w = np.cross(u, v)
    w2 = np.einsum("ij,ij->i", w, w)
    with np.errstate(divide="ignore", invalid="ignore"):
        num = np.cross(np.einsum("ij,ij->i", u, u)[:, None] * v - np.einsum("ij,ij->i", v, v)[:, None] * u, w)
        centre = c + num / (2.0 * w2[:, None])
        normal = w / np.sqrt(w2)[:, None]
    return centre, normal, np.linalg.norm(centre - c, axis=1)


def torus_distance(points: np.ndarray, centre: np.ndarray, normal: np.ndarray, radius: float) -> np.ndarray:
    """Distance of points to circles (centre, unit normal, radius): points (N, 3) with one circle
    ((3,), (3,)) -> (N,); with K circles ((K, 3), (K, 3)) -> (K, N)."""
    diff = points[None, :, :] - np.atleast_2d(centre)[:, None, :]
    h = np.einsum("knj,kj->kn", diff, np.atleast_2d(normal))
    rho = np.sqrt(np.maximum(np.einsum("knj,knj->kn", diff, diff) - h * h, 0.0))
    d = np.sqrt((rho - radius) ** 2 + h * h)
    return d[0] if np.ndim(centre) == 1 else d


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two (3,) vectors (np.cross is slow on tiny arrays)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _tangents(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors spanning the plane normal to ``normal``."""
    n = normal
    e1 = np.array([0.0, n[2], -n[1]]) if abs(n[0]) < 0.9 else np.array([-n[2], 0.0, n[0]])
    e1 = e1 / np.sqrt(e1 @ e1)
    return e1, _cross(n, e1)


def refine_circle(points: np.ndarray, centre: np.ndarray, normal: np.ndarray, radius: float,
                  tube_radius: float, huber: float, iterations: int = 4,
                  fit_tube: bool = False, viewpoint: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """Robust (Huber-weighted) Gauss-Newton fit of a circle's centre (3,) and unit normal (3,) to
    points on the surface of a torus (residual: distance to the circle - tube radius), with an
    analytic Jacobian; the normal is updated by small rotations in its tangent plane. With
    ``fit_tube`` the tube radius is a free parameter too (depth noise folded about the tube's centre
    line then widens the tube instead of shifting the centre).

    With ``viewpoint`` (the camera centre, (3,)) the residual is measured along each point's viewing
    ray, to the camera-facing side of the tube (locally a sphere of the tube's radius about the
    nearest centre-line point), where the ray meets it: depth noise moves points along their rays,
    and the geometric distance of such points is biased when the noise is not small against the tube
    (by +0.7 mm towards the camera for 1.2 mm noise on a 2 mm tube). Points whose ray misses the tube
    keep the geometric residual. Returns (centre, normal, tube radius)."""
    c = np.asarray(centre, float).copy()
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    rt = float(tube_radius)
    m = 6 if fit_tube else 5
    rays = None
    if viewpoint is not None:
        rays = points - np.asarray(viewpoint, float)
        rays /= np.sqrt(np.einsum("ij,ij->i", rays, rays))[:, None]
    for _ in range(iterations):
        d = points - c
        h = d @ n
        radial = d - h[:, None] * n
        rho = np.maximum(np.sqrt(np.einsum("ij,ij->i", radial, radial)), 1e-9)
        u = radial / rho[:, None]
        s = rho - radius
        D = np.maximum(np.sqrt(s * s + h * h), 1e-9)
        r = D - rt
        e1, e2 = _tangents(n)
        k = h * radius / (D * rho)
        J = np.empty((len(points), m))
        J[:, :3] = -(s / D)[:, None] * u - (h / D)[:, None] * n
        J[:, 3] = k * (d @ e1)
        J[:, 4] = k * (d @ e2)
        if fit_tube:
            J[:, 5] = -1.0
        if rays is not None:
            pq = d - radius * u  # from the nearest centre-line point to the point
            b = np.einsum("ij,ij->i", rays, pq)
            disc = b * b - (D * D - rt * rt)
            hit = (disc >= 0) & (b < 0)
            cos = np.maximum(-b / D, 0.2)
            r = np.where(hit, -b - np.sqrt(np.maximum(disc, 0.0)), r)  # signed like D - rt
            J[:, :5] *= np.where(hit, 1.0 / cos, 1.0)[:, None]
        w = np.where(np.abs(r) <= huber, 1.0, huber / np.maximum(np.abs(r), 1e-12))
        Jw = J * w[:, None]
        try:
            step = np.linalg.solve(Jw.T @ J + 1e-12 * np.eye(m), -(Jw.T @ r))
        except np.linalg.LinAlgError:
            break
        c = c + step[:3]
        n = n + step[3] * e1 + step[4] * e2
        n /= np.linalg.norm(n)
        if fit_tube:
            rt = float(np.clip(rt + step[5], 0.25 * tube_radius, 4.0 * tube_radius))
        if abs(step[:3]).max() < 5e-6 and abs(step[3:5]).max() < 5e-4:
            break
    return c, (n if n[2] >= 0 else -n), rt


def _plane_circle(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A circle guess for points around a ring: normal by PCA (eigenvector of the smallest eigenvalue
    of the 3x3 scatter), centre by an algebraic (Kasa) circle fit in that plane."""
    m = q.mean(axis=0)
    d = q - m
    _, vecs = np.linalg.eigh(d.T @ d)
    n = vecs[:, 0] if vecs[2, 0] >= 0 else -vecs[:, 0]
    e1, e2 = _tangents(n)
    x, y = d @ e1, d @ e2
    A = np.column_stack([x, y, np.ones_like(x)])
    sol = np.linalg.solve(A.T @ A + 1e-15 * np.eye(3), -(A.T @ (x * x + y * y)))
    return m - 0.5 * sol[0] * e1 - 0.5 * sol[1] * e2, n


def _best_of(q: np.ndarray, starts: list[tuple[np.ndarray, np.ndarray]], radius: float, tube_radius: float,
             huber: float, tolerance: float, good_fraction: float = 0.85,
             viewpoint: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """Refine from each start in turn; stop at the first that puts ``good_fraction`` of the points
    within ``tolerance`` of the torus; else keep the result of lowest Huber cost."""
    best, best_cost = (*starts[0], tube_radius), np.inf
    for c0, n0 in starts:
        if not (np.all(np.isfinite(c0)) and np.all(np.isfinite(n0))):
            continue
        c, n, rt = refine_circle(q, c0, n0, radius, tube_radius, huber, viewpoint=viewpoint)
        r = np.abs(torus_distance(q, c, n, radius) - rt)
        cost = float(np.sum(np.where(r <= huber, 0.5 * r * r, huber * (r - 0.5 * huber))))
        if cost < best_cost:
            best, best_cost = (c, n, rt), cost
        if np.mean(r < tolerance) >= good_fraction:
            break
    return best


def _arc_coverage(points: np.ndarray, centre: np.ndarray, normal: np.ndarray, bins: int = 16) -> float:
    e1, e2 = _tangents(normal)
    d = points - centre
    ang = np.arctan2(d @ e2, d @ e1)
    occupied = np.unique(((ang + np.pi) / (2 * np.pi) * bins).astype(int) % bins)
    return len(occupied) / bins


def _subset(n: int, k: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of about ``k`` of ``n`` items: all when n <= k, else an evenly strided sample with a
    random offset (cheaper than a random choice; the points come in image order, so it is spread)."""
    if n <= k:
        return np.arange(n)
    step = n / k
    return (np.arange(k) * step + rng.uniform(0, step)).astype(int)


def fit_ring(points: np.ndarray, ring_radius: float, tube_radius: float, *, iterations: int = 32,
             tolerance: float = 0.0015, min_points: int = 25, min_coverage: float = 0.3,
             max_rms: float = 0.0012, max_score_points: int = 160, viewpoint: np.ndarray | None = None,
             rng: np.random.Generator | None = None) -> tuple[RingFit | None, str]:
    """Find one ring in (N, 3) points: (fit, "") or (None, why not).

    RANSAC: ``iterations`` circles through 3 random points, kept if their radius is within a
    tube radius of ``ring_radius``; each scored by the points within ``tube_radius + tolerance`` of the
    circle of radius ``ring_radius`` (same centre and normal). The best is refined by robust least
    squares (:func:`refine_circle`) over centre and normal. Either way the ring must then cover
    ``min_coverage`` of its circle and fit within ``max_rms``.
    """
    n = len(points)
    if n < min_points:
        return None, f"too few points ({n} < {min_points})"
    rng = rng or np.random.default_rng(0)
    sub = points[_subset(n, max_score_points, rng)]
    fitted, why = _fit_ring_ransac(points, sub, ring_radius, tube_radius, tolerance, min_points, iterations,
                                   viewpoint, rng)
    if fitted is None:
        return None, why
    c, nrm, rt = fitted
    r_all = torus_distance(points, c, nrm, ring_radius) - rt
    inl = np.abs(r_all) < tolerance
    if inl.sum() < min_points:
        return None, f"too few points on the refined ring ({int(inl.sum())} < {min_points})"
    rms = float(np.sqrt(np.mean(r_all[inl] ** 2)))
    cov = _arc_coverage(points[inl], c, nrm)
    if cov < min_coverage:
        return None, f"ring arc too short (coverage {cov:.2f} < {min_coverage})"
    if rms > max_rms:
        return None, f"points do not fit a ring (rms {rms * 1e3:.2f} mm > {max_rms * 1e3:.2f} mm)"
    conf = float(np.clip(cov / 0.6, 0, 1) * np.clip(1.0 - rms / (2 * max_rms), 0, 1) * min(1.0, inl.sum() / (3 * min_points)))
    return RingFit(centre=c, normal=nrm, inliers=inl, rms=rms, coverage=cov, confidence=conf), ""


def _start_below(c0: np.ndarray, n0: np.ndarray, tube_radius: float, viewpoint: np.ndarray | None) -> np.ndarray:
    """A circle centre guess moved from the visible points' plane to the tube's centre line: the
    camera sees the near half of the tube, on average (pi/4) rt (times the view's obliquity) nearer."""
    if viewpoint is None:
        return c0
    v = np.asarray(viewpoint, float) - c0
    along = float(n0 @ v) / float(np.linalg.norm(v))
    return c0 - (np.pi / 4) * tube_radius * along * n0


def _fit_ring_ransac(points: np.ndarray, sub: np.ndarray, radius: float, tube_radius: float, tolerance: float,
                     min_points: int, iterations: int, viewpoint: np.ndarray | None,
                     rng: np.random.Generator) -> tuple[tuple | None, str]:
    n = len(points)
    idx = rng.integers(0, n, size=(iterations, 3))
    centre, normal, rad = circles_through(points[idx[:, 0]], points[idx[:, 1]], points[idx[:, 2]])
    ok = np.isfinite(rad) & (np.abs(rad - radius) < 1.5 * tube_radius + tolerance)
    if not np.any(ok):
        return None, "no circle of the ring's radius through the points"
    centre, normal = centre[ok], normal[ok]
    d = torus_distance(sub, centre, normal, radius)
    best = int(np.argmax((np.abs(d - tube_radius) < tube_radius + tolerance).sum(axis=1)))
    inl = np.abs(torus_distance(points, centre[best], normal[best], radius) - tube_radius) < tube_radius + tolerance
    if inl.sum() < min_points:
        return None, f"too few points on a ring ({int(inl.sum())} < {min_points})"
    q = points[inl]
    q = q[_subset(len(q), len(sub), rng)]
    c0, n0 = _plane_circle(q)
    return _best_of(q, [(_start_below(c0, n0, tube_radius, viewpoint), n0), (centre[best], normal[best])], radius, tube_radius,
                    tolerance / 2, tolerance, viewpoint=viewpoint), ""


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
    sub = points[_subset(n, max_score_points, rng)]
    diff = sub[None, :, :2] - cand[:, None, :]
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
    near = np.einsum("nj,nj->n", xy - a, xy - a) < search_radius ** 2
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
        core = np.einsum("nj,nj->n", xy - guess, xy - guess) < core_r2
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
        d2 = np.einsum("nj,nj->n", xy - a, xy - a)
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
