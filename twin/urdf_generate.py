"""Generator of the twin's robot and board description files (run ``python -m twin.urdf_generate``).

Writes, into this folder: ``psm.urdf`` (Classic PSM + Large Needle Driver, drawn with the dVRK's meshes),
``psm_camera.urdf`` (the same arm drawn with primitives: what the twin's RGB-D camera renders),
``base_plate.urdf``, ``peg.urdf``, ``ring.urdf`` and ``meshes/ring.obj`` for the default board
dimensions. The twin calls the same functions with a scene's own dimensions, so the committed files are
exactly what the default scene loads (a test checks that they are up to date).

PSM kinematic chain: every joint frame is the modified-DH frame of ``twin.kinematics`` (Craig:
``RotX(alpha) TransX(a) RotZ(theta) TransZ(d)``), so a joint origin is the constant part
``RotX(alpha) TransX(a) RotZ(offset) TransZ(d)`` and its axis is local z. The base link is the remote
centre of motion (RCM). ``jaw_pivot`` adds the constant tool rotation (the pose ``measured_cp``
reports); ``tool_tip`` is 10.2 mm further along its z axis.

Mesh placement (``psm.urdf``, :mod:`twin.psm_mesh_placement`): the dVRK xacro's frames of the base,
yaw, pitch, adaptor (instrument base) and roll links are exactly our DH frames (the RCM at the origin),
so each mesh keeps the xacro's visual origin relative to its link; the parallelogram links are the
xacro's mimic joints of pitch. Collisions: none (the arm is kinematic, its collisions are filtered off).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from twin.board_urdf import BoardDims, board_files
from twin.kinematics import DH_CLASSIC_LND, JAW_LIMITS, JOINT_LIMITS, TIP_OFFSET_M, TOOL_ROTATION
from twin.psm_mesh_placement import (
    DH_LINK_MESHES,
    JAW_2_RPY,
    JAW_MESH,
    MESH_MATERIALS,
    PARALLELOGRAM_MESHES,
    MeshVisual,
)
from twin.urdf_xml import align_z, bar_in_pieces, frame, joint, link, num, rot_x, rot_z, trans, vec, visual

HERE = Path(__file__).resolve().parents[1] / "urdf"  # the generated files are data of the urdf folder

#: The six DH joints in chain order (dVRK >= 2.3 names) and their child links.
DH_JOINTS: tuple[tuple[str, str], ...] = (
    ("yaw", "yaw_link"), ("pitch", "pitch_link"), ("insertion", "insertion_link"),
    ("roll", "roll_link"), ("wrist_pitch", "wrist_pitch_link"), ("wrist_yaw", "wrist_yaw_link"))

#: Parallelogram mimic joints: (joint, parent link, multiplier of ``pitch``).
PARALLELOGRAM: tuple[tuple[str, str, float], ...] = (
    ("pitch_back", "yaw_link", 1.0), ("pitch_top", "pitch_back_link", -1.0),
    ("pitch_front", "pitch_top_link", 1.0))

#: Jaw joints: each turns by +-theta/2 about the wrist-yaw axis (``jaw_2`` mimics ``jaw_1`` x -1). The one
#: definition (``twin.robot`` uses it).
JAW_JOINTS: tuple[str, str] = ("jaw_1", "jaw_2")

#: Parallelogram drawing: pivot offset from the RCM along the arm (m) and bar length (m).
PARALLELOGRAM_OFFSET_M = 0.10
PARALLELOGRAM_BAR_M = 0.10
SHAFT_RADIUS_M = 0.0042  # an 8.4 mm instrument shaft
#: Length of shaft drawn above the wrist (the real one is 0.4162 m). Drawn whole, the shaft of a retracted
#: instrument reaches above the default camera, and PyBullet's TinyRenderer (no near-plane clipping)
#: then rasterises it across the whole image, costing ~50 ms a frame. At 0.17 m the top of a fully
#: retracted shaft (insertion 0) is 0.32 m above the board, 30 mm below the camera (0.20 m touched it,
#: which made every render of a parked arm a whole-image one); in the default scene the shaft beyond the
#: RCM is outside the image anyway for insertions up to 0.19 m.
SHAFT_DRAWN_M = 0.17
#: The drawn shaft is this many cylinders end to end. TinyRenderer visits every pixel of each triangle's
#: screen bounding box, and one cylinder's side triangles run the whole shaft length: across the image
#: diagonally, two shafts cost 16 ms a frame; in 8 pieces 3 ms (benchmarks/bench_twin.py, docs/twin.md).
SHAFT_PIECES = 8


def dh_joint_origins() -> list[np.ndarray]:
    """The constant part of each DH joint's transform (its URDF joint origin), (4, 4) each."""
    out = []
    for alpha, a, d, off, prismatic in DH_CLASSIC_LND:
        T = rot_x(alpha) @ trans(x=a) @ rot_z(off if not prismatic else 0.0) @ trans(z=d)
        out.append(T)
    return out


