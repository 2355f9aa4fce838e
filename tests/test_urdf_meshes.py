"""The mesh PSM (urdf/psm.urdf): every mesh where the DH model and the dVRK's xacro put it, in PyBullet and yourdfpy.

The expected poses are computed here without the generator: the DH frames from ``DH_CLASSIC_LND``'s
numbers, the arm's mesh origins and parallelogram joints read from the dVRK's own xacro
(../shared/reference/dvrk_model, when present; else the numbers of ``twin.psm_mesh_placement``), the
instrument's from ``twin.psm_mesh_placement``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pybullet as pb
import pytest
import yourdfpy
from scipy.spatial.transform import Rotation

from ringseg.core.model import JOINT_NAMES
from twin import psm_mesh_placement as placement
from twin import robot as rb
from twin.kinematics import DH_CLASSIC_LND, JOINT_LIMITS

XACRO = Path(__file__).resolve().parents[2] / "shared" / "reference" / "dvrk_model" / "urdf" / "Classic" / "PSM_base.urdf.xacro"
#: xacro link -> our link
XACRO_LINKS = {"base_link": "rcm", "yaw_link": "yaw_link", "pitch_2_link": "pitch_2_link", "pitch_3_link": "pitch_3_link",
               "pitch_4_link": "pitch_4_link", "pitch_5_link": "pitch_5_link", "insertion_link": "carriage_link"}
POS_TOL_M, ROT_TOL = 1e-4, 1e-4  # 0.1 mm; 0.1 mrad


def _pose(xyz, rpy) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
    T[:3, 3] = xyz
    return T


def _rz(a: float) -> np.ndarray:
    return _pose((0, 0, 0), (0, 0, a))


def dh_frames(q: np.ndarray) -> list[np.ndarray]:
    """The six modified-DH link frames (RCM frame) at joints ``q``, from the table's numbers."""
    out, T = [], np.eye(4)
    for j, (alpha, a, d, off, prismatic) in enumerate(DH_CLASSIC_LND):
        theta, dd = (off, q[j] + d) if prismatic else (q[j] + off, d)
        T = T @ _pose((a, 0, 0), (alpha, 0, 0)) @ _rz(theta) @ _pose((0, 0, dd), (0, 0, 0))
        out.append(T)
    return out


def _floats(s: str) -> tuple[float, ...]:
    return tuple(float(x) for x in s.split())


def xacro_arm() -> tuple[dict, dict]:
    """(joint name -> (parent, child, origin (4, 4), mimic multiplier or None)), (link -> [(mesh stem,
    origin (4, 4))]) of the arm, from the dVRK xacro (or, without it, from the placement module)."""
    if not XACRO.exists():
        joints = {m.name: (m.parent, m.child, _pose(m.xyz, (-math.pi / 2, -math.pi / 2, 0) if m.pitch_frame else (0, 0, 0)),
                           m.multiplier) for m in placement.PARALLELOGRAM_MESHES}
        joints |= {"yaw": ("base_link", "yaw_link", _pose((0, 0, 0), (0, -math.pi / 2, math.pi / 2)), None)}
        links = {m.child: [(Path(m.visual.mesh).stem, _pose(m.visual.xyz, m.visual.rpy))] for m in placement.PARALLELOGRAM_MESHES}
        for link, vs in placement.DH_LINK_MESHES.items():
            if link in ("rcm", "yaw_link"):
                links[{"rcm": "base_link"}.get(link, link)] = [(Path(v.mesh).stem, _pose(v.xyz, v.rpy)) for v in vs]
        links["insertion_link"] = links.pop("carriage_link")
        joints["pitch_6"] = joints["pitch_6"][:1] + ("insertion_link",) + joints["pitch_6"][2:]
        return joints, links
    text = XACRO.read_text()
    for key, value in {"${prefix}": "", "${PI_2}": repr(math.pi / 2), "${parent_link}": "world",
                       "${xyz}": "0 0 0", "${rpy}": "0 0 0"}.items():
        text = text.replace(key, value)
    root = ET.fromstring(text)
    joints, links = {}, {}
    for j in root.iter("joint"):
        o = j.find("origin")
        m = j.find("mimic")
        joints[j.get("name")] = (j.find("parent").get("link"), j.find("child").get("link"),
                                 _pose(_floats(o.get("xyz")), _floats(o.get("rpy"))),
                                 None if m is None else float(m.get("multiplier")))
    for lk in root.iter("link"):
        for v in lk.findall("visual"):
            mesh = v.find("geometry/mesh")
            if mesh is not None:
                o = v.find("origin")
                links.setdefault(lk.get("name"), []).append(
                    (Path(mesh.get("filename")).stem, _pose(_floats(o.get("xyz")), _floats(o.get("rpy")))))
    return joints, links


