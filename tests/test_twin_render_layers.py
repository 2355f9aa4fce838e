"""The layered render (cached static layer + windows of what moves) gives the frame of one whole render."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ringseg.core.model import CameraIntrinsics
from ringseg.io.scene import default_scene
from tests.test_twin_world import _path, _pick_red, _settle
from twin import camera
from twin.kinematics import JOINT_LIMITS
from twin.world import World

IN_VIEW = {"PSM1": np.array([0.2, 0.45, 0.14, 0.3, 0.2, 0.1]), "PSM2": np.array([-0.1, 0.4, 0.13, -0.3, 0.0, 0.2])}


def _both(w: World):
    """(layered, whole) renders with segmentation of the world as it is (the layered one after a first
    render, which is whole when the resting rings changed)."""
    w.layered = True
    w.render()
    layered = w.render(with_segmentation=True)
    w.layered = False
    whole = w.render(with_segmentation=True)
    w.layered = True
    return layered, whole


def _assert_same(layered, whole, max_pixels: int = 3) -> None:
    (fa, sa), (fb, sb) = layered, whole
    # a window's samples equal the whole image's up to float rounding: a silhouette pixel may flip
    assert np.count_nonzero(np.any(fa.rgb != fb.rgb, axis=2)) <= max_pixels
    assert np.count_nonzero(sa.ids != sb.ids) <= max_pixels
    same = sa.ids == sb.ids
    assert np.abs(fa.depth_m[same].astype(float) - fb.depth_m[same]).max() < 2e-6
    assert np.array_equal(fa.depth_m > 0, sa.ids >= 0)


@pytest.fixture(scope="module")
def world():
    with World(default_scene()) as w:
        yield w


def test_arms_in_view_render_as_one_whole_render(world):
    for arm, q in IN_VIEW.items():
        world.set_arm(arm, q, 0.5)
    layered, whole = _both(world)
    _assert_same(layered, whole)
    seen = whole[1].visible()
    assert seen["PSM1"] > 1000 and seen["PSM2"] > 1000  # the arms are really in the frame
    # without the mask: the same image and depth
    plain = world.render()
    assert np.array_equal(plain.rgb, layered[0].rgb) and np.array_equal(plain.depth_m, layered[0].depth_m)


def test_random_poses_then_a_ring_held_and_dropped(world):
    rng = np.random.default_rng(3)
    cached = world.layers.static
    for k in range(3):
        for arm in world.robots:
            q = rng.uniform(JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1]) * 0.6
            q[2] = rng.uniform(0.06, 0.18)
            if k == 2:
                q[4] = JOINT_LIMITS[4, 1] + 0.3  # drawn clamped
            world.set_arm(arm, q, rng.uniform(0.0, 1.0))
        _assert_same(*_both(world))
    assert world.layers.static is cached  # only the arms moved: the static layer was not made again
    # a ring held in the air is drawn with the arms, not from the cached layer
    top = _pick_red(world)
    layered, whole = _both(world)
    _assert_same(layered, whole)
    red = layered[1].mask("ring:red")
    assert red.sum() > 300
    centre = world.ring_states()["red"][0][:3, 3]
    assert abs(np.median(_cloud_of(layered, "ring:red")[:, 2]) - centre[2]) < 0.003  # where it is held
    # released over the base, it falls and comes to rest: the cached layer is made again
    before = world.layers.static
    between = top + [0.0225, 0.0, 0.0]  # between grey0 and the blue peg
    _path(world, "PSM1", top, between, 0.1)
    assert _settle(world, "PSM1", between, "red") == "base"
    world.set_arm("PSM1", np.zeros(6), 1.0)  # out of the way: the whole ring is seen
    first = world.render(with_segmentation=True)  # rings changed since the last render: one whole render
    assert world.layers.static is before
    layered, whole = _both(world)
    _assert_same(layered, whole)
    _assert_same(first, whole, max_pixels=0)
    assert world.layers.static is not before  # the rings stayed put: the layer was made again
    centre = world.ring_states()["red"][0][:3, 3]
    assert np.linalg.norm(_cloud_of(layered, "ring:red")[:, :2].mean(axis=0) - centre[:2]) < 0.002


def _cloud_of(rendered, name: str) -> np.ndarray:
    frame, seg = rendered
    m = seg.mask(name)
    return camera.frame_to_cloud(dataclasses.replace(frame, depth_m=np.where(m, frame.depth_m, 0).astype(np.float32)))


def test_parked_arms_need_no_whole_image_window(world):
    s = world.scene
    for arm in world.robots:
        world.set_arm(arm, np.zeros(6), 0.5)
    boxes = world.layers.moving_boxes([])
    windows = [camera.pixel_window(s.camera, s.board_from_camera, b) for b in boxes]
    assert all(w is None or (w[2] - w[0]) * (w[3] - w[1]) < 0.1 * s.camera.width * s.camera.height for w in windows)
    _assert_same(*_both(world))


def test_pixel_window_and_merge():
    K = CameraIntrinsics(width=640, height=480, fx=600.0, fy=600.0, cx=319.5, cy=239.5)
    T = np.eye(4)  # camera at the origin looking along +z
    box = camera.box_corners((0.01, 0.01, 0.01), (0.0, 0.0, 0.5))[None]
    u0, v0, u1, v1 = camera.pixel_window(K, T, box, pad=0)
    assert (u0, v0, u1, v1) == (307, 227, 333, 253)  # 600 * 0.01 / 0.49 = 12.2 px either side of 319.5
    assert camera.pixel_window(K, T, camera.box_corners((0.01,) * 3, (5.0, 0.0, 0.5))[None]) is None
    assert camera.pixel_window(K, T, camera.box_corners((0.01,) * 3, (0.0, 0.0, 0.0))[None]) == (0, 0, 640, 480)
    # a box far off the image does not widen the window of one inside it
    two = np.stack([box[0], camera.box_corners((0.01,) * 3, (-3.0, -3.0, 0.5))])
    assert camera.pixel_window(K, T, two, pad=0) == (u0, v0, u1, v1)
    assert camera.merge_windows([(0, 0, 10, 10), (0, 5, 10, 20)], slack_px=0) == [(0, 0, 10, 20)]  # overlapping
    assert camera.merge_windows([(0, 0, 10, 10), (300, 300, 310, 310)], slack_px=0) == [(0, 0, 10, 10),
                                                                                        (300, 300, 310, 310)]


def test_frame_to_cloud_is_the_pinhole_back_projection(world):
    frame = world.render(noise=camera.DepthNoise(), seed=2)
    K, T = frame.intrinsics, frame.board_from_camera
    cloud = camera.frame_to_cloud(frame)
    v, u = np.nonzero(frame.depth_m > 0)
    z = frame.depth_m[v, u].astype(float)
    cam = np.column_stack([(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z])
    assert cloud.shape == (len(z), 6) and cloud.flags["C_CONTIGUOUS"] and cloud.dtype == np.float64
    assert np.abs(cloud[:, :3] - (cam @ T[:3, :3].T + T[:3, 3])).max() < 1e-12
    assert np.array_equal(cloud[:, 3:], frame.rgb[v, u] / 255.0)
    no_pose = camera.frame_to_cloud(dataclasses.replace(frame, board_from_camera=None), stride=5)
    keep = (v % 5 == 0) & (u % 5 == 0)
    assert np.abs(no_pose[:, :3] - cam[keep]).max() < 1e-12