def _pitch_axis_in_yaw_link() -> np.ndarray:
    """The pitch joint's axis expressed in the yaw link's frame."""
    return dh_joint_origins()[1][:3, 2]


def _yaw_link_from_rcm_at_zero() -> np.ndarray:
    return dh_joint_origins()[0]


MATERIALS = """  <material name="arm"><color rgba="0.85 0.85 0.88 1"/></material>
  <material name="dark"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="shaft"><color rgba="0.15 0.15 0.15 1"/></material>
  <material name="jaw"><color rgba="0.6 0.6 0.62 1"/></material>
"""

#: The mesh files of ``psm.urdf``, relative to the URDF's folder.
PSM_MESH_DIR = "meshes/psm"


def _header(name: str, materials: str) -> str:
    return (f'<?xml version="1.0"?>\n<!-- generated by twin/urdf_generate.py: do not edit -->\n<robot name="{name}">\n'
            + materials)


def _dh_chain(visuals: dict[str, str]) -> list[str]:
    """The six DH links (with ``visuals``: link name -> visual XML) and joints, after the ``rcm`` link."""
    parts, parent = [], "rcm"
    for j, ((jname, child), T) in enumerate(zip(DH_JOINTS, dh_joint_origins())):
        prismatic = DH_CLASSIC_LND[j][4]
        parts.append(link(child, visuals.get(child, "")))
        parts.append(joint(jname, "prismatic" if prismatic else "revolute", parent, child, T,
                            limits=tuple(JOINT_LIMITS[j])))
        parent = child
    return parts


def _tool(jaw_visual) -> list[str]:
    """The jaw-pivot and tool-tip frames and the two jaws; ``jaw_visual(k)`` is jaw k's visual XML."""
    Tpivot = np.eye(4)
    Tpivot[:3, :3] = TOOL_ROTATION
    parts = [link("jaw_pivot", "", mass=0.01),
             joint("jaw_pivot_fixed", "fixed", "wrist_yaw_link", "jaw_pivot", Tpivot),
             link("tool_tip", "", mass=0.01),
             joint("tool_tip_fixed", "fixed", "jaw_pivot", "tool_tip", trans(z=TIP_OFFSET_M))]
    # Jaws: turn about the wrist-yaw axis, which is the jaw-pivot frame's -x axis.
    jaw_axis = TOOL_ROTATION.T @ np.array([0.0, 0.0, 1.0])
    half = (JAW_LIMITS[0] / 2, JAW_LIMITS[1] / 2)
    for k, jname in enumerate(JAW_JOINTS):
        parts.append(link(f"{jname}_link", jaw_visual(k), mass=0.01))
        parts.append(joint(jname, "revolute", "jaw_pivot", f"{jname}_link", np.eye(4), jaw_axis,
                            limits=half if k == 0 else (-half[1], -half[0]),
                            mimic=None if k == 0 else (JAW_JOINTS[0], -1.0)))
    return parts


