"""The tools of a recording in a scene's board frame: jaw tips from FK of the recorded joints (or the
recorded RCM-frame pose), placed by each arm's ``board_from_rcm``; the scene check on them."""

from __future__ import annotations

import numpy as np

from ringseg.core.model import Trace
from ringseg.io.scene import Scene
from ringseg.io.scene_check import MARGIN_M, excursions, scene_warning
from twin.kinematics import TIP_OFFSET_M, fk, tip_from_pivot


def tips_in_rcm(trace: Trace, arm: str) -> np.ndarray | None:
    """(n, 3) jaw-tip positions of ``arm`` relative to its RCM (m): FK of its joints, else its recorded
    RCM-frame pose; None when it has neither."""
    a = trace.arms[arm]
    if a.joints is not None:
        return tip_from_pivot(fk(a.joints))[:, :3, 3]
    if a.local_position is not None and a.local_orientation is not None:
        from scipy.spatial.transform import Rotation

        z = Rotation.from_quat(a.local_orientation).as_matrix()[:, :, 2]
        return a.local_position + z * TIP_OFFSET_M
    return None


def tips_in_board(trace: Trace, scene: Scene) -> dict[str, np.ndarray]:
    """arm -> (n, 3) jaw tips in the board frame (m), for every arm of both the trace and the scene."""
    out = {}
    for arm in trace.arms:
        if arm not in scene.board_from_rcm:
            continue
        p = tips_in_rcm(trace, arm)
        if p is not None:
            T = np.asarray(scene.board_from_rcm[arm], dtype=float)
            out[arm] = p @ T[:3, :3].T + T[:3, 3]
    return out


def check_scene(trace: Trace, scene: Scene) -> str | None:
    """The one-line scene warning for ``trace`` in ``scene`` (:func:`ringseg.io.scene_check.scene_warning`)."""
    return scene_warning(scene, tips_in_board(trace, scene), trace.time)


def scene_check(trace: Trace, scene: Scene) -> dict:
    """What ``ringseg info`` shows: the scene file, its warning (None when the tools stay within the
    margin) and each arm's worst excursions below the board and out of the workspace (mm)."""
    tips = tips_in_board(trace, scene)
    return {"scene": scene.source, "margin_mm": 1000 * MARGIN_M, "warning": scene_warning(scene, tips, trace.time),
            "arms": {e.arm: {"below_board_mm": round(1000 * e.below_m, 2), "outside_workspace_mm": round(1000 * e.outside_m, 2)}
                     for e in excursions(scene, tips, trace.time)}}
