"""Where ``identify``/``evaluate`` get their inputs: recordings, datasets and fluent (frame) sources.

Frame sources (``--frames``):

- ``none``: kinematics only (no fluent filter, f2 all False);
- ``recorded``: the recording's own camera (RGB-D topics), perceived at each candidate changepoint;
- ``twin``: the twin replays the recording, renders an RGB-D frame at each candidate, perception
  reads it;
- ``truth``: the twin's true object poses at each candidate (no rendering, no perception).

The fluent source of a trace is a callable ``fluents_at(t) -> frozenset | None``; frames are made
only when Algorithm 1 asks (spaced candidates and the trace's start).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ringseg.errors import InputFileError, ParameterError, RingsegError
from ringseg.model import Trace

FRAMES = ("recorded", "twin", "truth", "none")
KINDS = ("dataset", "jigsaws", "authors", "recordings")


@dataclass
class Inputs:
    """Loaded inputs: traces with names and fluent sources, or the authors' segment folders."""

    kind: str
    traces: list[Trace]
    names: list[str]
    sources: list
    folders: list[Path]
    dataset_name: str | None = None


def input_kind(path: Path) -> str:
    """``dataset`` (manifest.json), ``authors`` (coeffs.npy + fluents.txt), ``jigsaws``
    (kinematics/AllGestures + transcriptions) or ``recordings`` (a recording file or bag folder)."""
    if path.is_dir():
        if (path / "manifest.json").is_file():
            return "dataset"
        if (path / "coeffs.npy").exists() or (path / "fluents.txt").exists():
            return "authors"
        if (path / "kinematics").is_dir() and (path / "transcriptions").is_dir():
            return "jigsaws"
    if path.exists():
        return "recordings"
    raise InputFileError(path, "not found")


