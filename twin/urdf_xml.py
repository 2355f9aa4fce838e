"""URDF text pieces shared by the generated robot and board files: numbers, frames, links, joints."""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation


def num(x: float) -> str:
    return repr(float(0.0 if abs(x) < 1e-15 else x))


def vec(v) -> str:
    return " ".join(num(x) for x in v)


def rpy_from_matrix(R: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix, gimbal lock handled."""
    sp = float(np.clip(-R[2, 0], -1.0, 1.0))
    pitch = math.asin(sp)
    if math.sqrt(R[2, 1] ** 2 + R[2, 2] ** 2) > 1e-9:
        roll, yaw = math.atan2(R[2, 1], R[2, 2]), math.atan2(R[1, 0], R[0, 0])
    else:  # pitch = +-pi/2: only roll -+ yaw is defined; put it all in roll
        roll, yaw = math.atan2(math.copysign(1.0, sp) * R[0, 1], R[1, 1]), 0.0
    out = np.array([roll, pitch, yaw])
    if not np.allclose(Rotation.from_euler("xyz", out).as_matrix(), R, atol=1e-12):
        raise AssertionError(f"rpy conversion failed for {R}")
    return out


def origin(T: np.ndarray) -> str:
    rpy = rpy_from_matrix(T[:3, :3])
    return f'<origin xyz="{vec(T[:3, 3])}" rpy="{vec(rpy)}"/>'


def rot_x(a: float) -> np.ndarray:
    T = np.eye(4)
    T[1:3, 1:3] = [[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]
    return T


def rot_z(a: float) -> np.ndarray:
    T = np.eye(4)
    T[0:2, 0:2] = [[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]
    return T


def trans(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def inertial(mass: float = 0.05, i: float = 1e-5) -> str:
    return (f'<inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="{num(mass)}"/>'
            f'<inertia ixx="{num(i)}" ixy="0" ixz="0" iyy="{num(i)}" iyz="0" izz="{num(i)}"/></inertial>')


def visual(geometry: str, T: np.ndarray, material: str) -> str:
    return f"<visual>{origin(T)}<geometry>{geometry}</geometry><material name=\"{material}\"/></visual>"


def bar_along_z(length: float, radius: float, z0: float, material: str) -> str:
    """A cylinder on the local z axis from z0 to z0 + length (visual only)."""
    return visual(f'<cylinder radius="{num(radius)}" length="{num(abs(length))}"/>',
                   trans(z=z0 + length / 2), material)


def bar_in_pieces(length: float, radius: float, z0: float, material: str, pieces: int) -> str:
    """:func:`bar_along_z` drawn as ``pieces`` equal cylinders end to end (same outline, cheaper to render)."""
    step = length / pieces
    return "".join(bar_along_z(step, radius, z0 + k * step, material) for k in range(pieces))


def link(name: str, visuals: str = "", mass: float = 0.05) -> str:
    return f'  <link name="{name}">{inertial(mass)}{visuals}</link>\n'


def joint(name: str, kind: str, parent: str, child: str, T: np.ndarray, axis=(0, 0, 1),
           limits: tuple[float, float] | None = None, mimic: tuple[str, float] | None = None) -> str:
    s = f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>{origin(T)}'
    if kind != "fixed":
        s += f'<axis xyz="{vec(axis)}"/>'
    if limits is not None:
        s += f'<limit lower="{num(limits[0])}" upper="{num(limits[1])}" effort="10" velocity="2"/>'
    if mimic is not None:
        s += f'<mimic joint="{mimic[0]}" multiplier="{num(mimic[1])}" offset="0"/>'
    return s + "</joint>\n"


def align_z(direction: np.ndarray) -> np.ndarray:
    """A rotation whose z axis is ``direction``."""
    z = np.asarray(direction, float) / np.linalg.norm(direction)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def frame(position: np.ndarray, z_dir: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = align_z(z_dir)
    T[:3, 3] = position
    return T
