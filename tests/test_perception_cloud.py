"""frame_to_cloud: the pinhole back-projection of every pixel with a known depth, colours in [0, 1]."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ringseg.core.errors import InputFileError, ParameterError
from ringseg.core.model import CameraIntrinsics, RGBDFrame
from ringseg.perception.cloud import frame_to_cloud

K = CameraIntrinsics(width=8, height=6, fx=10.0, fy=12.0, cx=3.5, cy=2.0)


def _frame(**kw) -> RGBDFrame:
    rng = np.random.default_rng(4)
    depth = rng.uniform(0.2, 0.5, (6, 8)).astype(np.float32)
    depth[0, 0], depth[1, 2], depth[2, 3], depth[5, 7] = 0.0, np.nan, np.inf, -0.1  # unknown depths
    T = np.eye(4)
    T[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = [0.1, -0.2, 0.5]
    base = dict(time=0.0, rgb=rng.integers(0, 256, (6, 8, 3), dtype=np.uint8), depth_m=depth, intrinsics=K,
                board_from_camera=T)
    return RGBDFrame(**(base | kw))


def _expected(frame: RGBDFrame, stride: int = 1) -> np.ndarray:
    rows = []
    for v in range(0, K.height, stride):
        for u in range(0, K.width, stride):
            z = float(frame.depth_m[v, u])
            if not (np.isfinite(z) and z > 0):
                continue
            p = np.array([(u - K.cx) * z / K.fx, (v - K.cy) * z / K.fy, z])
            if frame.board_from_camera is not None:
                p = frame.board_from_camera[:3, :3] @ p + frame.board_from_camera[:3, 3]
            rows.append([*p, *(frame.rgb[v, u] / 255.0)])
    return np.array(rows)


@pytest.mark.parametrize("stride", [1, 2, 3])
def test_every_known_depth_back_projected_in_image_order(stride):
    f = _frame()
    cloud = frame_to_cloud(f, stride=stride)
    want = _expected(f, stride)
    assert cloud.shape == want.shape and cloud.dtype == np.float64 and cloud.flags["C_CONTIGUOUS"]
    assert np.abs(cloud - want).max() < 1e-12  # zero, NaN, inf and negative depths are left out
    assert len(frame_to_cloud(f)) == 6 * 8 - 4


def test_without_a_pose_the_cloud_is_in_the_camera_frame():
    f = _frame(board_from_camera=None)
    cloud = frame_to_cloud(f)
    assert np.abs(cloud - _expected(f)).max() < 1e-12
    assert np.all(cloud[:, 2] > 0) and cloud[:, 3:].min() >= 0 and cloud[:, 3:].max() <= 1


def test_bad_frames_raise_naming_the_source():
    with pytest.raises(InputFileError, match="no valid value") as e:
        frame_to_cloud(_frame(depth_m=np.full((6, 8), np.nan, np.float32)), where="run.bag")
    assert e.value.where == "run.bag"
    with pytest.raises(InputFileError, match="finite"):
        frame_to_cloud(_frame(board_from_camera=np.full((4, 4), np.nan)))
    with pytest.raises(InputFileError, match="differ in size"):
        frame_to_cloud(_frame(depth_m=np.ones((5, 8), np.float32)))
    with pytest.raises(InputFileError, match="uint8"):
        frame_to_cloud(dataclasses.replace(_frame(), rgb=np.zeros((6, 8, 3), np.float32)))
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ParameterError, match="stride"):
            frame_to_cloud(_frame(), stride=bad)
