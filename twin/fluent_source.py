"""Fluent sources for ``identify``/``evaluate`` (``--frames``), the twin's among them.

- ``none``: kinematics only (no fluent filter, f2 all False);
- ``recorded``: the recording's own camera (:mod:`ringseg.perception.recorded`);
- ``twin``: the twin replays the recording, renders an RGB-D frame at each candidate changepoint,
  perception reads it;
- ``truth``: the twin's true object poses at each candidate (no rendering, no perception);
- ``kinematic``: atoms from the trace's own jaw and tool motion, no scene, no camera
  (:mod:`ringseg.fluents.kinematic`; JIGSAWS too).

A fluent source is a callable ``fluents_at(t) -> frozenset | None``; frames are made only when
Algorithm 1 asks (spaced candidates and the trace's start). The PyBullet modules are imported only
when a twin source replays (the other sources never load them).
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from ringseg.core.errors import InputFileError, ParameterError
from ringseg.core.model import ObjectPoses, Trace
from ringseg.fluents.arms import arm_states_at
from ringseg.fluents.compute import compute_fluents
from ringseg.fluents.kinematic import KinematicFluents
from ringseg.io.inputs import Inputs, scene_beside
from ringseg.io.scene import Scene
from ringseg.perception.fluents import perceive_fluents
from ringseg.perception.memory import StaticMemory

FRAMES = ("recorded", "twin", "truth", "kinematic", "none")


class TwinFluents:
    """A fluent source that replays a trace in the twin (``twin.replay.replay``).

    ``render`` False (``--frames truth``): one replay gives the true object poses at every sample;
    fluents at t use the poses at the last sample at or before t. ``render`` True (``--frames
    twin``): Algorithm 1 announces its candidate times first (:meth:`prefetch`); one replay renders
    an RGB-D frame (with the twin's depth noise when ``noise``, seeded by ``seed``) at exactly those
    times, and perception reads each frame when its fluents are asked for. The arms' jaw-pivot
    positions and jaws come from the trace (board frame: twin recordings), as the paper combines
    kinematics with the camera's objects. A peg (or the board) hidden in a rendered frame is where it
    was last seen (:class:`StaticMemory`).

    Attributes:
        perceives: ``render`` (whether frames are perceived).
        frames: frames rendered (twin) or truth poses read; missing: always 0 (every time is rendered).
        memory: the pegs and board seen so far (``memory.filled_``: poses taken from it).
        seconds_replay, seconds_perceive: time spent replaying/rendering and perceiving (s).
    """

    missing = 0
    max_offset_s = 0.0

    def __init__(self, trace: Trace, scene: Scene, render: bool, noise: bool = True, seed: int = 0,
                 where: str = "trace"):
        from twin.replay import driven_arms

        replayed, _, _ = driven_arms(trace, scene)
        if not replayed:
            raise InputFileError(where, "--frames twin/truth replay joints; no arm of the scene has joints in the recording")
        self.trace, self.scene, self.render, self.noise, self.seed, self.where = trace, scene, render, noise, seed, where
        from twin.scene_fit import check_scene

        #: the one-line scene check of this trace (None: its tools stay on the board, in the workspace)
        self.scene_warning = check_scene(trace, scene)
        self.perceives = render
        self.memory = StaticMemory()
        self._result = None
        self._frames: dict = {}
        self.frames = 0
        self.seconds_replay = self.seconds_perceive = 0.0

    def _replay(self, times: list[float]) -> None:
        from twin.camera import DepthNoise
        from twin.replay import replay

        t0 = _time.perf_counter()
        self._result = replay(self.trace, self.scene, progress=False, render_at=times,
                              noise=DepthNoise() if (self.render and self.noise) else None, seed=self.seed,
                              pivots=False)
        self._frames.update(self._result.frames)
        self.seconds_replay += _time.perf_counter() - t0

    def prefetch(self, times: Iterable[float]) -> None:
        """Replay once, rendering at ``times`` (s) when frames are rendered (the truth is read from a
        replay already made)."""
        if self.render:
            self._replay(sorted({float(t) for t in times}))
        elif self._result is None:
            self._replay([])

    def truth_source(self) -> TwinFluents:
        """The ``--frames truth`` source of the same trace and scene; made once this source has
        replayed, it reads that replay instead of replaying again (a replay's rings and their
        statuses are the same bits whether or not it renders frames: a render poses the arms between
        two samples and puts them back)."""
        out = TwinFluents.__new__(TwinFluents)
        out.__dict__.update(self.__dict__)
        out.render = out.perceives = False
        out.memory, out._frames, out.frames = StaticMemory(), {}, 0
        out.seconds_replay = out.seconds_perceive = 0.0
        return out

    def truth(self, t: float) -> ObjectPoses:
        """The twin's true object poses at the last sample at or before ``t`` (s)."""
        if self._result is None:
            self._replay([])
        i = max(int(np.searchsorted(self.trace.time, t, side="right")) - 1, 0)
        return self._result.object_poses(i)

    def __call__(self, t: float) -> frozenset:
        self.frames += 1
        if not self.render:
            objects = self.truth(t)
            t0 = _time.perf_counter()
            out = compute_fluents(objects, arm_states_at(self.trace, t))
            self.seconds_perceive += _time.perf_counter() - t0
            return out
        if float(t) not in self._frames:
            self._replay([float(t)])  # not announced: one more replay (slow, but correct)
        frame = self._frames.pop(float(t))
        t0 = _time.perf_counter()
        out = perceive_fluents(frame, arm_states_at(self.trace, t), ring_radius=self.scene.ring_radius,
                               memory=self.memory, where=f"{self.where}: frame at {t:.3f} s").fluents
        self.seconds_perceive += _time.perf_counter() - t0
        return out


def twin_sources(inputs: Inputs, *, render: bool, scene: str | Path | None = None) -> list[TwinFluents]:
    """One :class:`TwinFluents` per trace of ``inputs``, in the scene beside each recording (or the
    scene file ``scene``, ``--scene``); ``render`` True renders and perceives frames (``--frames
    twin``), False reads the truth (``truth``)."""
    return [TwinFluents(t, scene_beside(n, scene), render=render, where=n) for t, n in zip(inputs.traces, inputs.names)]


def fluent_source(trace: Trace, path: str | Path, frames: str, scene: str | Path | None = None,
                  where: str | None = None) -> Callable | None:
    """The fluent source for ``--frames`` ``frames`` of one trace read from ``path`` (its scene and
    camera beside it, or the scene file ``scene``; ``where`` names it in errors, default ``path``):
    what a task makes for the recording it holds (:mod:`ringseg.batch`). None for ``none``;
    :class:`ParameterError` for an unknown name."""
    if frames not in FRAMES:
        raise ParameterError("--frames", f"expected one of {', '.join(FRAMES)}, got {frames!r}")
    if frames == "none":
        return None
    if frames == "kinematic":
        return KinematicFluents(trace)
    if frames == "recorded":
        from ringseg.perception.recorded import recorded_source

        return recorded_source(trace, path, scene)
    return TwinFluents(trace, scene_beside(path, scene), render=frames == "twin", where=where or str(path))


def fluent_sources(inputs: Inputs, frames: str, scene: str | Path | None = None) -> list[Callable | None]:
    """The fluent source of each trace of ``inputs`` for ``--frames`` ``frames`` (:data:`FRAMES`;
    None per trace for ``none``), in the scene beside each recording or the scene file ``scene``
    (:func:`fluent_source`). :class:`ParameterError` for an unknown name, or a frame source for
    JIGSAWS (no scene)."""
    if frames not in FRAMES:
        raise ParameterError("--frames", f"expected one of {', '.join(FRAMES)}, got {frames!r}")
    if inputs.kind == "jigsaws" and frames not in ("none", "kinematic"):
        raise ParameterError("--frames", "JIGSAWS has no scene: use --frames none")
    return [fluent_source(t, n, frames, scene) for t, n in zip(inputs.traces, inputs.names)]
