"""One recording's segmentation as a task (:mod:`ringseg.batch.cluster` runs the tasks).

A recording's work (read it, make its fluent source, whose replay and perception are the twin's
where the fluents need it, Algorithm 1, segment features) needs nothing of the other recordings: a
pure function of a :class:`Recording` (where it lies or its shipped bytes, its read options, its
scene file, or its already read trace for a labelled reference) to its tracks. Classification and
evaluation, which need every segment, run where the results are gathered.

This module knows nothing of the twin: the caller passes the per-recording fluent source maker
(``twin.fluent_source.fluent_source`` from the command line), since ``ringseg`` outside
``ringseg/cli`` never imports ``twin``.
"""

from __future__ import annotations

import contextlib
import shutil
import tempfile
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from ringseg.batch.cluster import Batch, run_each
from ringseg.core.errors import RingsegError


@dataclass(frozen=True)
class Recording:
    """A recording to segment: its ``name`` (the path as given, used in results), where it lies
    (``path``), the keyword arguments of :func:`ringseg.io.recording.read_recording` (``options``:
    a manifest's labels file, a table's column map...), the scene file given instead of the sidecar
    (``scene``, ``--scene``), or the ``trace`` itself when it is already read (a labelled
    reference). When shipped (``--ship``), ``files``: relative name -> bytes of the recording (or a
    bag folder's files) and its sidecars, and ``given``: option or ``scene`` -> (relative name, bytes)
    of the files the options name; written out where the task runs."""

    name: str
    path: str
    options: dict[str, Any] = field(default_factory=dict)
    scene: str | None = None
    trace: Any = None
    files: tuple[tuple[str, bytes], ...] | None = None
    given: tuple[tuple[str, str, bytes], ...] = ()


@dataclass
class Segmented:
    """One recording's result: its tracks (``TraceSegments``) and what its fluent source did
    (:func:`source_summary`)."""

    traces: list
    source: SimpleNamespace | None


#: Options of :class:`Recording` naming a file read where the task runs (shipped with ``--ship``).
FILE_OPTIONS = ("labels", "columns")


def recordings(paths: Sequence[str | Path], read_options: dict[str, Any] | None = None, *,
               scene: str | Path | None = None, ship: bool = False) -> list[Recording]:
    """The recordings of PATHs (a dataset's manifest, or recording files/folders read with
    ``read_options``), unread, in the scene file ``scene`` if given; with ``ship`` their files are
    read as bytes to send to the workers."""
    from ringseg.io.inputs import recording_refs

    out = [Recording(r.name, str(r.path), dict(r.options), None if scene is None else str(scene))
           for r in recording_refs(paths, read_options)]
    return [shipped(r) for r in out] if ship else out


def shipped(rec: Recording) -> Recording:
    """``rec`` with its files' bytes: the recording (a file, or every file of a bag folder; not when
    its trace is given), its labels and scene sidecars where they exist, and the files its options
    and ``scene`` name."""
    from dataclasses import replace

    from ringseg.core.errors import InputFileError
    from ringseg.io.labels import labels_path_for
    from ringseg.io.scene import scene_path_for

    path = Path(rec.path)
    files: list[tuple[str, bytes]] = []
    named = {k: rec.options.get(k) for k in FILE_OPTIONS} | {"scene": rec.scene}
    try:
        if rec.trace is None and path.is_dir():
            files += [(str(Path(path.name) / f.relative_to(path)), f.read_bytes())
                      for f in sorted(path.rglob("*")) if f.is_file()]
        elif rec.trace is None:
            files.append((path.name, path.read_bytes()))
        files += [(side.name, side.read_bytes()) for side in (labels_path_for(path), scene_path_for(path))
                  if side.is_file()]
        given = tuple((key, f"given-{key}/{Path(v).name}", Path(v).read_bytes())
                      for key, v in named.items() if isinstance(v, (str, Path)))
    except OSError as exc:
        raise InputFileError(exc.filename or rec.path, f"cannot be read to ship ({exc.strerror})") from None
    return replace(rec, files=tuple(files), given=given)


@contextlib.contextmanager
def _local(rec: Recording) -> Iterator[tuple[Path, dict[str, Any], str | None]]:
    """The recording's path, read options and scene file where this task runs: as given, or the
    shipped files written into a temporary folder (removed after); a shipped recording's errors name
    its own path."""
    if rec.files is None:
        yield Path(rec.path), rec.options, rec.scene
        return
    tmp = Path(tempfile.mkdtemp(prefix="ringseg-shipped-"))
    try:
        for rel, data in list(rec.files) + [(rel, data) for _, rel, data in rec.given]:
            (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
            (tmp / rel).write_bytes(data)
        here = tmp / Path(rec.path).name
        local = {key: str(tmp / rel) for key, rel, _ in rec.given}
        options = {k: local.get(k, v) for k, v in rec.options.items()}
        try:
            yield here, options, local.get("scene")
        except RingsegError as exc:
            where = exc.where.replace(str(here), rec.path).replace(str(tmp), str(Path(rec.path).parent))
            raise type(exc)(where, exc.what.replace(str(here), rec.path)) from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def source_summary(source: Any) -> SimpleNamespace | None:
    """What a fluent source did, as plain data, so it travels back without the source's replay: its
    scene check's warning and, when it perceives, frames, hidden poses filled, missing frames and
    seconds perceiving (what :func:`ringseg.perception.fluents.frames_note` reads); None otherwise."""
    warning = getattr(source, "scene_warning", None)
    if not getattr(source, "perceives", False):
        return None if warning is None else SimpleNamespace(perceives=False, scene_warning=warning)
    return SimpleNamespace(perceives=True, frames=source.frames, missing=source.missing,
                           max_offset_s=source.max_offset_s, seconds_perceive=source.seconds_perceive,
                           memory=SimpleNamespace(filled_=source.memory.filled_), scene_warning=warning)


def segment_recording(rec: Recording, params: Any, make_source: Callable[..., Any],
                      labels: bool = False) -> Segmented:
    """One recording's task: read it (or take its trace), with ``labels`` require that a labels
    sidecar it has is valid, make its fluent source (``make_source(trace, path, scene=, where=name)``,
    the twin's replay and perception among them) and segment it (``segment_trace``)."""
    from ringseg.identify.pipeline import segment_trace
    from ringseg.io.sidecar import require_labels

    with _local(rec) as (path, options, scene):
        trace = _read(rec, path, options)
        if labels:
            require_labels(trace)
        source = make_source(trace, path, scene=scene, where=rec.name)
        traces = segment_trace(trace, source, params, rec.name)
    return Segmented(traces, source_summary(source))


def read_trace(rec: Recording) -> Any:
    """``rec``'s trace: as given, or read (:func:`ringseg.io.recording.read_recording`, a shipped
    recording from its bytes) where this runs."""
    with _local(rec) as (path, options, _):
        return _read(rec, path, options)


def _read(rec: Recording, path: Path, options: dict[str, Any]) -> Any:
    from ringseg.io.recording import read_recording

    return rec.trace if rec.trace is not None else read_recording(path, **options)


def segment_recordings(recs: Sequence[Recording], params: Any, make_source: Callable[..., Any], *,
                       labels: bool = False, workers: int | None = None, scheduler: str | None = None) -> Batch:
    """:func:`segment_recording` of every recording (see :func:`run_each`): a :class:`Segmented`
    per recording in input order (None where it failed)."""
    import functools

    params.check()
    return run_each(functools.partial(segment_recording, params=params, make_source=make_source, labels=labels),
                    recs, [r.name for r in recs], workers=workers, scheduler=scheduler, desc="identify")
