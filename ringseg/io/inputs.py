"""The inputs of ``identify``/``evaluate``: recordings, datasets, JIGSAWS tasks or the authors' segments.

:func:`load_inputs` reads the traces and their names; the fluent source of each trace (``--frames``)
is made from them elsewhere (:mod:`ringseg.perception.recorded`, ``twin.fluent_source``), with the
scene beside each recording (:func:`scene_beside`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ringseg.core.errors import InputFileError, ParameterError, SceneError
from ringseg.core.model import Trace
from ringseg.io.jigsaws import read_jigsaws
from ringseg.io.manifest import read_manifest
from ringseg.io.recording import read_recording
from ringseg.io.scene import Scene, load_scene, scene_path_for

KINDS = ("dataset", "jigsaws", "authors", "recordings")


@dataclass(frozen=True)
class Inputs:
    """Loaded inputs of one ``kind`` (:data:`KINDS`): the traces and their names (paths), or for
    ``authors`` no trace and the segment ``folders``; ``dataset_name`` is the folder name of a single
    dataset (None otherwise)."""

    kind: str
    traces: list[Trace]
    names: list[str]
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


@dataclass(frozen=True)
class RecordingRef:
    """A recording of a dataset or given as a PATH, unread: its name (the path as given or as the
    manifest makes it), its path and the keyword arguments of :func:`read_recording` it is read with
    (the labels file a manifest names; a table's read options)."""

    name: str
    path: Path
    options: Mapping[str, Any] = field(default_factory=dict)


#: The kinds whose recordings are read one by one (:func:`recording_refs`).
RECORDING_KINDS = ("dataset", "recordings")


def recording_refs(paths: Sequence[str | Path], read_options: Mapping[str, Any] | None = None) -> list[RecordingRef]:
    """The recordings of PATHs of kind ``dataset`` (every recording of each manifest, with its
    labels) or ``recordings`` (each read with ``read_options``), in order, without reading them."""
    paths = [Path(p) for p in paths]
    if inputs_kind(paths) == "dataset":
        return [RecordingRef(str(rec["path"]), Path(rec["path"]), {"labels": rec.get("labels")})
                for folder in paths for rec in read_manifest(folder)]
    return [RecordingRef(str(p), p, dict(read_options or {})) for p in paths]


def dataset_name(paths: Sequence[str | Path], kind: str) -> str | None:
    """The folder name of a single dataset PATH (None for several, or another kind)."""
    return Path(paths[0]).name if kind == "dataset" and len(paths) == 1 else None


def inputs_kind(paths: Sequence[str | Path]) -> str:
    """The one kind (:func:`input_kind`) of PATHs; :class:`ParameterError` for none, or a mix."""
    if not paths:
        raise ParameterError("PATH", "give at least one path")
    kinds = {Path(p): input_kind(Path(p)) for p in paths}
    if len(set(kinds.values())) > 1:
        raise ParameterError("PATH", "all paths must be of one kind; got " +
                             ", ".join(f"{p} ({k})" for p, k in kinds.items()))
    return next(iter(kinds.values()))


def load_inputs(paths: Sequence[str | Path], read_options: Mapping[str, Any] | None = None) -> Inputs:
    """Read PATHs of one kind (several are one dataset): every recording of a dataset's manifest
    (with its labels), every trial of a JIGSAWS task (its gestures renamed by ``read_options``'
    ``label_map``), each recording given (with ``read_options``, the keyword arguments of
    :func:`read_recording` such as a table's column map), or the authors' folders."""
    paths = [Path(p) for p in paths]
    kind = inputs_kind(paths)
    if kind == "authors":
        return Inputs(kind, [], [], paths, "test-c")
    traces: list[Trace] = []
    names: list[str] = []
    if kind in RECORDING_KINDS:
        for ref in recording_refs(paths, read_options):
            traces.append(read_recording(ref.path, **ref.options))
            names.append(ref.name)
    else:
        for folder in paths:
            trials = list(read_jigsaws(folder, (read_options or {}).get("label_map")))
            traces.extend(trials)
            names.extend(t.source.path for t in trials)
    return Inputs(kind, traces, names, paths, dataset_name(paths, kind))


def scene_beside(path: str | Path, override: str | Path | None = None) -> Scene:
    """The scene a recording was made in (``run.scene.json`` beside it, or the file ``override``,
    ``--scene``); :class:`SceneError` naming that file when it is absent."""
    if override is not None:
        return load_scene(override)
    sp = scene_path_for(path)
    if not sp.is_file():
        raise SceneError(sp, "--frames twin/truth need the scene the recording was made in, beside it")
    return load_scene(sp)
