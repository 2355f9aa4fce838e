"""The labels sidecar of a recording (``run.bag`` -> ``run.labels.json``, see :mod:`ringseg.io.labels`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from pathlib import Path

from ringseg.core.errors import LabelsError
from ringseg.core.model import Trace
from ringseg.io.labels import labels_path_for, read_labels
from ringseg.io.scene import scene_path_for


def attach_labels(trace: Trace, recording: str | Path, labels: str | Path | bool | None) -> Trace:
    """``trace`` with segments from the sidecar (``labels`` None), a given file, or none (False).

    With ``labels`` None a bad sidecar does not stop the reading: the trace comes without labels
    and its ``source.labels_error`` says why (:func:`require_labels` raises it where labels are
    needed). A sidecar asked for (``True`` or a path) must be good.
    """
    if labels is False:
        return trace
    if labels is None or labels is True:
        side = labels_path_for(recording)
        if not side.exists():
            if labels is True:
                raise LabelsError(side, "file not found (labels were asked for)")
            return trace
        if labels is None:
            try:
                return dataclasses.replace(trace, segments=read_labels(side))
            except LabelsError as exc:
                return dataclasses.replace(trace, segments=None,
                                           source=dataclasses.replace(trace.source, labels_error=(exc.where, exc.what)))
        return dataclasses.replace(trace, segments=read_labels(side))
    return dataclasses.replace(trace, segments=read_labels(labels))


def require_labels(trace: Trace) -> Trace:
    """``trace`` itself when it has labels or none were beside it; the sidecar's error when it was bad."""
    if trace.segments is None and trace.source.labels_error is not None:
        raise LabelsError(*trace.source.labels_error)
    return trace


def with_sidecars(paths: Iterable[str | Path | None]) -> list[Path]:
    """Every given path with the labels and scene sidecars beside it: what a command reads, so what
    its outputs may never replace (``inputs=`` of :func:`ringseg.core.output.check_output_file`)."""
    out: list[Path] = []
    for p in paths:
        if p is not None:
            out += [Path(p), labels_path_for(p), scene_path_for(p)]
    return out
