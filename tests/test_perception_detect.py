"""Perception on synthetic ray-cast RGB-D frames (open3d): errors, hidden objects, rings in the air."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from synthetic_scene import default_camera, default_synthetic_scene, render_synthetic

from ringseg.core.errors import ParameterError
from ringseg.perception import PerceptionConfig, detect, detect_cloud
from ringseg.perception.cloud import frame_to_cloud

NOISE = 0.0012  # the twin's depth noise at 0.35 m (0.01 m * z^2)


@pytest.fixture(scope="module")
def scene():
    return default_synthetic_scene()


def _errors(det, truth):
    ring = [np.linalg.norm(det.poses.rings[c] - truth.rings[c]) for c in det.poses.rings]
    peg = [np.linalg.norm(det.poses.pegs[k] - truth.pegs[k]) for k in det.poses.pegs]
    return np.array(ring), np.array(peg)


@pytest.mark.parametrize("elevation", [90.0, 55.0])
def test_all_objects_found_within_2mm_under_noise(scene, elevation):
    K, T = default_camera(elevation_deg=elevation)
    frame, _, _ = render_synthetic(scene, K, T, noise_m=NOISE, seed=1)
    det = detect(frame, ring_radius=scene.ring_radius)
    truth = scene.truth()
    assert set(det.poses.rings) == set(truth.rings)
    assert set(det.poses.pegs) == set(truth.pegs)
    ring, peg = _errors(det, truth)
    assert ring.max() < 0.002 and np.median(ring) < 0.001
    assert peg.max() < 0.002 and np.median(peg) < 0.001
    assert np.linalg.norm(det.poses.base - truth.base) < 0.002
    assert all(0.3 < det.poses.confidence[f"ring:{c}"] <= 1.0 for c in truth.rings)
    assert det.missing == {}


def test_noise_free_frame_is_exact(scene):
    K, T = default_camera()
    frame, _, _ = render_synthetic(scene, K, T)
    ring, peg = _errors(detect(frame, ring_radius=scene.ring_radius), scene.truth())
    assert ring.max() < 2e-4 and peg.max() < 5e-4


def test_ray_residuals_remove_the_noise_bias(scene):
    """The geometric torus fit sits too close to the camera under depth noise; the ray fit does not."""
    K, T = default_camera()
    truth = scene.truth()
    dz = {True: [], False: []}
    for seed in range(3):
        frame, _, _ = render_synthetic(scene, K, T, noise_m=NOISE, seed=seed)
        for ray in (True, False):
            det = detect(frame, ring_radius=scene.ring_radius, config=PerceptionConfig(ray_residuals=ray))
            dz[ray] += [det.poses.rings[c][2] - truth.rings[c][2] for c in det.poses.rings]
    assert np.mean(dz[False]) > 0.0005  # towards the camera (up)
    assert abs(np.mean(dz[True])) < 0.5 * np.mean(dz[False])


def test_hidden_ring_and_peg_are_reported_missing(scene):
    s = dataclasses.replace(scene, occluders=[
        (np.array([-0.0675, 0.045, 0.03]), np.array([0.05, 0.05, 0.004])),   # over grey0 and the red ring
        (np.array([0.0225, 0.045, 0.03]), np.array([0.012, 0.012, 0.004]))])  # over the yellow peg
    K, T = default_camera()
    frame, _, _ = render_synthetic(s, K, T, noise_m=NOISE, seed=2)
    det = detect(frame, ring_radius=s.ring_radius)
    assert "red" not in det.poses.rings and "ring:red" in det.missing
    assert "grey0" not in det.poses.pegs and "peg:grey0" in det.missing
    assert "yellow" not in det.poses.pegs and "peg:yellow" in det.missing
    assert "no red pixels" in det.missing["ring:red"] or "ring" in det.missing["ring:red"]
    # the others are still there and right
    truth = s.truth()
    assert {"green", "blue", "yellow"} <= set(det.poses.rings)
    ring, peg = _errors(det, truth)
    assert ring.max() < 0.002 and peg.max() < 0.002


def test_half_hidden_ring_is_still_found(scene):
    s = dataclasses.replace(scene, occluders=[(np.array([0.0675 + 0.012, 0.045, 0.03]),
                                              np.array([0.024, 0.05, 0.004]))])  # covers half the green ring
    K, T = default_camera()
    frame, _, _ = render_synthetic(s, K, T, noise_m=NOISE, seed=4)
    det = detect(frame, ring_radius=s.ring_radius)
    assert "green" in det.poses.rings
    assert np.linalg.norm(det.poses.rings["green"] - s.truth().rings["green"]) < 0.002
    assert det.rings["green"].coverage < 0.8


def test_objects_outside_the_view_are_missing(scene):
    K, T = default_camera()
    T = T.copy()
    T[0, 3] = 0.12  # camera moved right: the left pegs leave the image
    frame, _, _ = render_synthetic(scene, K, T, noise_m=NOISE, seed=5)
    det = detect(frame, ring_radius=scene.ring_radius)
    assert "peg:grey0" in det.missing and "peg:grey2" in det.missing
    assert "base" in det.missing  # the plate is cut by the border: its centre is not guessed
    assert "grey1" in det.pegs and "grey3" in det.pegs


def test_lifted_tilted_ring_same_colour_as_a_peg_below(scene):
    """The blue ring floats around the red peg, the yellow ring tilted in the air: both found."""
    K, T = default_camera()
    frame, _, _ = render_synthetic(scene, K, T, noise_m=NOISE, seed=6)
    det = detect(frame, ring_radius=scene.ring_radius)
    n = det.rings["yellow"].normal
    true_n = scene.rings["yellow"][1]
    assert np.degrees(np.arccos(abs(n @ true_n))) < 5.0
    assert np.linalg.norm(det.poses.rings["blue"] - scene.rings["blue"][0]) < 0.002


def test_detect_cloud_matches_detect(scene):
    K, T = default_camera()
    frame, _, _ = render_synthetic(scene, K, T, noise_m=NOISE, seed=7)
    cloud = frame_to_cloud(frame, stride=2)
    det = detect_cloud(cloud, ring_radius=scene.ring_radius)
    ring, peg = _errors(det, scene.truth())
    assert len(ring) == 4 and len(peg) == 8
    assert np.median(ring) < 0.002 and np.median(peg) < 0.002
    scaled = cloud.copy()
    scaled[:, 3:] *= 255.0  # colours in 0..255 are understood too
    assert set(detect_cloud(scaled, ring_radius=scene.ring_radius).poses.pegs) == set(det.poses.pegs)


def test_deterministic(scene):
    K, T = default_camera()
    frame, _, _ = render_synthetic(scene, K, T, noise_m=NOISE, seed=8)
    a = detect(frame, ring_radius=scene.ring_radius)
    b = detect(frame, ring_radius=scene.ring_radius)
    for c in a.poses.rings:
        np.testing.assert_array_equal(a.poses.rings[c], b.poses.rings[c])


def test_bad_configuration_raises(scene):
    K, T = default_camera()
    frame, _, _ = render_synthetic(scene, K, T)
    with pytest.raises(ParameterError, match="ring_radius"):
        detect(frame, ring_radius=-1.0)
    with pytest.raises(ParameterError, match="peg_radius"):
        detect(frame, ring_radius=0.004)
    with pytest.raises(ParameterError, match="blue"):
        detect(frame, ring_radius=0.015, config=PerceptionConfig(hsv_ranges={"red": [((0, 0, 0), (5, 255, 255))]}))
    bad = {**PerceptionConfig().hsv_ranges, "red": [((10, 0, 0), (5, 255, 255))]}
    with pytest.raises(ParameterError, match="red"):
        detect(frame, ring_radius=0.015, config=PerceptionConfig(hsv_ranges=bad))


def test_detect_cloud_in_the_camera_frame(scene):
    K, T = default_camera()
    frame, _, _ = render_synthetic(scene, K, T, noise_m=NOISE, seed=9)
    board = frame_to_cloud(frame, stride=2)
    inv = np.linalg.inv(T)
    cam = np.hstack([board[:, :3] @ inv[:3, :3].T + inv[:3, 3], board[:, 3:]])
    det = detect_cloud(cam, ring_radius=scene.ring_radius, board_from_camera=T)
    ring, peg = _errors(det, scene.truth())
    assert len(ring) == 4 and len(peg) == 8 and ring.max() < 0.002 and peg.max() < 0.002
    with pytest.raises(ParameterError, match="board_from_camera"):
        detect_cloud(cam, ring_radius=scene.ring_radius, board_from_camera=np.eye(3))