def psm_camera_urdf(name: str = "psm") -> str:
    """The URDF text of one Classic PSM with a Large Needle Driver drawn with primitives, base link at the
    RCM: what the twin's RGB-D camera renders (perception is tuned and measured on it)."""
    origins = dh_joint_origins()
    parts = [_header(name, MATERIALS)]
    # RCM (base) link: a small marker; the arm spine runs along the yaw axis away from the board.
    parts.append(link("rcm", visual('<sphere radius="0.003"/>', np.eye(4), "dark"), mass=1.0))
    # The yaw link's z is the yaw axis; draw the spine (the arm body) along it, behind the RCM.
    yaw_from_rcm = _yaw_link_from_rcm_at_zero()
    # direction of the RCM frame's +y (the arm side, where the parallelogram lives) in the yaw link
    back = np.linalg.inv(yaw_from_rcm)[:3, :3] @ np.array([0.0, 1.0, 0.0])
    spine_len = 0.22
    Tspine = np.eye(4)
    Tspine[:3, 3] = back * (PARALLELOGRAM_OFFSET_M + spine_len / 2)
    Tspine[:3, :3] = align_z(back)
    spine = visual(f'<box size="0.03 0.03 {num(spine_len)}"/>', Tspine, "arm")
    parts += _dh_chain({
        "yaw_link": spine,
        # the instrument's carriage, over the top 30 mm of the drawn shaft: where the real one is
        # (0.42 m up) or on top of the drawn shaft it is above the camera when the instrument is
        # inserted or retracted, and a render then needs the whole image (twin.world, docs/twin.md)
        "insertion_link": visual('<box size="0.016 0.016 0.03"/>',
                                  trans(z=DH_CLASSIC_LND[3][2] - 0.004 - SHAFT_DRAWN_M + 0.015), "arm"),
        "roll_link": bar_in_pieces(-SHAFT_DRAWN_M, SHAFT_RADIUS_M, -0.004, "shaft", SHAFT_PIECES),
        "wrist_pitch_link": visual('<box size="0.006 0.006 0.008"/>', np.eye(4), "dark"),
        "wrist_yaw_link": visual('<box size="0.005 0.005 0.004"/>', np.eye(4), "dark")})
    # Parallelogram (mimics of pitch, drawn only): back bar at the pivot, top bar, front bar.
    axis = _pitch_axis_in_yaw_link()
    # instrument direction (up, away from the tip) in the yaw link frame at pitch 0: -z of the insertion frame
    ins = origins[1] @ origins[2]
    up = -ins[:3, 2]
    pivot = back * PARALLELOGRAM_OFFSET_M
    bar = PARALLELOGRAM_BAR_M
    parts.append(link("pitch_back_link", visual(f'<box size="0.012 0.012 {num(bar)}"/>',
                                                  frame(up * bar / 2, up), "arm")))
    parts.append(joint("pitch_back", "revolute", "yaw_link", "pitch_back_link", trans(*pivot), axis,
                        limits=tuple(JOINT_LIMITS[1]), mimic=("pitch", 1.0)))
    parts.append(link("pitch_top_link", visual(f'<box size="0.012 0.012 {num(PARALLELOGRAM_OFFSET_M)}"/>',
                                                 frame(-back * PARALLELOGRAM_OFFSET_M / 2, back), "arm")))
    parts.append(joint("pitch_top", "revolute", "pitch_back_link", "pitch_top_link", trans(*(up * bar)), axis,
                        limits=tuple(-JOINT_LIMITS[1][::-1]), mimic=("pitch", -1.0)))
    parts.append(link("pitch_front_link", visual(f'<box size="0.014 0.014 {num(bar * 0.7)}"/>',
                                                   frame(-up * bar * 0.35, up), "arm")))
    parts.append(joint("pitch_front", "revolute", "pitch_top_link", "pitch_front_link",
                        trans(*(-back * PARALLELOGRAM_OFFSET_M)), axis,
                        limits=tuple(JOINT_LIMITS[1]), mimic=("pitch", 1.0)))
    jaw_len = TIP_OFFSET_M + 0.002
    parts += _tool(lambda k: visual(f'<box size="0.002 0.0025 {num(jaw_len)}"/>',
                                     trans(0.0, (1.0 if k == 0 else -1.0) * 0.0008, jaw_len / 2), "jaw"))
    parts.append("</robot>\n")
    return "".join(parts)


