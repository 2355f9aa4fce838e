"""A sanity check of a scene against a recording: do the tools stay above the board and inside the
scene's workspace?

The tools' jaw tips in the board frame (computed by the caller from the recording and the scene's
``board_from_rcm``; see ``twin.scene_fit.tips_in_board``) are compared with the board: a tip more than
:data:`MARGIN_M` below the plate's top (z = 0), or more than :data:`MARGIN_M` outside the plate's
footprint (x, y) or above the arm's RCM, means the scene does not describe where the recording was made
(a wrong ``board_from_rcm``, or the default scene for a lab's own setup): one line names the scene
file, the arm, how far and when. 5 mm is above the FK model's error against a dVRK's own reported
pose (under 2 mm on the real Classic PSM table) and the jaw's own size, far below the 20 mm and more
an uncalibrated scene is off by.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ringseg.io.scene import Scene

#: How far (m) a jaw tip may go below the board plane or outside the workspace before a warning.
MARGIN_M = 0.005


@dataclass(frozen=True)
class SceneExcursion:
    """The worst excursion of one arm's jaw tip: ``below_m`` under the board plane and ``outside_m``
    out of the workspace (both >= 0, m), each with the time (s) it is reached."""

    arm: str
    below_m: float
    below_t: float
    outside_m: float
    outside_t: float


def excursions(scene: Scene, tips: Mapping[str, np.ndarray], time: np.ndarray) -> list[SceneExcursion]:
    """Per arm of ``tips`` (arm -> (n, 3) jaw-tip positions in the board frame, m, on ``time`` (n,) s)
    its worst excursion below the board and out of the workspace (the plate's footprint in x, y; z up
    to the arm's RCM)."""
    out = []
    half = np.asarray(scene.plate_size[:2], dtype=float) / 2
    for arm, p in tips.items():
        p = np.asarray(p, dtype=float)
        if not len(p):
            continue
        below = np.maximum(-p[:, 2], 0.0)
        top = float(np.asarray(scene.board_from_rcm[arm])[2, 3]) if arm in scene.board_from_rcm else np.inf
        side = np.maximum(np.abs(p[:, :2]) - half, 0.0).max(axis=1)
        outside = np.maximum(side, np.maximum(p[:, 2] - top, 0.0))
        i, j = int(np.argmax(below)), int(np.argmax(outside))
        out.append(SceneExcursion(arm, float(below[i]), float(time[i]), float(outside[j]), float(time[j])))
    return out


def scene_warning(scene: Scene, tips: Mapping[str, np.ndarray], time: np.ndarray,
                  margin_m: float = MARGIN_M) -> str | None:
    """One line when a jaw tip goes more than ``margin_m`` below the board plane or out of the
    workspace (:func:`excursions`), naming the scene file; None when every tip stays within."""
    parts = []
    for e in excursions(scene, tips, time):
        if e.below_m > margin_m:
            parts.append(f"{e.arm}'s jaw tip goes {1000 * e.below_m:.1f} mm below the board plane (t = {e.below_t:.2f} s)")
        if e.outside_m > margin_m:
            parts.append(f"{e.arm}'s jaw tip leaves the workspace by {1000 * e.outside_m:.1f} mm (t = {e.outside_t:.2f} s)")
    if not parts:
        return None
    return (f"warning: scene {scene.source}: " + "; ".join(parts) + f" (margin {1000 * margin_m:.0f} mm): the scene "
            "may not be where the recording was made; calibrate it (ringseg calibrate) or give --scene")
