"""``watch --live``: the tools and the labels in meshcat's own viewer, updated as they are decided.

meshcat's server (:func:`viewer.live.start_server`) gets, through meshcat's ``Visualizer`` over
ZMQ, one sphere per tool (placed at the newest sample's tool position, in the recording's base
frame, at most :data:`UPDATES_HZ` times a second of wall clock) and, above each tool, one box per
action in the action's colour (``ringseg.core.colours``), all hidden but the label of the arm's
latest decided segment (``set_property("visible", ...)``). A page reads the state from meshcat's
scene tree: ``viewer.scene_tree.find(["meshcat", "watch", ARM, "label", ACTION]).object.visible``.
The URL is printed to standard error; the server is ended with the stream.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from ringseg.core.colours import ACTION_COLORS, OTHER_COLOR
from ringseg.core.model import ACTIONS

UPDATES_HZ = 10.0
LABEL_UP_M = 0.03  # the label box above its tool (m)


class LiveWatch:
    """The live view of a watched stream (see the module doc)."""

    def __init__(self, source: str, arms: tuple[str, str] = ("PSM1", "PSM2"), clock=time.monotonic):
        import meshcat
        import meshcat.geometry as g

        from viewer.live import start_server

        self.proc, zmq_url, web_url = start_server()
        self.vis = meshcat.Visualizer(zmq_url=zmq_url)
        self.arms, self.clock, self._last = arms, clock, -np.inf
        self.current: dict[str, str | None] = {a: None for a in arms}
        for k, arm in enumerate(arms):
            self.vis[f"watch/{arm}/tool"].set_object(g.Sphere(0.004), g.MeshLambertMaterial(color=0xdddddd if k else 0x444444))
            for action in ACTIONS:
                node = self.vis[f"watch/{arm}/label/{action}"]
                colour = int(ACTION_COLORS.get(action, OTHER_COLOR).lstrip("#"), 16)
                node.set_object(g.Box([0.012, 0.012, 0.004]), g.MeshLambertMaterial(color=colour))
                node.set_property("visible", False)
        print(f"live: {web_url} ({source}; meshcat-server pid {self.proc.pid})", file=sys.stderr, flush=True)

    def update(self, time_s: np.ndarray | None, values: np.ndarray | None, segments: list) -> None:
        """The newest samples' tool positions (``values`` (m, 16)) and the segments just decided."""
        for s in segments:
            for arm in s.arms:
                if arm not in self.current or self.current[arm] == s.action:
                    continue
                if self.current[arm] is not None:
                    self.vis[f"watch/{arm}/label/{self.current[arm]}"].set_property("visible", False)
                self.vis[f"watch/{arm}/label/{s.action}"].set_property("visible", True)
                self.current[arm] = s.action
        now = self.clock()
        if values is None or not len(values) or now - self._last < 1.0 / UPDATES_HZ:
            return
        self._last = now
        for k, arm in enumerate(self.arms):
            p = values[-1, 8 * k:8 * k + 3]
            if not np.isfinite(p).all():
                continue
            T = np.eye(4)
            T[:3, 3] = p
            self.vis[f"watch/{arm}/tool"].set_transform(T)
            T[2, 3] += LABEL_UP_M
            self.vis[f"watch/{arm}/label"].set_transform(T)

    def finish(self) -> None:
        """End meshcat's server."""
        from viewer.live import stop_server

        stop_server(self.proc)