def _pose(xyz, rpy) -> np.ndarray:
    """(4, 4) of a URDF origin: translation ``xyz`` (m), rotation Rz(yaw) Ry(pitch) Rx(roll) (rad)."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
    T[:3, 3] = xyz
    return T


def _mesh_visual(v: MeshVisual, extra: np.ndarray | None = None) -> str:
    """A mesh visual at its origin (optionally after ``extra``, a (4, 4) link-from-frame transform)."""
    geometry = f'<mesh filename="{PSM_MESH_DIR}/{v.mesh}"/>'
    if extra is None:  # the xacro's numbers as written (its 1.5708 is too near gimbal lock to round-trip)
        return (f'<visual><origin xyz="{vec(v.xyz)}" rpy="{vec(v.rpy)}"/><geometry>{geometry}</geometry>'
                f'<material name="{v.material}"/></visual>')
    return visual(geometry, extra @ _pose(v.xyz, v.rpy), v.material)


def psm_urdf(name: str = "psm") -> str:
    """The URDF text of one Classic PSM with a Large Needle Driver drawn with the dVRK's meshes (placed as
    :mod:`twin.psm_mesh_placement` says), base link at the RCM; same DH joints as :func:`psm_camera_urdf`."""
    materials = "".join(f'  <material name="{m}"><color rgba="{vec(rgba)}"/></material>\n'
                        for m, rgba in {**MESH_MATERIALS, "dark": (0.25, 0.25, 0.28, 1.0)}.items())
    parts = [_header(name, materials)]
    meshes = {link: "".join(_mesh_visual(v) for v in vs) for link, vs in DH_LINK_MESHES.items()}
    parts.append(link("rcm", meshes.pop("rcm"), mass=1.0))
    # the wrist's own links have no mesh here (the 0091 wrist is not in the dVRK copy): small boxes
    parts += _dh_chain(meshes | {"wrist_pitch_link": visual('<box size="0.006 0.006 0.008"/>', np.eye(4), "dark"),
                                 "wrist_yaw_link": visual('<box size="0.005 0.005 0.004"/>', np.eye(4), "dark")})
    pitch_rotation = dh_joint_origins()[1][:3, :3]  # the pitch joint's origin (xacro rpy -pi/2 -pi/2 0)
    for m in PARALLELOGRAM_MESHES:
        T = trans(*m.xyz)
        if m.pitch_frame:
            T[:3, :3] = pitch_rotation
        parts.append(link(m.child, _mesh_visual(m.visual)))
        parts.append(joint(m.name, "continuous", m.parent, m.child, T, mimic=("pitch", m.multiplier)))
    # the jaw mesh is drawn in the wrist-yaw frame: in a jaw link (the jaw-pivot frame turned) it is
    # turned back by the tool rotation
    back_to_wrist = np.eye(4)
    back_to_wrist[:3, :3] = TOOL_ROTATION.T
    jaw = [MeshVisual(JAW_MESH, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), "metal"),
           MeshVisual(JAW_MESH, (0.0, 0.0, 0.0), JAW_2_RPY, "metal")]
    parts += _tool(lambda k: _mesh_visual(jaw[k], back_to_wrist))
    parts.append("</robot>\n")
    return "".join(parts)


def all_files(d: BoardDims = BoardDims()) -> dict[str, str]:
    """Every file this generator writes, for board dimensions ``d``."""
    return {"psm.urdf": psm_urdf(), "psm_camera.urdf": psm_camera_urdf(), **board_files(d)}


def write_files(folder: Path, files: dict[str, str]) -> None:
    """Write ``files`` (relative path -> text) under ``folder`` (atomically, file by file)."""
    from ringseg.core.atomic import write_text

    for rel, text in files.items():
        write_text(folder / rel, text)


def main(argv: list[str] | None = None) -> int:
    folder = Path(argv[0]) if argv else HERE
    write_files(folder, all_files())
    print(f"wrote {', '.join(all_files())} into {folder}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
