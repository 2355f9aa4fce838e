"""The PSM and board description files: load cleanly in PyBullet and yourdfpy, and match the DH."""

from __future__ import annotations

import logging
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pybullet as pb
import pytest
import yourdfpy

from ringseg.core.errors import InputFileError
from ringseg.core.model import JOINT_NAMES
from twin import robot as rb
from twin.kinematics import JAW_LIMITS, JOINT_LIMITS, fk, tip_from_pivot
from twin import psm_mesh_placement as placement
from twin import urdf_generate as generate

URDF_DIR = generate.HERE
FILES = ["psm.urdf", "psm_camera.urdf", "base_plate.urdf", "peg.urdf", "ring.urdf"]
PSMS = ["psm.urdf", "psm_camera.urdf"]


def _captured_fd_output(fn) -> str:
    """Run ``fn`` and return what the C library wrote to stdout/stderr meanwhile."""
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        saved = [os.dup(1), os.dup(2)]
        os.dup2(tmp.fileno(), 1)
        os.dup2(tmp.fileno(), 2)
        try:
            fn()
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for s in saved:
                os.close(s)
        tmp.seek(0)
        return tmp.read().decode(errors="replace")


def test_committed_files_are_the_generator_output():
    for rel, text in generate.all_files().items():
        assert (URDF_DIR / rel).read_text() == text, f"{rel} is stale: run python -m twin.urdf_generate"


@pytest.mark.parametrize("name", FILES)
def test_loads_in_pybullet_without_warnings(name):
    cid = pb.connect(pb.DIRECT)
    try:
        out = _captured_fd_output(lambda: pb.loadURDF(str(URDF_DIR / name), physicsClientId=cid))
    finally:
        pb.disconnect(cid)
    assert "warning" not in out.lower() and "no inertial" not in out.lower(), out
    assert "error" not in out.lower(), out


@pytest.mark.parametrize("name", FILES)
def test_loads_in_yourdfpy_without_warnings(name, caplog):
    with caplog.at_level(logging.WARNING), warnings.catch_warnings():
        warnings.simplefilter("error")
        model = yourdfpy.URDF.load(str(URDF_DIR / name), mesh_dir=str(URDF_DIR))
    assert model.validate()
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]
    for link in model.robot.links:
        assert link.inertial is not None, f"{name}: link {link.name} has no inertial"


MIMICS = {
    "psm.urdf": {"pitch_2": ("pitch", 1.0), "pitch_3": ("pitch", 1.0), "pitch_4": ("pitch", -1.0),
                 "pitch_5": ("pitch", -1.0), "pitch_6": ("pitch", 1.0), "jaw_2": ("jaw_1", -1.0)},
    "psm_camera.urdf": {"pitch_back": ("pitch", 1.0), "pitch_top": ("pitch", -1.0), "pitch_front": ("pitch", 1.0),
                        "jaw_2": ("jaw_1", -1.0)},
}


@pytest.mark.parametrize("name", PSMS)
def test_psm_joints_names_limits_and_mimics(name):
    model = yourdfpy.URDF.load(str(URDF_DIR / name), load_meshes=False)
    joints = model.joint_map
    for j, joint in enumerate(JOINT_NAMES):
        assert joints[joint].type == ("prismatic" if joint == "insertion" else "revolute")
        assert (joints[joint].limit.lower, joints[joint].limit.upper) == tuple(JOINT_LIMITS[j])
    assert joints["jaw_1"].limit.lower == pytest.approx(JAW_LIMITS[0] / 2)
    assert joints["jaw_1"].limit.upper == pytest.approx(JAW_LIMITS[1] / 2)
    assert joints["jaw_2"].mimic.joint == "jaw_1" and joints["jaw_2"].mimic.multiplier == -1
    mimics = {j: (m, k) for j, m, k in rb.parse_mimics(URDF_DIR / name)}
    assert mimics == MIMICS[name]
    assert "jaw_pivot" in model.link_map and "tool_tip" in model.link_map


def test_one_jaw_joints_definition():
    assert rb.JAW_JOINTS is generate.JAW_JOINTS == ("jaw_1", "jaw_2")


def test_the_twin_camera_renders_primitives_and_the_display_arm_meshes():
    cid = pb.connect(pb.DIRECT)
    try:
        camera = rb.load_robot(cid, "PSM1", np.eye(4))  # the default: what World loads for its camera
        shown = rb.load_robot(cid, "PSM2", np.eye(4), urdf=rb.PSM_URDF)
        kinds = [{v[2] for v in pb.getVisualShapeData(r.body, physicsClientId=cid)} for r in (camera, shown)]
    finally:
        pb.disconnect(cid)
    assert camera.urdf == rb.PSM_CAMERA_URDF and pb.GEOM_MESH not in kinds[0]
    assert kinds[0] <= {pb.GEOM_BOX, pb.GEOM_CYLINDER, pb.GEOM_SPHERE}
    assert pb.GEOM_MESH in kinds[1]


