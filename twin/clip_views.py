"""Where a video clip of the twin looks from: the scene's RGB-D camera, an overview, or following an arm.

Every view is a pinhole camera (OpenCV axes: x right, y down, z forward) given as intrinsics and a
``board_from_camera`` pose (board frame, m), so :func:`twin.camera.render_buffers` renders it.
"""

from __future__ import annotations

import math

import numpy as np

from ringseg.core.errors import ParameterError
from ringseg.core.model import CameraIntrinsics
from ringseg.io.scene import Scene

#: The views a clip can take (``psm1``/``psm2`` follow that arm's jaw pivot).
VIEWS: tuple[str, ...] = ("camera", "overview", "psm1", "psm2")
#: Image size (px) and vertical field of view (deg) of the overview and follow views.
SIZE_PX = (400, 300)
FOV_DEG = 45.0
#: A follow view sits this far from the jaw pivot (m): sideways away from the board's middle, and up.
FOLLOW_OFFSET_M = (0.12, 0.10)


def pinhole(width: int, height: int, fov_deg: float) -> CameraIntrinsics:
    """Intrinsics of a centred pinhole camera of vertical field of view ``fov_deg`` (deg)."""
    f = (height / 2) / math.tan(math.radians(fov_deg) / 2)
    return CameraIntrinsics(width=width, height=height, fx=f, fy=f, cx=(width - 1) / 2, cy=(height - 1) / 2)


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """(4, 4) ``board_from_camera`` (OpenCV axes) of a camera at ``eye`` looking at ``target`` (m)."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, float))
    if np.linalg.norm(x) < 1e-9:  # looking along up: any horizontal x
        x = np.cross(z, np.array([0.0, 1.0, 0.0]))
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = eye
    return T


def check_view(view: str, scene: Scene) -> str:
    """``view`` checked against :data:`VIEWS` and the scene (:class:`ParameterError` naming the choices)."""
    if view not in VIEWS:
        raise ParameterError("--view", f"expected one of {', '.join(VIEWS)}, got {view!r}")
    if view.startswith("psm") and view.upper() not in scene.board_from_rcm:
        raise ParameterError("--view", f"the scene has no arm {view.upper()} (arms: {', '.join(scene.board_from_rcm)})")
    return view


def view_camera(view: str, scene: Scene, pivots: dict[str, np.ndarray]) -> tuple[CameraIntrinsics, np.ndarray]:
    """(intrinsics, board_from_camera) of ``view`` with the arms' jaw pivots at ``pivots`` (arm -> (3,) m)."""
    if view == "camera":
        return scene.camera, np.asarray(scene.board_from_camera, float)
    K = pinhole(*SIZE_PX, FOV_DEG)
    if view == "overview":  # from the board's -x end, above: the arms left and right
        span = float(max(scene.plate_size[0], scene.plate_size[1]))
        return K, look_at((-0.9 * span, 0.0, 0.8 * span), (0.0, 0.0, 0.0))
    arm = view.upper()
    piv = np.asarray(pivots[arm], float)
    side = float(np.sign(np.asarray(scene.board_from_rcm[arm], float)[1, 3]) or 1.0)
    return K, look_at(piv + np.array([0.0, side * FOLLOW_OFFSET_M[0], FOLLOW_OFFSET_M[1]]), piv)
