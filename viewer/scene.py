"""The 3-D scene as meshcat commands: board, pegs, rings and PSMs from the URDF (through yourdfpy; the
arms' OBJ meshes embedded as triangle buffers, :mod:`viewer.meshes`).

Everything is in the board frame (z up), placed under the meshcat path ``/meshcat``. Static
geometry becomes meshcat ``set_object`` / ``set_transform`` / ``set_property`` commands (lowered
dicts, serialised with msgpack by :mod:`viewer.page`); what moves is described by the kinematic
tree of each arm (:func:`arm_model`) and by :mod:`viewer.animation` tracks, which the page's own
script applies to the meshcat scene nodes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import meshcat.geometry as mg
import numpy as np
from meshcat.commands import SetObject, SetProperty, SetTransform
from meshcat.path import Path as MPath

from ringseg.core.errors import InputFileError
from ringseg.core.model import peg_color
from viewer.meshes import mesh_geometry, mesh_material, rgb_int

#: RGB (0..1) of the ring and peg colours.
RGB: dict[str, tuple[float, float, float]] = {
    "red": (0.85, 0.10, 0.10), "green": (0.10, 0.70, 0.15), "blue": (0.10, 0.25, 0.90),
    "yellow": (0.95, 0.85, 0.10), "grey": (0.55, 0.55, 0.55),
}
#: Pegs are drawn darker than rings so a ring's colour on screen is the ring's.
PEG_SHADE = 0.55
#: The camera preset does not draw what is nearer than this to the RGB-D camera (m): in the twin's scenes
#: the real arms' bodies (0.5 m above their RCMs) surround the camera, and would hide the board.
CAMERA_NEAR_M = 0.15


@dataclass(frozen=True)
class SceneGeometry:
    """What the viewer draws of a twin scene (board frame, metres).

    Attributes:
        board_size: (3,) length x, width y, thickness z of the base plate (top surface at z = 0).
        pegs: peg id -> (3,) peg tip position (the peg stands from z = 0 to the tip).
        peg_radius: peg radius.
        ring_radius: ring centre-line radius (rr).
        ring_tube: ring tube radius.
        rings: ring colours present.
        board_from_rcm: arm -> (4, 4) RCM pose in the board frame.
        board_from_camera: (4, 4) camera pose (OpenCV axes), or None.
        camera_fov_deg: vertical field of view of that camera.
    """

    board_size: tuple[float, float, float]
    pegs: Mapping[str, np.ndarray]
    peg_radius: float
    ring_radius: float
    ring_tube: float
    rings: tuple[str, ...]
    board_from_rcm: Mapping[str, np.ndarray] = field(default_factory=dict)
    board_from_camera: np.ndarray | None = None
    camera_fov_deg: float = 50.0


@dataclass(frozen=True)
class ArmModel:
    """One arm's URDF kinematic tree and visuals, ready for the page.

    Attributes:
        name: arm name (``PSM1``).
        root: the URDF root link.
        joints: dicts in parent-before-child order: name, type, parent, child, origin (16 floats,
            column-major), axis (3), mimic (``{"joint", "multiplier", "offset"}`` or None).
        actuated: names of the non-fixed, non-mimic joints, in track column order.
        links: link name -> list of visual commands' relative paths.
        pivot_link: the link whose origin is the jaw pivot (what ``measured_cp`` reports).
        base: (4, 4) pose of the URDF root in the board frame.
    """

    name: str
    root: str
    joints: list[dict[str, Any]]
    actuated: tuple[str, ...]
    links: tuple[str, ...]
    pivot_link: str
    base: np.ndarray
    commands: list[dict[str, Any]]


def colmajor(T: np.ndarray) -> list[float]:
    """A 4x4 matrix as 16 floats in column-major order (three.js ``Matrix4.fromArray``)."""
    return [float(v) for v in np.asarray(T, dtype=float).T.ravel()]


def _rot_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def _translate(p) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def material(rgb, opacity: float = 1.0, wireframe: bool = False) -> mg.Material:
    """A Lambert material of RGB (0..1) colour ``rgb``."""
    return mg.MeshLambertMaterial(color=rgb_int(rgb), opacity=opacity, transparent=opacity < 1.0, wireframe=wireframe)


def _path(*parts: str) -> MPath:
    return MPath(("meshcat",) + tuple(parts))


def torus(radius: float, tube: float, n_major: int = 48, n_minor: int = 16) -> mg.TriangularMeshGeometry:
    """A torus around the local z axis (a ring lying flat), centre-line ``radius``, tube ``tube`` (m)."""
    u = np.linspace(0, 2 * np.pi, n_major, endpoint=False)
    v = np.linspace(0, 2 * np.pi, n_minor, endpoint=False)
    U, V = np.meshgrid(u, v, indexing="ij")
    verts = np.stack([(radius + tube * np.cos(V)) * np.cos(U), (radius + tube * np.cos(V)) * np.sin(U),
                      tube * np.sin(V)], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    a = i * n_minor + j
    b = ((i + 1) % n_major) * n_minor + j
    c = ((i + 1) % n_major) * n_minor + (j + 1) % n_minor
    d = i * n_minor + (j + 1) % n_minor
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return mg.TriangularMeshGeometry(verts.astype(np.float32), faces.astype(np.uint32))


def environment_commands() -> list[dict[str, Any]]:
    """Neutral grey background, no grid or axes (so object colours are unambiguous on screen)."""
    return [
        SetProperty("top_color", [0.93, 0.93, 0.93], MPath(("Background",))).lower(),
        SetProperty("bottom_color", [0.70, 0.70, 0.72], MPath(("Background",))).lower(),
        SetProperty("visible", False, MPath(("Grid",))).lower(),
        SetProperty("visible", False, MPath(("Axes",))).lower(),
    ]


def board_commands(scene: SceneGeometry) -> list[dict[str, Any]]:
    """The base plate, the pegs (standing on z = 0) and one node per ring at ``/meshcat/rings/<colour>``."""
    lx, ly, lz = scene.board_size
    cmds = [SetObject(mg.Box([lx, ly, lz]), material((0.80, 0.78, 0.72)), _path("board")).lower(),
            SetTransform(_translate([0, 0, -lz / 2]), _path("board")).lower()]
    for peg_id, tip in scene.pegs.items():
        tip = np.asarray(tip, dtype=float)
        h = max(float(tip[2]), 1e-4)
        kind = peg_color(peg_id)
        rgb = RGB.get(kind, RGB["grey"])
        shade = tuple(c * PEG_SHADE for c in rgb) if kind != "grey" else rgb
        p = _path("pegs", peg_id)
        cmds.append(SetObject(mg.Cylinder(h, scene.peg_radius), material(shade), p).lower())
        cmds.append(SetTransform(_translate([tip[0], tip[1], h / 2]) @ _rot_x(np.pi / 2), p).lower())
    geom = torus(scene.ring_radius, scene.ring_tube)
    for color in scene.rings:
        cmds.append(SetObject(geom, material(RGB.get(color, RGB["grey"])), _path("rings", color)).lower())
    return cmds


def marker_commands(arm: str, size: float = 0.004) -> list[dict[str, Any]]:
    """A small sphere at ``/meshcat/<arm>/pivot`` showing the jaw pivot the twin computed."""
    return [SetObject(mg.Sphere(size), material((0.1, 0.1, 0.1), opacity=0.6), _path(arm, "pivot")).lower()]


def _visual_geometry(geom, where: str, folder: Path):
    """(meshcat geometry, extra transform) of a URDF visual: a primitive, or an OBJ mesh (its file
    relative to the URDF's ``folder``; :mod:`viewer.meshes`)."""
    if geom.mesh is not None:
        name = geom.mesh.filename
        if not name.lower().endswith(".obj") or "://" in name:
            raise InputFileError(where, f"expected OBJ mesh files relative to the URDF, got {name!r}")
        return mesh_geometry(folder / name, geom.mesh.scale), np.eye(4)
    if geom.box is not None:
        return mg.Box([float(v) for v in geom.box.size]), np.eye(4)
    if geom.cylinder is not None:
        return mg.Cylinder(float(geom.cylinder.length), float(geom.cylinder.radius)), _rot_x(np.pi / 2)
    if geom.sphere is not None:
        return mg.Sphere(float(geom.sphere.radius)), np.eye(4)
    raise InputFileError(where, "expected box, cylinder, sphere or OBJ mesh visuals")


def _ordered_joints(robot, where: str) -> tuple[str, list]:
    children = {j.child for j in robot.joints}
    roots = [lk.name for lk in robot.links if lk.name not in children]
    if len(roots) != 1:
        raise InputFileError(where, f"expected one root link, got {roots}")
    by_parent: dict[str, list] = {}
    for j in robot.joints:
        by_parent.setdefault(j.parent, []).append(j)
    order, stack = [], [roots[0]]
    while stack:
        link = stack.pop()
        for j in by_parent.get(link, []):
            order.append(j)
            stack.append(j.child)
    return roots[0], order


def arm_model(urdf_path: str | Path, arm: str, base: np.ndarray, pivot_link: str) -> ArmModel:
    """Load a PSM URDF with yourdfpy and describe arm ``arm`` placed at ``base`` (4x4, board frame).

    Raises :class:`InputFileError` naming the URDF when it cannot be read or lacks ``pivot_link``.
    """
    import yourdfpy

    where = str(urdf_path)
    try:
        urdf = yourdfpy.URDF.load(str(urdf_path), build_scene_graph=False, load_meshes=False)
    except Exception as exc:  # yourdfpy raises many kinds
        raise InputFileError(where, f"cannot load the URDF ({exc})") from exc
    robot = urdf.robot
    root, order = _ordered_joints(robot, where)
    link_names = tuple(lk.name for lk in robot.links)
    if pivot_link not in link_names:
        raise InputFileError(where, f"no link {pivot_link!r} (links: {', '.join(link_names)})")
    materials = {m.name: m for m in robot.materials}
    joints, actuated = [], []
    for j in order:
        mimic = None
        if j.mimic is not None:
            mimic = {"joint": j.mimic.joint, "multiplier": float(j.mimic.multiplier if j.mimic.multiplier is not None else 1.0),
                     "offset": float(j.mimic.offset or 0.0)}
        axis = [float(v) for v in (j.axis if j.axis is not None else (1.0, 0.0, 0.0))]
        joints.append({"name": j.name, "type": j.type, "parent": j.parent, "child": j.child,
                       "origin": colmajor(j.origin if j.origin is not None else np.eye(4)),
                       "axis": axis, "mimic": mimic})
        if j.type != "fixed" and mimic is None:
            actuated.append(j.name)
    cmds: list[dict[str, Any]] = []
    for link in robot.links:
        for k, vis in enumerate(link.visuals):
            geom, extra = _visual_geometry(vis.geometry, f"{where}: link {link.name}", Path(urdf_path).parent)
            mat = vis.material
            rgba = None
            if mat is not None:
                rgba = mat.color.rgba if mat.color is not None else (
                    materials[mat.name].color.rgba if mat.name in materials and materials[mat.name].color is not None else None)
            rgba = rgba if rgba is not None else (0.75, 0.75, 0.78, 1.0)
            p = _path(arm, "links", link.name, f"v{k}")
            origin = vis.origin if vis.origin is not None else np.eye(4)
            shade = mesh_material if vis.geometry.mesh is not None else material
            cmds.append(SetObject(geom, shade(rgba[:3], opacity=float(rgba[3])), p).lower())
            cmds.append(SetTransform(origin @ extra, p).lower())
    return ArmModel(name=arm, root=root, joints=joints, actuated=tuple(actuated), links=link_names,
                    pivot_link=pivot_link, base=np.asarray(base, dtype=float), commands=cmds)


def arm_spec(model: ArmModel) -> dict[str, Any]:
    """The JSON the page needs to pose an arm's links from its joint track."""
    return {"name": model.name, "root": model.root, "joints": model.joints, "actuated": list(model.actuated),
            "links": list(model.links), "pivot_link": model.pivot_link, "base": colmajor(model.base)}


def scene_spec(scene: SceneGeometry) -> dict[str, Any]:
    """Camera presets and sizes the page uses (board frame, z up)."""
    lx, ly, _ = scene.board_size
    span = float(max(lx, ly))
    presets: dict[str, Any] = {
        # from the -x end, above: the arms stand left and right, the board's middle stays clear
        "overview": {"position": [-0.9 * span, 0.0, 0.8 * span], "target": [0.0, 0.0, 0.0], "up": [0, 0, 1],
                     "fov": 45.0},
    }
    if scene.board_from_camera is not None:
        T = np.asarray(scene.board_from_camera, dtype=float)
        presets["camera"] = {"position": T[:3, 3].tolist(), "target": (T[:3, 3] + 0.3 * T[:3, 2]).tolist(),
                             "up": (-T[:3, 1]).tolist(), "fov": scene.camera_fov_deg, "near": CAMERA_NEAR_M}
    for arm, T in scene.board_from_rcm.items():
        rcm = np.asarray(T, dtype=float)[:3, 3]
        presets[arm] = {"follow": arm, "offset": [0.0, float(np.sign(rcm[1]) or 1.0) * 0.12, 0.10]}
    return {"span": span, "presets": presets, "rings": list(scene.rings), "ring_radius": scene.ring_radius,
            "ring_rgb": {c: list(RGB.get(c, RGB["grey"])) for c in scene.rings}}
