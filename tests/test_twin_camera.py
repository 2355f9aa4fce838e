"""The synthetic RGB-D camera: every object seen, depth exact to the surface, noise, files."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import open3d as o3d
import pytest

from ringseg.core.model import COLORS, PEG_IDS, CameraIntrinsics
from ringseg.io.scene import default_scene
from twin import camera
from twin.world import World


def _parked(w: World) -> None:
    for arm in w.robots:
        w.set_arm(arm, np.zeros(6), 0.6)  # instruments pulled back to the RCM, out of the way


@pytest.fixture(scope="module")
def rendered():
    s = default_scene()
    with World(s) as w:
        _parked(w)
        frame, seg = w.render(with_segmentation=True)
        yield s, frame, seg


def _surface_error(scene, frame, seg, peg: str) -> np.ndarray:
    """Distance (m) of each back-projected pixel of ``peg`` from the peg's true surface."""
    m = seg.mask(f"peg:{peg}")
    fr = dataclasses.replace(frame, depth_m=np.where(m, frame.depth_m, 0).astype(np.float32))
    pts = camera.frame_to_cloud(fr)[:, :3]
    tip = scene.peg_tip(peg)
    r = np.linalg.norm(pts[:, :2] - tip[:2], axis=1)
    d_side = np.abs(r - scene.peg_radius) + np.maximum(pts[:, 2] - tip[2], 0)
    d_top = np.abs(pts[:, 2] - tip[2]) + np.maximum(r - scene.peg_radius, 0)
    return np.minimum(d_side, d_top)


def test_every_ring_and_peg_is_seen(rendered):
    s, frame, seg = rendered
    seen = seg.visible()
    for pid in PEG_IDS:
        assert seen.get(f"peg:{pid}", 0) > 50, (pid, seen)
    for c in COLORS:
        assert seen.get(f"ring:{c}", 0) > 300, (c, seen)
    assert seen["base"] > 0.2 * s.camera.width * s.camera.height
    assert frame.rgb.shape == (480, 640, 3) and frame.rgb.dtype == np.uint8
    assert frame.depth_m.dtype == np.float32 and np.allclose(frame.board_from_camera, s.board_from_camera)
    # colours: the red ring's pixels are red
    red = frame.rgb[seg.mask("ring:red")].astype(float).mean(axis=0)
    assert red[0] > 2 * red[1] and red[0] > 2 * red[2]


def test_peg_points_lie_on_the_true_surface(rendered):
    s, frame, seg = rendered
    for pid in ("grey0", "red", "yellow"):
        err = _surface_error(s, frame, seg, pid)
        assert len(err) > 50 and err.max() < 1e-3, (pid, err.max())
    # the plate's pixels are at z = 0
    m = seg.mask("base")
    fr = dataclasses.replace(frame, depth_m=np.where(m, frame.depth_m, 0).astype(np.float32))
    assert np.abs(camera.frame_to_cloud(fr, stride=4)[:, 2]).max() < 2e-4


def test_off_centre_principal_point_and_other_size():
    s = default_scene()
    K = CameraIntrinsics(width=320, height=240, fx=300.0, fy=310.0, cx=150.0, cy=130.0)
    s = dataclasses.replace(s, camera=K)
    with World(s) as w:
        _parked(w)
        frame, seg = w.render(with_segmentation=True)
    assert frame.depth_m.shape == (240, 320)
    assert _surface_error(s, frame, seg, "grey2").max() < 3e-4  # half a pixel would be 0.6 mm here
    # a peg tip projects onto its own pixels
    cam = np.linalg.inv(s.board_from_camera) @ np.append(s.peg_tip("blue") - [0, 0, 0.0005], 1)
    u, v, z = K.matrix() @ cam[:3]
    assert seg.names[int(seg.ids[int(round(v / z)), int(round(u / z))])] == "peg:blue"


def test_depth_noise_model(rendered):
    s, frame, seg = rendered
    noise = camera.DepthNoise(sigma_at_1m=0.01, dropout=0.05, quantum_m=0.001)
    a = noise.apply(frame.depth_m, np.random.default_rng(7))
    b = noise.apply(frame.depth_m, np.random.default_rng(7))
    assert np.array_equal(a, b)
    m = seg.mask("base") & (frame.depth_m > 0)
    kept = m & (a > 0)
    assert kept.sum() / m.sum() == pytest.approx(0.95, abs=0.01)
    err = (a - frame.depth_m)[kept]
    assert np.std(err) == pytest.approx(0.01 * 0.35 ** 2, rel=0.15)
    assert np.allclose(a[kept] * 1000, np.round(a[kept] * 1000), atol=1e-3)
    assert np.all(a[frame.depth_m == 0] == 0)


def test_written_files_read_back(rendered, tmp_path):
    s, frame, seg = rendered
    camera.write_rgb_png(tmp_path / "rgb.png", frame.rgb)
    camera.write_depth_png(tmp_path / "depth.png", frame.depth_m)
    cloud = camera.frame_to_cloud(frame, stride=8)
    camera.write_ply(tmp_path / "cloud.ply", cloud)
    assert np.array_equal(cv2.imread(str(tmp_path / "rgb.png"))[:, :, ::-1], frame.rgb)
    d = cv2.imread(str(tmp_path / "depth.png"), cv2.IMREAD_UNCHANGED)
    assert d.dtype == np.uint16 and np.abs(d / 1000.0 - frame.depth_m).max() <= 0.0005 + 1e-6
    pc = o3d.io.read_point_cloud(str(tmp_path / "cloud.ply"))
    assert np.allclose(np.asarray(pc.points), cloud[:, :3], atol=1e-6)
    assert np.allclose(np.asarray(pc.colors), cloud[:, 3:], atol=1 / 255)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cloud.ply", "depth.png", "rgb.png"]


def test_cloud_in_camera_frame_without_pose(rendered):
    s, frame, seg = rendered
    fr = dataclasses.replace(frame, board_from_camera=None)
    pts = camera.frame_to_cloud(fr, stride=16)[:, :3]
    assert np.all(pts[:, 2] > 0) and np.median(pts[:, 2]) == pytest.approx(0.35, abs=0.002)


def test_rgb_of_is_the_colour_channels():
    rgba = np.random.default_rng(3).integers(0, 256, (31, 45, 4), dtype=np.uint8)
    for image in (rgba, rgba[2:9, 5:40], rgba[:0]):
        got = camera.rgb_of(image)
        assert got.shape == image.shape[:2] + (3,) and got.flags.c_contiguous
        assert np.array_equal(got, image[:, :, :3])
