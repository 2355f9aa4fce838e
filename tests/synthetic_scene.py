"""Synthetic RGB-D frames of a ring-transfer board, ray-cast with open3d (no twin needed).

Used by the perception tests only: torus rings, capped-cylinder pegs and a box base plate
(top surface at z = 0, board frame), flat-coloured, seen by a pinhole camera. Depth is the z along
the optical axis (pixel (u, v) centred at u, v, the OpenCV convention), optional Gaussian noise.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import open3d as o3d

from ringseg.core.model import CameraIntrinsics, ObjectPoses, RGBDFrame

#: Flat RGB colours of the synthetic scene.
RGB: dict[str, tuple[int, int, int]] = {
    "red": (200, 30, 30), "green": (30, 170, 50), "blue": (30, 60, 200), "yellow": (220, 200, 30),
    "grey": (128, 128, 128), "board": (140, 178, 140), "arm": (40, 40, 45), "background": (20, 20, 20),
}


@dataclass
class SyntheticScene:
    """Object geometry (m, board frame). ``rings``: colour -> (centre (3,), normal (3,))."""

    rings: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    pegs: dict[str, tuple[np.ndarray, float]] = field(default_factory=dict)  # id -> (base xy, height)
    ring_radius: float = 0.015
    tube_radius: float = 0.002
    peg_radius: float = 0.003
    board_size: tuple[float, float] = (0.20, 0.16)
    occluders: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)  # boxes (centre, size)

    def truth(self) -> ObjectPoses:
        return ObjectPoses(
            rings={c: np.asarray(p, float) for c, (p, _) in self.rings.items()},
            pegs={k: np.array([xy[0], xy[1], h]) for k, (xy, h) in self.pegs.items()},
            base=np.zeros(3), ring_radius=self.ring_radius)


def default_synthetic_scene() -> SyntheticScene:
    """The twin's default layout (pegs 15 mm tall, rr = 15 mm): red ring on grey0, green on grey1,
    blue on the red peg, yellow lifted and tilted above the board's centre."""
    s = SyntheticScene()
    xy = {"red": (-0.0225, -0.045), "green": (0.0225, -0.045), "blue": (-0.0225, 0.045),
          "yellow": (0.0225, 0.045), "grey0": (-0.0675, 0.045), "grey1": (0.0675, 0.045),
          "grey2": (-0.0675, -0.045), "grey3": (0.0675, -0.045)}
    for k, v in xy.items():
        s.pegs[k] = (np.array(v), 0.015)
    up = np.array([0.0, 0.0, 1.0])
    s.rings["red"] = (np.array([*xy["grey0"], s.tube_radius]), up)
    s.rings["green"] = (np.array([*xy["grey1"], s.tube_radius]), up)
    s.rings["blue"] = (np.array([*xy["red"], 0.006]), up)
    tilt = np.array([0.0, np.sin(0.9), np.cos(0.9)])
    s.rings["yellow"] = (np.array([0.01, 0.0, 0.05]), tilt)
    return s


def default_camera(width: int = 640, height: int = 480, distance: float = 0.35,
                   elevation_deg: float = 90.0) -> tuple[CameraIntrinsics, np.ndarray]:
    """A RealSense-like pinhole looking at the board centre from ``distance`` m, ``elevation_deg``
    above the board (90: straight down, as the twin's default camera; less: from -y)."""
    f = 615.0 * width / 640.0
    K = CameraIntrinsics(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0)
    el = np.radians(elevation_deg)
    eye = np.array([0.0, -distance * np.cos(el), distance * np.sin(el)])
    z = -eye / np.linalg.norm(eye)
    x = np.array([1.0, 0.0, 0.0])
    y = np.cross(z, x)
    if elevation_deg >= 90.0:
        eye, z, y = np.array([0.0, 0.0, distance]), np.array([0.0, 0.0, -1.0]), np.array([0.0, -1.0, 0.0])
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = eye
    return K, T


def _rotation_to(normal: np.ndarray) -> np.ndarray:
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, n)
    s, c = np.linalg.norm(v), float(z @ n)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx * ((1 - c) / s ** 2)


def _meshes(scene: SyntheticScene) -> list[tuple[str, o3d.geometry.TriangleMesh]]:
    out = []
    w, d = scene.board_size
    board = o3d.geometry.TriangleMesh.create_box(w, d, 0.01).translate((-w / 2, -d / 2, -0.01))
    out.append(("board", board))
    for c, (p, n) in scene.rings.items():
        m = o3d.geometry.TriangleMesh.create_torus(scene.ring_radius, scene.tube_radius, 60, 16)
        m.rotate(_rotation_to(n), center=(0, 0, 0)).translate(p)
        out.append((f"ring:{c}", m))
    for k, (xy, h) in scene.pegs.items():
        m = o3d.geometry.TriangleMesh.create_cylinder(scene.peg_radius, h, 32, 1)
        m.translate((xy[0], xy[1], h / 2))
        out.append((f"peg:{k}", m))
    for centre, size in scene.occluders:
        m = o3d.geometry.TriangleMesh.create_box(*size).translate(np.asarray(centre) - np.asarray(size) / 2)
        out.append(("arm", m))
    return out


def render_synthetic(scene: SyntheticScene, intrinsics: CameraIntrinsics, board_from_camera: np.ndarray,
                     noise_m: float = 0.0, seed: int = 0) -> tuple[RGBDFrame, np.ndarray, list[str]]:
    """Ray-cast ``scene``: (frame, (h, w) int32 object index per pixel (-1 background), object names)."""
    rs = o3d.t.geometry.RaycastingScene()
    names = []
    for name, m in _meshes(scene):
        rs.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(m))
        names.append(name)
    K = intrinsics
    u, v = np.meshgrid(np.arange(K.width, dtype=float), np.arange(K.height, dtype=float))
    dirs_c = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], -1).reshape(-1, 3)
    R, t = board_from_camera[:3, :3], board_from_camera[:3, 3]
    dirs = dirs_c @ R.T
    rays = np.hstack([np.broadcast_to(t, dirs.shape), dirs]).astype(np.float32)
    ans = rs.cast_rays(o3d.core.Tensor(rays))
    depth = ans["t_hit"].numpy().reshape(K.height, K.width)  # t along an unnormalised ray = z
    gid = ans["geometry_ids"].numpy().astype(np.int64).reshape(K.height, K.width)
    hit = np.isfinite(depth)
    seg = np.where(hit, gid, -1).astype(np.int32)
    palette = np.array([RGB["grey" if n.startswith("peg:grey") else n.split(":")[-1]] if ":" in n else RGB[n]
                        for n in names] + [RGB["background"]], dtype=np.uint8)
    rgb = palette[np.where(hit, seg, len(names))]
    rng = np.random.default_rng(seed)
    depth = np.where(hit, depth, 0.0).astype(np.float32)
    if noise_m > 0:
        depth = np.where(hit, depth + rng.normal(0.0, noise_m, depth.shape), 0.0).astype(np.float32)
    frame = RGBDFrame(time=0.0, rgb=rgb, depth_m=depth, intrinsics=K, board_from_camera=board_from_camera)
    return frame, seg, names

