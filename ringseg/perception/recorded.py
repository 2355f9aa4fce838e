"""Fluents from a recording's own RGB-D camera (``--frames recorded``).

The camera frame nearest each time Algorithm 1 asks about is perceived, with the camera pose of the
scene beside the recording (the paper's camera-PSM calibration).
"""

from __future__ import annotations

import dataclasses
import time as _time
from pathlib import Path

import numpy as np

from ringseg.core.errors import InputFileError, NoFrameError
from ringseg.core.model import Trace
from ringseg.fluents.arms import arm_states_at
from ringseg.io.cameras import rgbd_frame_at
from ringseg.io.inputs import Inputs, scene_beside
from ringseg.io.scene import Scene
from ringseg.perception.fluents import perceive_fluents
from ringseg.perception.memory import StaticMemory


class RecordedFluents:
    """A fluent source ``fluents_at(t) -> frozenset | None`` from the recording's RGB-D topics.

    A time with no frame within ``max_offset_s`` (s) gives None (no frame: Algorithm 1 keeps the
    changepoint). A peg or the board hidden in a frame is where it was last seen (``memory``).

    Attributes:
        frames: frames perceived; missing: times with no frame near them.
        memory: the pegs and board seen so far (:class:`StaticMemory`).
        seconds_perceive: time spent perceiving and computing fluents (s, wall clock).
    """

    perceives = True

    def __init__(self, trace: Trace, scene: Scene, max_offset_s: float = 0.1, where: str = "recording"):
        self.trace, self.scene, self.max_offset_s, self.where = trace, scene, max_offset_s, where
        self.memory = StaticMemory()
        self.frames = 0
        self.missing = 0
        self.seconds_perceive = 0.0

    def __call__(self, t: float) -> frozenset | None:
        try:
            frame = rgbd_frame_at(self.trace, t, self.max_offset_s)
        except NoFrameError:
            self.missing += 1
            return None
        t0 = _time.perf_counter()
        frame = dataclasses.replace(frame, board_from_camera=np.asarray(self.scene.board_from_camera, dtype=float))
        out = perceive_fluents(frame, arm_states_at(self.trace, t), ring_radius=self.scene.ring_radius,
                               memory=self.memory, where=f"{self.where}: frame at {t:.3f} s").fluents
        self.frames += 1
        self.seconds_perceive += _time.perf_counter() - t0
        return out


def recorded_source(trace: Trace, path: str | Path, scene: str | Path | None = None) -> RecordedFluents:
    """The recorded-camera fluent source of the trace read from ``path`` (its scene beside it, or the
    scene file ``scene``);
    :class:`InputFileError` when the recording has no camera topics."""
    if not trace.cameras:
        raise InputFileError(path, "--frames recorded needs camera topics in the recording; it has none "
                             "(use --frames twin, truth or none)")
    return RecordedFluents(trace, scene_beside(path, scene), where=str(path))


def recorded_sources(inputs: Inputs, scene: str | Path | None = None) -> list[RecordedFluents]:
    """One :class:`RecordedFluents` per trace of ``inputs`` (in the scene file ``scene`` if given)."""
    return [recorded_source(t, n, scene) for t, n in zip(inputs.traces, inputs.names)]
