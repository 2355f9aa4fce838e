"""The layered render of a twin world (docs/twin.md, Render speed): a cached render of what stays put
(board, pegs, resting rings) and renders of what moves (arms, held and falling rings) in the pixel
windows it can cover, depth-tested against it (:func:`twin.camera.composite`).

The result is one whole render's frame, up to a few silhouette pixels. Where the resting rings differ
from the last render's (the first render, rings set anew for each frame) the frame is one whole render
instead: the layer is made once they stay put.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np
import pybullet as pb

from ringseg.core.rotations import matrix_from_quat
from ringseg.io.scene import Scene
from twin import camera
from twin import robot as rb


class LayeredRenderer:
    """Renders one PyBullet client's scene camera in layers.

    Attributes:
        static: (resting rings' poses, :class:`twin.camera.Layer`) of the cached layer, or None.
    """

    def __init__(self, client: int, scene: Scene, bodies: Iterable[int], robots: Mapping[str, rb.LoadedRobot],
                 ring_half_extents: tuple[float, float, float]):
        self.client, self.scene, self.robots = client, scene, robots
        # each body's per-link colours, to hide a body (alpha 0: TinyRenderer skips it) and show it again
        self._colours: dict[int, dict[int, tuple]] = {}
        for body in bodies:
            self._colours[body] = {}
            for vis in pb.getVisualShapeData(body, physicsClientId=client):
                self._colours[body].setdefault(vis[1], tuple(vis[7]))
        self._arm_corners: dict[str, tuple[list[int], list[np.ndarray]] | None] = {}
        for arm, r in robots.items():
            corners = camera.visual_corners(client, r.body)
            self._arm_corners[arm] = None if corners is None else (list(corners), list(corners.values()))
        self._ring_corners = camera.box_corners(ring_half_extents)
        self.static: tuple[tuple, camera.Layer] | None = None
        self._last_key: tuple | None = None  # the resting rings' poses at the last layered render

    def show(self, bodies: list[int], visible: bool) -> None:
        """Draw ``bodies`` (their recorded colours) or hide them (alpha 0)."""
        for body in bodies:
            for link, rgba in self._colours[body].items():
                pb.changeVisualShape(body, link, rgbaColor=rgba if visible else (*rgba[:3], 0.0),
                                     physicsClientId=self.client)

    def moving_boxes(self, ring_bodies: list[int]) -> list[np.ndarray] | None:
        """Per arm and per ring body of ``ring_bodies``: (m, 8, 3) board-frame corners of boxes around
        its visual shapes; None when an arm's visuals have no known extent."""
        out = []
        for arm, r in self.robots.items():
            known = self._arm_corners[arm]
            if known is None:
                return None
            links, corners = known
            moving = [link for link in links if link >= 0]
            states = iter(pb.getLinkStates(r.body, moving, computeForwardKinematics=True,
                                           physicsClientId=self.client) if moving else [])
            poses = [pb.getBasePositionAndOrientation(r.body, physicsClientId=self.client) if link < 0
                     else next(states)[4:6] for link in links]
            R = matrix_from_quat(np.array([q for _, q in poses]))
            out.append(np.concatenate([(ck @ Rk.T + pos).reshape(-1, 8, 3)
                                       for (pos, _), Rk, ck in zip(poses, R, corners)]))
        for body in ring_bodies:
            pos, q = pb.getBasePositionAndOrientation(body, physicsClientId=self.client)
            out.append((self._ring_corners @ matrix_from_quat(np.array(q)).T + pos)[None])
        return out

    def render(self, *, fixed: list[int], resting_rings: list[int], moving: list[int], moving_rings: list[int],
               with_segmentation: bool):
        """rgb, depth (m), ids (None unless ``with_segmentation``) of the scene camera. ``fixed``: the
        bodies of the cached layer (board, pegs, ``resting_rings``); ``moving``: the others (arms,
        ``moving_rings``)."""
        s, c = self.scene, self.client
        K, pose = s.camera, s.board_from_camera
        key = tuple((body, *pb.getBasePositionAndOrientation(body, physicsClientId=c)) for body in resting_rings)
        stable, self._last_key = key == self._last_key, key
        if self.static is None or self.static[0] != key:
            if not stable:  # changed since the last render (or the first one): a layer may not pay off
                return camera.render_arrays(c, K, pose)
            self.show(moving, False)
            try:
                self.static = key, camera.render_layer(c, K, pose)
            finally:
                self.show(moving, True)
        boxes = self.moving_boxes(moving_rings)
        if boxes is None:
            windows = [(0, 0, K.width, K.height)]
        else:
            windows = camera.merge_windows([w for w in (camera.pixel_window(K, pose, b) for b in boxes) if w])
        parts = []
        if windows:
            self.show(fixed, False)
            try:
                for win in windows:
                    parts.append((win, *camera.render_buffers(c, K, pose, window=win, segmentation=with_segmentation)))
            finally:
                self.show(fixed, True)
        return camera.composite(self.static[1], parts, with_ids=with_segmentation)
