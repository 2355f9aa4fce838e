"""Perception's faster forms of numpy expressions give the same bits as the plain expressions."""

from __future__ import annotations

import numpy as np

from ringseg.perception.colour import color_mask, to_hsv
from ringseg.perception.fitting import cross_rows, differences
from ringseg.perception.ring_fit import torus_distance


def test_cross_rows_is_np_cross():
    rng = np.random.default_rng(4)
    for k in (0, 1, 7, 500):
        a, b = rng.normal(0, 0.03, (k, 3)), rng.normal(0, 1.0, (k, 3))
        got = cross_rows(a, b)
        assert got.shape == (k, 3) and np.array_equal(got, np.cross(a, b))


def test_differences_are_the_broadcast_subtraction():
    rng = np.random.default_rng(7)
    points = rng.normal(0, 0.02, (400, 3))
    for centres in (rng.normal(0, 0.02, (32, 2)), rng.normal(0, 0.02, (1, 3)), np.zeros((0, 3))):
        d = centres.shape[1]
        got = differences(points[:, :d], centres)
        want = points[None, :, :d] - centres[:, None, :]
        assert got.shape == want.shape and got.dtype == want.dtype and np.array_equal(got, want)
    assert differences(points.astype(np.float32), np.zeros((2, 3), np.float32)).dtype == np.float32


def test_torus_distance_is_the_broadcast_formula():
    rng = np.random.default_rng(5)
    points = rng.normal(0, 0.01, (300, 3))
    centres, normals = rng.normal(0, 0.01, (20, 3)), rng.normal(0, 1, (20, 3))
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    diff = points[None] - centres[:, None]
    h = np.einsum("knj,kj->kn", diff, normals)
    rho = np.sqrt(np.maximum(np.einsum("knj,knj->kn", diff, diff) - h * h, 0.0))
    want = np.sqrt((rho - 0.007) ** 2 + h * h)
    assert np.array_equal(torus_distance(points, centres, normals, 0.007), want)
    assert np.array_equal(torus_distance(points, centres[3], normals[3], 0.007), want[3])


def test_strided_images_convert_like_their_copies():
    rng = np.random.default_rng(6)
    rgb = rng.integers(0, 256, (47, 63, 3), dtype=np.uint8)
    for view in (rgb[::2, ::2], rgb[1::3, ::5], rgb[:, 2:9]):
        assert np.array_equal(to_hsv(view), to_hsv(view.copy()))
    hsv = to_hsv(rgb)
    boxes = [((0, 50, 50), (20, 255, 255)), ((160, 50, 50), (179, 255, 255))]
    want = ((hsv[..., 0] <= 20) | (hsv[..., 0] >= 160)) & (hsv[..., 1] >= 50) & (hsv[..., 2] >= 50)
    assert np.array_equal(color_mask(hsv, boxes), want)
    assert not color_mask(hsv, []).any()
