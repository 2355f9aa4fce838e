"""A labelled reference for prototype seeds (``identify --reference PATH``).

The paper's use: one labelled demonstration, many new executions. The reference is read as labelled
traces, which identification puts before the recordings to classify (execution 0 gives the seeds):

- a recording with labels (a ``.labels.json`` beside it, or its format's own labels);
- a dataset folder (``manifest.json``): its first recording, with its labels;
- an earlier ``result.json`` of ``ringseg identify``: the recordings holding its seeds, each seed
  segment labelled with its action and nothing else (so the seeds are that result's own, as far as
  the new segmentation cuts the same segments); the recordings are read again, from the path the
  result names, or relative to the result's folder.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from ringseg.core.errors import InputFileError
from ringseg.core.model import Segment, Trace
from ringseg.io.jsonfile import read_json
from ringseg.io.manifest import read_manifest
from ringseg.io.recording import read_recording
from ringseg.io.sidecar import require_labels


@dataclass(frozen=True)
class Reference:
    """Labelled reference traces (the first gives the seeds), their names, and the path given;
    ``seeds_only``: only the seed segments are labelled (a ``result.json``), not the whole sequence."""

    traces: list[Trace]
    names: list[str]
    path: Path
    seeds_only: bool = False


def is_result_file(path: Path) -> bool:
    """Whether ``path`` is a ``result.json`` of ``ringseg identify`` (a JSON object with segments)."""
    if not (path.is_file() and path.suffix == ".json"):
        return False
    obj = read_json(path, InputFileError, "result file")
    return isinstance(obj, dict) and isinstance(obj.get("segments"), list)


def read_reference(path: str | Path) -> Reference:
    """The labelled reference at ``path`` (see the module's text); :class:`InputFileError` naming the
    path when it is absent or has no labels."""
    p = Path(path)
    if not p.exists():
        raise InputFileError(p, "reference not found")
    if p.is_dir() and (p / "manifest.json").is_file():
        rec = read_manifest(p)[0]
        trace = read_recording(rec["path"], labels=rec.get("labels"))
        return _labelled(Reference([trace], [str(rec["path"])], p))
    if is_result_file(p):
        return _from_result(p)
    trace = require_labels(read_recording(p))
    return _labelled(Reference([trace], [str(p)], p))


def _labelled(ref: Reference) -> Reference:
    if not ref.traces[0].segments:
        raise InputFileError(ref.names[0], "the reference has no labels (a .labels.json beside it); "
                             "seeds come from a labelled recording, a dataset folder or a result.json")
    return ref


def _from_result(path: Path) -> Reference:
    obj = read_json(path, InputFileError, "result file")
    seeds = obj.get("seeds")
    if not isinstance(seeds, dict) or not seeds:
        raise InputFileError(path, "field 'seeds': the result has no seeds (a prototype-mode result.json is needed)")
    names = list(dict.fromkeys(str(s.get("recording")) for s in seeds.values() if isinstance(s, dict)))
    traces, found = [], []
    for name in names:
        rec = Path(name) if Path(name).exists() else path.parent / name
        if not rec.exists():
            raise InputFileError(path, f"field 'seeds': the recording {name!r} it names is not found "
                                 f"(nor beside the result)")
        segs = []
        for action, seed in seeds.items():
            if not isinstance(seed, dict) or seed.get("recording") != name:
                continue
            try:
                segs.append(Segment(float(seed["start"]), float(seed["end"]), "both", str(action)))
            except (KeyError, TypeError, ValueError):
                raise InputFileError(path, f"field 'seeds.{action}': expected start and end (s)") from None
        traces.append(dataclasses.replace(read_recording(rec, labels=False), segments=tuple(segs)))
        found.append(name)
    return _labelled(Reference(traces, found, path, seeds_only=True))
