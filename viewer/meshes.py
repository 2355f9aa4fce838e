"""URDF mesh visuals for the page: Wavefront OBJ files read into meshcat triangle meshes (no trimesh).

The page embeds each mesh as float32 vertices and uint32 triangles (meshcat's ``TriangularMeshGeometry``,
msgpack binary); meshcat's three.js computes the normals and the material shades each face flat, so
CAD edges stay sharp without sending normals.
"""

from __future__ import annotations

import functools
from pathlib import Path

import meshcat.geometry as mg
import numpy as np

from ringseg.core.errors import InputFileError


@functools.lru_cache(maxsize=64)
def read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) float32 (the file's units) and triangles (m, 3) uint32 of an OBJ file's ``v`` and
    ``f`` lines (polygons fanned into triangles; ``v/vt/vn`` indices and negative indices allowed).
    Raises :class:`InputFileError` naming the file when it cannot be read or holds no triangle."""
    try:
        lines = Path(path).read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise InputFileError(path, f"cannot read the mesh ({exc.strerror or exc})") from None
    verts: list[list[float]] = []
    faces: list[tuple[int, int, int]] = []
    try:
        for line in lines:
            if line.startswith("v "):
                verts.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("f "):
                idx = [int(tok.split("/")[0]) for tok in line.split()[1:]]
                idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
                faces += [(idx[0], idx[k], idx[k + 1]) for k in range(1, len(idx) - 1)]
    except ValueError as exc:
        raise InputFileError(path, f"not a Wavefront OBJ mesh ({exc})") from None
    V = np.asarray(verts, dtype=np.float32).reshape(-1, 3)
    F = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(F) == 0 or F.min() < 0 or F.max() >= len(V):
        raise InputFileError(path, f"expected triangles indexing its {len(V)} vertices")
    V.setflags(write=False)
    return V, F.astype(np.uint32)


def mesh_geometry(path: Path, scale=None) -> mg.TriangularMeshGeometry:
    """The meshcat geometry of an OBJ file, scaled by the URDF's ``scale`` (3,) when given."""
    V, F = read_obj(Path(path).resolve())
    if scale is not None:
        V = V * np.asarray(scale, dtype=np.float32)
    return mg.TriangularMeshGeometry(V, F)


def rgb_int(rgb) -> int:
    """RGB (0..1) as the 0xRRGGBB integer three.js takes."""
    return round(rgb[0] * 255) << 16 | round(rgb[1] * 255) << 8 | round(rgb[2] * 255)


def mesh_material(rgb, opacity: float = 1.0) -> mg.Material:
    """A flat-shaded Phong material of RGB (0..1) colour ``rgb`` for meshes."""
    return mg.MeshPhongMaterial(color=rgb_int(rgb), opacity=opacity, transparent=opacity < 1.0, flatShading=True,
                                shininess=20)
