"""What the ring, peg and plane fits share: cross products, differences of points and centres, a
tangent basis of a normal, evenly strided point subsets."""

from __future__ import annotations

import numpy as np


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products of (K, 3) arrays: ``np.cross(a, b)`` bit for bit (the same products
    and differences), without its axis handling."""
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=1)


def differences(points: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """(K, N, d) ``points[None] - centres[:, None]`` for (N, d) points and (K, d) centres, the same
    values computed one coordinate at a time (numpy's broadcast over rows of 2 or 3 runs its inner
    loop that short, several times slower)."""
    d = centres.shape[1]
    out = np.empty((len(centres), len(points), d), np.result_type(points, centres))
    for j in range(d):
        np.subtract(points[None, :, j], centres[:, j, None], out=out[:, :, j])
    return out


def tangents(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors spanning the plane normal to ``normal``."""
    n = normal
    e1 = np.array([0.0, n[2], -n[1]]) if abs(n[0]) < 0.9 else np.array([-n[2], 0.0, n[0]])
    e1 = e1 / np.sqrt(e1 @ e1)
    return e1, cross_rows(n[None], e1[None])[0]


def subset(n: int, k: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of about ``k`` of ``n`` items: all when n <= k, else an evenly strided sample with a
    random offset (cheaper than a random choice; the points come in image order, so it is spread)."""
    if n <= k:
        return np.arange(n)
    step = n / k
    return (np.arange(k) * step + rng.uniform(0, step)).astype(int)
