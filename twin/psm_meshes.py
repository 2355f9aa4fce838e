"""Converter of the dVRK Classic PSM meshes into the small OBJ files the twin and the viewer draw.

    python3 -m twin.psm_meshes SOURCE [OUT]

``SOURCE`` is a copy of the dVRK community's ``dvrk_model`` (its ``meshes/`` folder, COLLADA, MIT);
``OUT`` defaults to ``urdf/meshes/psm``. Each mesh is read with trimesh (the COLLADA coordinates as
authored, metres; the ``Y_UP`` of the file headers is not applied, as the xacro's placements assume),
split where one file holds parts of different colours, decimated with open3d's quadric decimation to
at most :data:`MESHES` triangles and written as OBJ (vertices rounded to 10 um, no normals). A
development tool: trimesh and open3d are needed only here, never when the twin or the viewer run.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parents[1] / "urdf" / "meshes" / "psm"


@dataclass(frozen=True)
class MeshSource:
    """One vendored mesh: the upstream file (relative to ``dvrk_model/meshes``), the indices of its
    sub-meshes to keep (in file order; None: all), at most ``triangles`` triangles and, when
    ``pieces`` is set, cut across its z axis into that many equal lengths (PyBullet's TinyRenderer visits
    every pixel of a triangle's screen box: the shaft's 0.37 m triangles cost more than the whole arm)."""

    out: str
    source: str
    parts: tuple[int, ...] | None
    triangles: int
    pieces: int | None = None


#: The vendored meshes (names keep the upstream stems).
MESHES: tuple[MeshSource, ...] = (
    MeshSource("PSM_base.obj", "arms/Classic/PSM/PSM_base.dae", None, 1200),
    MeshSource("PSM_yaw.obj", "arms/Classic/PSM/PSM_yaw.dae", None, 2500),
    MeshSource("PSM_pitch_2.obj", "arms/Classic/PSM/PSM_pitch_2.dae", None, 400),
    MeshSource("PSM_pitch_3.obj", "arms/Classic/PSM/PSM_pitch_3.dae", None, 400),
    MeshSource("PSM_pitch_4.obj", "arms/Classic/PSM/PSM_pitch_4.dae", None, 600),
    MeshSource("PSM_pitch_5.obj", "arms/Classic/PSM/PSM_pitch_5.dae", None, 400),
    MeshSource("PSM_insertion.obj", "arms/Classic/PSM/PSM_insertion.dae", None, 1500),
    # the instrument housing file holds the housing body (0), the shaft (1) and a collar (2)
    MeshSource("housing_Classic_body.obj", "instruments/housing/Classic/housing_Classic.dae", (0, 2), 1000),
    MeshSource("housing_Classic_shaft.obj", "instruments/housing/Classic/housing_Classic.dae", (1,), 100, 32),
    MeshSource("roll_4162.obj", "instruments/roll/4162/roll_4162.dae", None, 400),
    MeshSource("roll_4162_yaw.obj", "instruments/roll/4162/roll_4162_yaw.dae", None, 100),
    MeshSource("tip_006.obj", "instruments/tip/006/Classic/tip_006.dae", None, 600),
)


def read_parts(path: Path, parts: tuple[int, ...] | None) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) m and triangles (m, 3) of the chosen sub-meshes of a COLLADA file, node
    transforms applied, duplicate vertices merged."""
    import trimesh

    scene = trimesh.load(str(path), force="scene")
    nodes = list(scene.graph.nodes_geometry)
    chosen = nodes if parts is None else [nodes[i] for i in parts]
    meshes = []
    for node in chosen:
        T, geom = scene.graph[node]
        m = scene.geometry[geom].copy()
        m.apply_transform(T)
        meshes.append(m)
    mesh = trimesh.util.concatenate(meshes)
    mesh.merge_vertices()
    return np.asarray(mesh.vertices, float), np.asarray(mesh.faces, int)


def decimate(vertices: np.ndarray, faces: np.ndarray, triangles: int) -> tuple[np.ndarray, np.ndarray]:
    """At most ``triangles`` triangles by quadric decimation (unchanged when already fewer), without
    degenerate triangles or unused vertices."""
    import open3d as o3d

    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(vertices), o3d.utility.Vector3iVector(faces))
    if len(faces) > triangles:
        mesh = mesh.simplify_quadric_decimation(target_number_of_triangles=triangles)
    mesh.remove_degenerate_triangles()
    mesh.remove_duplicated_triangles()
    mesh.remove_unreferenced_vertices()
    return np.asarray(mesh.vertices, float), np.asarray(mesh.triangles, int)


def cut_along_z(vertices: np.ndarray, faces: np.ndarray, pieces: int) -> tuple[np.ndarray, np.ndarray]:
    """The same surface cut by planes z = const into ``pieces`` equal lengths (no caps added)."""
    import trimesh

    mesh = trimesh.Trimesh(vertices, faces, process=False)
    z0, z1 = mesh.bounds[:, 2]
    cuts = np.linspace(z0, z1, pieces + 1)
    parts = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        part = mesh.slice_plane([0, 0, a], [0, 0, 1]) if a > z0 else mesh
        part = part.slice_plane([0, 0, b], [0, 0, -1]) if b < z1 else part
        parts.append(part)
    out = trimesh.util.concatenate(parts)
    return np.asarray(out.vertices, float), np.asarray(out.faces, int)


def obj_text(vertices: np.ndarray, faces: np.ndarray, header: str) -> str:
    """Wavefront OBJ text: ``header`` comment lines, vertices at 10 um, 1-based triangles."""
    lines = [f"# {h}" for h in header.splitlines()]
    lines += [f"v {x:.5f} {y:.5f} {z:.5f}" for x, y, z in np.round(vertices, 5) + 0.0]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    return "\n".join(lines) + "\n"


def convert(source: Path, out: Path = OUT) -> dict[str, int]:
    """Write every mesh of :data:`MESHES` from ``source`` (a ``dvrk_model`` copy) into ``out``;
    returns file name -> number of triangles written."""
    from ringseg.core.atomic import write_text

    counts = {}
    for m in MESHES:
        v, f = decimate(*read_parts(source / "meshes" / m.source, m.parts), m.triangles)
        if m.pieces is not None:
            v, f = cut_along_z(v, f, m.pieces)
        split = "" if m.pieces is None else f", cut into {m.pieces} lengths along z"
        header = (f"{m.out}: the dVRK's dvrk_model meshes/{m.source}"
                  f"{'' if m.parts is None else f' (sub-meshes {list(m.parts)})'}, MIT (LICENSE beside this file);\n"
                  f"{len(f)} triangles, made by twin/psm_meshes.py (open3d quadric decimation{split})")
        write_text(out / m.out, obj_text(v, f, header))
        counts[m.out] = len(f)
    return counts


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not args:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    counts = convert(Path(args[0]), Path(args[1]) if len(args) > 1 else OUT)
    print(f"wrote {len(counts)} meshes, {sum(counts.values())} triangles")
    return 0


if __name__ == "__main__":
    sys.exit(main())