def read_manifest(folder: Path) -> list[dict]:
    """The ``manifest.json`` recordings of a dataset folder, paths resolved against the folder."""
    mpath = folder / "manifest.json"
    try:
        obj = json.loads(mpath.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputFileError(mpath, f"not valid JSON ({exc})") from None
    recs = obj.get("recordings") if isinstance(obj, dict) else None
    if not isinstance(recs, list) or not recs:
        raise InputFileError(mpath, 'expected {"recordings": [{"path", "labels", ...}, ...]} with at least one recording')
    out = []
    for i, r in enumerate(recs):
        if not isinstance(r, dict) or not isinstance(r.get("path"), str):
            raise InputFileError(f"{mpath}: recordings[{i}].path", "expected a path string")
        rec = dict(r)
        rec["path"] = folder / r["path"]
        if isinstance(r.get("labels"), str):
            rec["labels"] = folder / r["labels"]
        out.append(rec)
    return out


def _read_recording(path: Path, labels=None) -> Trace:
    try:
        from ringseg.io import read_recording
    except ImportError as exc:  # pragma: no cover - only before the reader lands
        raise RingsegError(path, f"the recording reader is not available in this build ({exc})") from None
    return read_recording(path, labels=labels)


def _read_jigsaws(folder: Path) -> list[Trace]:
    try:
        from ringseg.io import read_jigsaws
    except ImportError:
        raise RingsegError(folder, "the JIGSAWS reader (ringseg.io.read_jigsaws) is not available in this build") from None
    return list(read_jigsaws(folder))


def load_inputs(paths: Sequence[str | Path], frames: str) -> Inputs:
    """Load PATHs of one kind (several are one dataset) and make each trace's fluent source."""
    if frames not in FRAMES:
        raise ParameterError("--frames", f"expected one of {', '.join(FRAMES)}, got {frames!r}")
    if not paths:
        raise ParameterError("PATH", "give at least one path")
    paths = [Path(p) for p in paths]
    kinds = {p: input_kind(p) for p in paths}
    if len(set(kinds.values())) > 1:
        raise ParameterError("PATH", "all paths must be of one kind; got " +
                             ", ".join(f"{p} ({k})" for p, k in kinds.items()))
    kind = kinds[paths[0]]
    if kind == "authors":
        return Inputs(kind, [], [], [], paths, "test-c")
    traces: list[Trace] = []
    names: list[str] = []
    if kind == "dataset":
        for folder in paths:
            for rec in read_manifest(folder):
                traces.append(_read_recording(rec["path"], rec.get("labels")))
                names.append(str(rec["path"]))
    elif kind == "jigsaws":
        if frames != "none":
            raise ParameterError("--frames", "JIGSAWS has no scene: use --frames none")
        for folder in paths:
            tr = _read_jigsaws(folder)
            traces.extend(tr)
            names.extend(t.source.path for t in tr)
    else:
        for p in paths:
            traces.append(_read_recording(p))
            names.append(str(p))
    sources = [fluent_source(t, Path(n), frames) for t, n in zip(traces, names)]
    ds = paths[0].name if kind == "dataset" and len(paths) == 1 else None
    return Inputs(kind, traces, names, sources, paths, ds)


def fluent_source(trace: Trace, path: Path, frames: str) -> Callable | None:
    """The fluent source of one trace for ``frames``; None for ``none``."""
    if frames == "none":
        return None
    if frames in ("twin", "truth"):
        return _twin_source(trace, path, render=frames == "twin")
    return _recorded_source(trace, path)


class TwinReplay:
    """A fluent source that replays a trace in the twin and reads fluents at the requested times.

    The world is advanced sample by sample up to each requested time (requests in increasing order
    cost one pass over the trace; an earlier request restarts the replay). At time t the arms are
    placed at the trace's joints and jaws; the objects come from the twin's true poses (``render``
    False: ``--frames truth``) or from perception of a rendered RGB-D frame (``--frames twin``).

    Attributes:
        frames: how many frames were rendered (or truth poses read).
        seconds_render, seconds_perceive, seconds_replay: time spent in each part.
    """

    def __init__(self, trace: Trace, scene, render: bool, noise: bool = True, seed: int = 0, where: str = "trace"):
        self.trace, self.scene, self.render, self.noise, self.seed, self.where = trace, scene, render, noise, seed, where
        missing = [a for a in scene.arms if a not in trace.arms] if hasattr(scene, "arms") else []
        for name, arm in trace.arms.items():
            if arm.joints is None:
                raise InputFileError(where, f"--frames twin/truth replays joints; arm {name} has none")
        if missing:
            raise InputFileError(where, f"the scene has arm(s) {', '.join(missing)} that the recording lacks")
        self.world = None
        self.k = 0
        self.frames = 0
        self.seconds_render = self.seconds_perceive = self.seconds_replay = 0.0

    def _restart(self) -> None:
        from twin.world import World

        if self.world is not None:
            self.world.close()
        self.world = World(self.scene)
        self.k = 0

    def _advance_to(self, t: float) -> None:
        import numpy as np

        time = self.trace.time
        if self.world is None or (self.k > 0 and t < time[self.k - 1] - 1e-9):
            self._restart()
        target = int(np.searchsorted(time, t, side="right"))
        while self.k < target:
            dt = 0.0 if self.k == 0 else float(time[self.k] - time[self.k - 1])
            for name, arm in self.trace.arms.items():
                jaw = None if arm.jaw is None else float(arm.jaw[self.k])
                self.world.set_arm(name, arm.joints[self.k], jaw)
            self.world.step(dt)
            self.k += 1

    def objects(self, t: float):
        """ObjectPoses at time t (s): the twin's truth or perception of its rendered frame."""
        import time as _t

        t0 = _t.perf_counter()
        self._advance_to(t)
        self.seconds_replay += _t.perf_counter() - t0
        self.frames += 1
        if not self.render:
            return self.world.object_poses()
        from ringseg.perception import detect
        from twin.camera import DepthNoise

        t0 = _t.perf_counter()
        frame = self.world.render(noise=DepthNoise() if self.noise else None, seed=self.seed + self.frames)
        t1 = _t.perf_counter()
        det = detect(frame, ring_radius=self.scene.ring_radius, where=f"{self.where}: frame at {t:.2f} s")
        self.seconds_render += t1 - t0
        self.seconds_perceive += _t.perf_counter() - t1
        return det.poses

    def __call__(self, t: float):
        from ringseg.fluents import arm_states_at, compute_fluents

        objects = self.objects(t)
        import time as _t

        t0 = _t.perf_counter()
        out = compute_fluents(objects, arm_states_at(self.trace, t))
        self.seconds_perceive += _t.perf_counter() - t0
        return out

    def close(self) -> None:
        if self.world is not None:
            self.world.close()
            self.world = None


def scene_for(path: Path):
    """The scene beside a recording (``run.scene.json``); SceneError naming it when absent."""
    from ringseg.errors import SceneError
    from twin.scene import load_scene, scene_path_for

    sp = scene_path_for(path)
    if not sp.is_file():
        raise SceneError(sp, "--frames twin/truth need the scene the recording was made in, beside it")
    return load_scene(sp)


def _twin_source(trace: Trace, path: Path, render: bool) -> Callable:
    return TwinReplay(trace, scene_for(path), render=render, where=str(path))


def _recorded_source(trace: Trace, path: Path) -> Callable:
    if not trace.cameras:
        raise InputFileError(path, "--frames recorded needs camera topics in the recording; it has none "
                             "(use --frames twin, truth or none)")
    raise RingsegError(path, "the recorded-camera frame source is not available in this build yet")
