"""Ring recognition by RANSAC (vectorised numpy): a circle of radius rr in 3-D, seen as the surface of
a torus of tube radius rt, in the board-frame points of one colour (m).

Hypotheses (circles through point triples) are scored all at once as (K, N) arrays; the best is
refined by robust least squares on its inliers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ringseg.perception.fitting import cross_rows, differences, subset, tangents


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


def circles_through(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Circles through point triples (K, 3) each: centres (K, 3), unit normals (K, 3), radii (K,).
    Collinear triples give non-finite values."""
    u, v = a - c, b - c
    w = cross_rows(u, v)
    w2 = np.einsum("ij,ij->i", w, w)
    with np.errstate(divide="ignore", invalid="ignore"):
        num = cross_rows(np.einsum("ij,ij->i", u, u)[:, None] * v - np.einsum("ij,ij->i", v, v)[:, None] * u, w)
        centre = c + num / (2.0 * w2[:, None])
        normal = w / np.sqrt(w2)[:, None]
    return centre, normal, np.linalg.norm(centre - c, axis=1)


def torus_distance(points: np.ndarray, centre: np.ndarray, normal: np.ndarray, radius: float) -> np.ndarray:
    """Distance of points to circles (centre, unit normal, radius): points (N, 3) with one circle
    ((3,), (3,)) -> (N,); with K circles ((K, 3), (K, 3)) -> (K, N)."""
    diff = differences(points, np.atleast_2d(centre))
    h = np.einsum("knj,kj->kn", diff, np.atleast_2d(normal))
    rho = np.sqrt(np.maximum(np.einsum("knj,knj->kn", diff, diff) - h * h, 0.0))
    d = np.sqrt((rho - radius) ** 2 + h * h)
    return d[0] if np.ndim(centre) == 1 else d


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
    damping = 1e-12 * np.eye(m)
    for _ in range(iterations):
        d = points - c
        h = d @ n
        radial = d - h[:, None] * n
        rho = np.maximum(np.sqrt(np.einsum("ij,ij->i", radial, radial)), 1e-9)
        u = radial / rho[:, None]
        s = rho - radius
        D = np.maximum(np.sqrt(s * s + h * h), 1e-9)
        r = D - rt
        e1, e2 = tangents(n)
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
        abs_r = np.abs(r)
        w = np.where(abs_r <= huber, 1.0, huber / np.maximum(abs_r, 1e-12))
        Jw = J * w[:, None]
        try:
            step = np.linalg.solve(Jw.T @ J + damping, -(Jw.T @ r))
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
    e1, e2 = tangents(n)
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
    e1, e2 = tangents(normal)
    d = points - centre
    ang = np.arctan2(d @ e2, d @ e1)
    occupied = np.unique(((ang + np.pi) / (2 * np.pi) * bins).astype(int) % bins)
    return len(occupied) / bins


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
    sub = points[subset(n, max_score_points, rng)]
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
    q = q[subset(len(q), len(sub), rng)]
    c0, n0 = _plane_circle(q)
    return _best_of(q, [(_start_below(c0, n0, tube_radius, viewpoint), n0), (centre[best], normal[best])], radius, tube_radius,
                    tolerance / 2, tolerance, viewpoint=viewpoint), ""
