"""Link poses of a URDF kinematic tree, vectorised over samples (numpy twin of the page's JavaScript).

Used by the live view (which sends meshcat an animation of link poses) and to check the URDF
chain against the twin's DH forward kinematics without a browser.
"""

from __future__ import annotations

import numpy as np

from viewer.scene import ArmModel


def _motion(kind: str, axis: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(n, 4, 4) joint motion: rotation about / translation along the unit ``axis`` by ``v`` (n,)."""
    n = len(v)
    M = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
    if kind == "prismatic":
        M[:, :3, 3] = axis[None, :] * v[:, None]
    elif kind in ("revolute", "continuous"):
        x, y, z = axis / (np.linalg.norm(axis) or 1.0)
        c, s = np.cos(v), np.sin(v)
        t = 1 - c
        M[:, 0, 0], M[:, 0, 1], M[:, 0, 2] = t * x * x + c, t * x * y - s * z, t * x * z + s * y
        M[:, 1, 0], M[:, 1, 1], M[:, 1, 2] = t * x * y + s * z, t * y * y + c, t * y * z - s * x
        M[:, 2, 0], M[:, 2, 1], M[:, 2, 2] = t * x * z - s * y, t * y * z + s * x, t * z * z + c
    return M


def link_poses(model: ArmModel, q: np.ndarray) -> dict[str, np.ndarray]:
    """Board-frame poses of every link: link -> (n, 4, 4), for actuated joint values ``q`` (n, k)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    if q.shape[1] != len(model.actuated):
        raise ValueError(f"{model.name}: expected {len(model.actuated)} joint columns, got {q.shape[1]}")
    n = q.shape[0]
    values = {name: q[:, k] for k, name in enumerate(model.actuated)}
    T = {model.root: np.broadcast_to(model.base, (n, 4, 4))}
    for j in model.joints:
        if j["mimic"] is not None:
            src = values.get(j["mimic"]["joint"], np.zeros(n))
            v = j["mimic"]["multiplier"] * src + j["mimic"]["offset"]
        else:
            v = values.get(j["name"], np.zeros(n))
        values[j["name"]] = v
        origin = np.asarray(j["origin"], dtype=float).reshape(4, 4).T  # stored column-major
        T[j["child"]] = T[j["parent"]] @ origin @ _motion(j["type"], np.asarray(j["axis"], float), v)
    return T
