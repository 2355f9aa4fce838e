"""Where the dVRK's Classic PSM meshes sit on our DH links: the numbers of the dVRK's own xacro files.

Pure data, read by :mod:`twin.urdf_generate`. Sources (MIT, urdf/meshes/psm/NOTICE.md):

* the arm: ``dvrk_model/urdf/Classic/PSM_base.urdf.xacro`` (shared/reference/dvrk_model): each visual's
  origin in its link and the parallelogram's mimic joints (pitch_2 ... pitch_6, multipliers 1, 1, -1,
  -1, 1). Its ``base_link`` (the RCM, for an arm placed at the origin), ``yaw_link``, ``pitch_link``,
  ``adaptor_link`` and ``roll_link`` frames equal our DH frames (``rcm``, ``yaw_link``, ``pitch_link``,
  ``insertion_link``, ``roll_link``) for every joint vector, so these origins apply unchanged;
* the instrument: the xacro of the same repository refers to meshes this copy does not hold, so the
  housing (with the shaft), the wrist link, its pin and the jaw are placed as the dVRK's earlier model
  placed the same files under their former names (dvrk-ros ``psm.base.urdf.xacro`` and
  ``psm.tool.sca.urdf.xacro``: ``tool_main``, ``tool_wrist_link``, ``tool_wrist_shaft_link``,
  ``tool_wrist_sca_link_2``); its tool frames equal our DH frames as well.

Angles are as the xacro writes them (1.5708 for pi/2: 4 urad, 2 um at the arm's 0.53 m). Lengths m.
"""

from __future__ import annotations

from dataclasses import dataclass

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class MeshVisual:
    """One mesh on a link: file under ``urdf/meshes/psm``, its origin in the link (xyz m, rpy rad), colour."""

    mesh: str
    xyz: Vec3
    rpy: Vec3
    material: str


@dataclass(frozen=True)
class MimicLink:
    """A parallelogram link: the joint ``name`` on ``parent`` turning by ``multiplier`` x pitch about its
    z axis. Its origin is ``xyz`` in the parent; ``pitch_frame`` means it is also turned like the pitch
    joint's origin (the xacro's rpy -1.5708 -1.5708 0), else not turned."""

    name: str
    parent: str
    child: str
    xyz: Vec3
    pitch_frame: bool
    multiplier: float
    visual: MeshVisual


#: Mesh visuals of the DH links (link name -> visuals).
DH_LINK_MESHES: dict[str, tuple[MeshVisual, ...]] = {
    "rcm": (MeshVisual("PSM_base.obj", (0.039, -0.40788, -0.07879), (1.5708, 0.0, 3.1416), "arm"),),
    "yaw_link": (MeshVisual("PSM_yaw.obj", (0.0125, 0.0, 0.5265), (3.1416, 0.0, 1.5708), "arm"),),
    "insertion_link": (MeshVisual("housing_Classic_body.obj", (0.0, 0.0, 0.041), (0.0, 0.0, 1.5708), "housing"),
                       MeshVisual("housing_Classic_shaft.obj", (0.0, 0.0, 0.041), (0.0, 0.0, 1.5708), "shaft")),
    "roll_link": (MeshVisual("roll_4162.obj", (0.0, 0.0, -0.0091), (0.0, 0.0, 1.5708), "metal"),
                  MeshVisual("roll_4162_yaw.obj", (0.0, 0.00401, 0.0), (1.5708, 0.0, 0.0), "metal")),
}

#: The parallelogram (and the insertion carriage) in chain order.
PARALLELOGRAM_MESHES: tuple[MimicLink, ...] = (
    MimicLink("pitch_2", "yaw_link", "pitch_2_link", (0.0, 0.0295, 0.5185), True, 1.0,
              MeshVisual("PSM_pitch_2.obj", (0.0, 0.0, 0.0), (0.0, 0.0, -0.27129), "arm")),
    MimicLink("pitch_3", "yaw_link", "pitch_3_link", (0.0, 0.0295, 0.4285), True, 1.0,
              MeshVisual("PSM_pitch_3.obj", (0.0, 0.0, 0.0), (0.0, 0.0, -0.27129), "arm")),
    MimicLink("pitch_4", "pitch_2_link", "pitch_4_link", (0.04178, 0.15007, -0.0137), False, -1.0,
              MeshVisual("PSM_pitch_4.obj", (0.009, 0.0, 0.0), (0.0, -1.5708, 0.0), "arm")),
    MimicLink("pitch_5", "pitch_2_link", "pitch_5_link", (0.04209, 0.18695, -0.02412), False, -1.0,
              MeshVisual("PSM_pitch_5.obj", (0.009, 0.0, 0.0), (0.0, -1.5708, 0.0), "arm")),
    MimicLink("pitch_6", "pitch_4_link", "carriage_link", (-0.520, 0.0, -0.0155), False, 1.0,
              MeshVisual("PSM_insertion.obj", (0.02528, 0.429, 0.0), (0.0, -1.5708, 1.5708), "arm")),
)

#: The jaw mesh in the wrist-yaw link frame at jaw angle 0; the second jaw is it turned by pi about y.
JAW_MESH = "tip_006.obj"
JAW_2_RPY: Vec3 = (0.0, 3.1416, 0.0)

#: Colours (RGBA) of the mesh visuals.
MESH_MATERIALS: dict[str, tuple[float, float, float, float]] = {
    "arm": (0.86, 0.86, 0.88, 1.0), "housing": (0.45, 0.52, 0.66, 1.0), "shaft": (0.12, 0.12, 0.13, 1.0),
    "metal": (0.62, 0.62, 0.64, 1.0),
}