def test_vendored_meshes_are_small_and_licensed():
    folder = URDF_DIR / "meshes" / "psm"
    objs = sorted(folder.glob("*.obj"))
    used = {v.mesh for vs in placement.DH_LINK_MESHES.values() for v in vs}
    used |= {m.visual.mesh for m in placement.PARALLELOGRAM_MESHES} | {placement.JAW_MESH}
    assert {p.name for p in objs} == used
    assert sum(p.stat().st_size for p in objs) < 1_000_000
    assert "MIT License" in (folder / "LICENSE").read_text()
    notice = (folder / "NOTICE.md").read_text()
    assert "jhu-dvrk/dvrk_model" in notice and all(p.name.split(".")[0][:8] in notice for p in objs)


def test_vendored_meshes_are_the_converter_output(tmp_path):
    """Converting the dVRK copy in ../shared/reference again gives the committed files, byte for byte."""
    source = URDF_DIR.parents[1] / "shared" / "reference" / "dvrk_model"
    if not source.exists():
        pytest.skip(f"the dVRK model copy is absent: {source}")
    from twin import psm_meshes

    counts = psm_meshes.convert(source, tmp_path)
    for name in counts:
        assert (tmp_path / name).read_text() == (URDF_DIR / "meshes" / "psm" / name).read_text(), name


def _random_q(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1], size=(n, 6))


@pytest.mark.parametrize("name", PSMS)
def test_pybullet_fk_equals_dh_at_pivot_and_tip(name):
    cid = pb.connect(pb.DIRECT)
    try:
        robot = rb.load_robot(cid, "PSM1", np.eye(4), urdf=URDF_DIR / name)
        for q in _random_q(100):
            rb.set_joints(robot, q, 0.4)
            T = rb.link_pose(robot, robot.jaw_pivot)
            F = fk(q)
            assert np.abs(T[:3, 3] - F[:3, 3]).max() < 1e-6
            assert np.abs(T[:3, :3] - F[:3, :3]).max() < 1e-5
            assert np.abs(rb.link_pose(robot, robot.tip)[:3, 3] - tip_from_pivot(F)[:3, 3]).max() < 1e-6
    finally:
        pb.disconnect(cid)


@pytest.mark.parametrize("name", PSMS)
def test_yourdfpy_fk_equals_dh(name):
    model = yourdfpy.URDF.load(str(URDF_DIR / name), load_meshes=False)
    for q in _random_q(20, seed=1):
        model.update_cfg(dict(zip(JOINT_NAMES, q)) | {"jaw_1": 0.2})
        T = model.get_transform("jaw_pivot", "rcm")
        assert np.abs(T - fk(q)).max() < 1e-9


def test_parallelogram_mimics_follow_pitch_and_jaws_split_the_angle():
    cid = pb.connect(pb.DIRECT)
    try:
        robot = rb.load_robot(cid, "PSM1", np.eye(4), urdf=rb.PSM_CAMERA_URDF)
        for q in _random_q(10, seed=2):
            rb.set_joints(robot, q, 0.8)
            ins = rb.link_pose(robot, robot.links["insertion_link"])
            front = rb.link_pose(robot, robot.links["pitch_front_link"])
            back = rb.link_pose(robot, robot.links["pitch_back_link"])
            top = rb.link_pose(robot, robot.links["pitch_top_link"])
            yaw = rb.link_pose(robot, robot.links["yaw_link"])
            # front and back bars stay parallel to the instrument, the top bar to the yaw link
            assert np.allclose(front[:3, :3], back[:3, :3], atol=1e-6)
            assert np.allclose(top[:3, :3], yaw[:3, :3], atol=1e-6)
            up = -(generate.dh_joint_origins()[1] @ generate.dh_joint_origins()[2])[:3, 2]
            assert np.allclose(front[:3, :3] @ up, -ins[:3, 2], atol=1e-6)
            s1 = pb.getJointState(robot.body, robot.joints["jaw_1"], physicsClientId=cid)[0]
            s2 = pb.getJointState(robot.body, robot.joints["jaw_2"], physicsClientId=cid)[0]
            assert (s1, s2) == pytest.approx((0.4, -0.4))
    finally:
        pb.disconnect(cid)


def test_missing_joint_is_named(tmp_path):
    bad = tmp_path / "psm_bad.urdf"
    bad.write_text((URDF_DIR / "psm_camera.urdf").read_text().replace('joint name="wrist_yaw"', 'joint name="outer_wrist_yaw"'))
    cid = pb.connect(pb.DIRECT)
    try:
        with pytest.raises(InputFileError, match="wrist_yaw"):
            rb.load_robot(cid, "PSM1", np.eye(4), urdf=bad)
    finally:
        pb.disconnect(cid)
