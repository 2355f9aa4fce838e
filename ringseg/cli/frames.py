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


def _twin_source(trace: Trace, path: Path, render: bool) -> Callable:
    raise RingsegError(path, "the twin frame sources are not available in this build yet; use --frames none")


def _recorded_source(trace: Trace, path: Path) -> Callable:
    if not trace.cameras:
        raise InputFileError(path, "--frames recorded needs camera topics in the recording; it has none "
                             "(use --frames twin, truth or none)")
    raise RingsegError(path, "the recorded-camera frame source is not available in this build yet")