def expected_mesh_poses(q: np.ndarray, jaw: float) -> dict[str, list[np.ndarray]]:
    """Mesh stem -> its expected poses (RCM frame) at joints ``q`` and jaw angle ``jaw``."""
    joints, links = xacro_arm()
    D = dh_frames(q)
    frames = {"base_link": np.eye(4), "yaw_link": D[0]}
    todo = [j for j in joints.values() if j[3] is not None]  # the mimics of pitch
    while todo:
        parent, child, T, mult = todo.pop(0)
        if parent not in frames:
            todo.append((parent, child, T, mult))
            continue
        frames[child] = frames[parent] @ T @ _rz(mult * q[1])
    out: dict[str, list[np.ndarray]] = {}
    for link, visuals in links.items():
        for stem, V in visuals:
            out.setdefault(stem, []).append(frames[link] @ V)
    for link, k in (("insertion_link", 2), ("roll_link", 3)):
        for v in placement.DH_LINK_MESHES[link]:
            out.setdefault(Path(v.mesh).stem, []).append(D[k] @ _pose(v.xyz, v.rpy))
    jaw_stem = Path(placement.JAW_MESH).stem
    out[jaw_stem] = [D[5] @ _rz(jaw / 2), D[5] @ _rz(-jaw / 2) @ _pose((0, 0, 0), placement.JAW_2_RPY)]
    return out


def _close(A: np.ndarray, B: np.ndarray) -> bool:
    return np.abs(A[:3, 3] - B[:3, 3]).max() < POS_TOL_M and np.abs(A[:3, :3] - B[:3, :3]).max() < ROT_TOL


def _match(got: dict[str, list[np.ndarray]], want: dict[str, list[np.ndarray]], q) -> None:
    assert sorted(got) == sorted(want)
    for stem, poses in want.items():
        assert len(got[stem]) == len(poses), stem
        for P in poses:  # each expected pose is one of the drawn ones (the two jaws share a mesh)
            assert any(_close(G, P) for G in got[stem]), f"{stem} misplaced at q = {q.tolist()}"


def _random(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1], size=(n, 6)), rng.uniform(0.0, 1.396, n)


def test_the_dvrk_xacro_frames_are_our_dh_frames():
    """The premise of the placement: the xacro's yaw, pitch, adaptor and roll frames are the DH frames."""
    joints, _ = xacro_arm()
    if "insertion" not in joints:
        pytest.skip("the dVRK xacro is absent")
    for q in _random(20, seed=3)[0]:
        D = dh_frames(q)
        yaw = joints["yaw"][2] @ _rz(q[0])
        pitch = yaw @ joints["pitch"][2] @ _rz(q[1])
        adaptor = pitch @ joints["insertion"][2] @ _pose((0, 0, q[2]), (0, 0, 0))
        roll = adaptor @ _pose((0, 0, 0.4162), (0, 0, 0)) @ _rz(q[3])
        for F, k in ((yaw, 0), (pitch, 1), (adaptor, 2), (roll, 3)):
            assert _close(F, D[k])


def test_pybullet_draws_every_mesh_where_the_dh_model_puts_it():
    cid = pb.connect(pb.DIRECT)
    try:
        robot = rb.load_robot(cid, "PSM1", np.eye(4), urdf=rb.PSM_URDF)
        visuals = [v for v in pb.getVisualShapeData(robot.body, physicsClientId=cid) if v[2] == pb.GEOM_MESH]
        assert len(visuals) == 13
        Q, jaws = _random(100, seed=0)
        for q, jaw in zip(Q, jaws):
            rb.set_joints(robot, q, jaw)
            got: dict[str, list[np.ndarray]] = {}
            for v in visuals:
                link_T = rb.link_pose(robot, v[1]) if v[1] >= 0 else np.eye(4)
                local = np.eye(4)
                local[:3, :3] = np.reshape(pb.getMatrixFromQuaternion(v[6]), (3, 3))
                local[:3, 3] = v[5]
                got.setdefault(Path(v[4].decode()).stem, []).append(link_T @ local)
            _match(got, expected_mesh_poses(q, jaw), q)
    finally:
        pb.disconnect(cid)


def test_yourdfpy_draws_every_mesh_where_the_dh_model_puts_it():
    model = yourdfpy.URDF.load(str(rb.PSM_URDF), load_meshes=False)
    Q, jaws = _random(100, seed=1)
    for q, jaw in zip(Q, jaws):
        model.update_cfg(dict(zip(JOINT_NAMES, q)) | {"jaw_1": jaw / 2})
        got: dict[str, list[np.ndarray]] = {}
        for link in model.robot.links:
            for v in link.visuals:
                if v.geometry.mesh is not None:
                    got.setdefault(Path(v.geometry.mesh.filename).stem, []).append(
                        model.get_transform(link.name, "rcm") @ v.origin)
        _match(got, expected_mesh_poses(q, jaw), q)
