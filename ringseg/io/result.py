"""``result.json``: the identified segments of a dataset, as written by ``ringseg identify``."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ringseg.core.model import feature_names
from ringseg.fluents.registry import format_atom
from ringseg.identify.params import PROTOTYPE_NOTE, UNSUPERVISED_NOTE
from ringseg.identify.pipeline import Identification, TraceSegments
from ringseg.identify.segmentation import SegmentationParams, changepoint_features


def _arms_acting(acting: np.ndarray, arms: tuple[str, str]) -> list[str]:
    return [a for a, m in zip(arms, acting) if m]


def cut_reasons(tr: TraceSegments, params: SegmentationParams) -> list[dict[str, Any] | None]:
    """Why each segment of a track starts where it does: None for the first (the trace's start) and
    for pre-cut segments; otherwise ``{"features": names of the features whose |d2| peak cut there,
    "fluents_gained": [...], "fluents_lost": [...]}``, the atoms that differ from the previous
    changepoint's (the trace start's for the first changepoint; both None when a frame was missing):
    the change for which Algorithm 1's fluent filter kept the changepoint."""
    seg = tr.segmentation
    if seg is None:
        return [None] * len(tr.bounds)
    names = feature_names(tr.arms)
    out: list[dict[str, Any] | None] = [None]
    for k, cols in enumerate(tr.cuts if tr.cuts is not None else changepoint_features(seg, params)):
        before, after = seg.fluents[k], seg.fluents[k + 1]
        known = before is not None and after is not None
        out.append({"features": [names[j] for j in cols],
                    "fluents_gained": sorted(format_atom(x) for x in after - before) if known else None,
                    "fluents_lost": sorted(format_atom(x) for x in before - after) if known else None})
    return out


def result_json(ident: Identification, frames: str, reference: Sequence[str] = ()) -> dict[str, Any]:
    """The ``result.json`` object (times in s; fluents holding at each segment's start). A segment of
    a per-arm track (:mod:`ringseg.identify.tracks`) has ``"arms": [that arm]`` and ``"track": that arm``;
    ``"cut"`` says which features and fluent changes made its start (:func:`cut_reasons`). The
    recordings named in ``reference`` (``identify --reference PATH``, classified with the others to
    give the seeds) are listed under ``"reference"`` and their segments have ``"reference": true``."""
    segs = []
    i = 0
    for tr in ident.traces:
        cuts = cut_reasons(tr, ident.params.segmentation)
        for (a, b), fl, act, cut in zip(tr.bounds, tr.fluents, tr.features.acting, cuts):
            row = {"recording": tr.name, "start": round(float(a), 6), "end": round(float(b), 6),
                   "arms": [tr.track] if tr.track else _arms_acting(act, tr.arms), "action": ident.ours.labels[i],
                   "distance": round(float(ident.ours.distance[i]), 6),
                   "fluents": None if fl is None else sorted(format_atom(x) for x in fl), "cut": cut}
            if tr.track:
                row["track"] = tr.track
            if tr.name in reference:
                row["reference"] = True
            if ident.ours.groups is not None:
                row["group"] = int(ident.ours.groups[i])
            segs.append(row)
            i += 1
    note = PROTOTYPE_NOTE if ident.params.mode == "prototype" else UNSUPERVISED_NOTE
    out: dict[str, Any] = {"mode": ident.params.mode, "frames": frames, "parameters": ident.params.to_dict(),
                           "labels_used": note, "segments": segs}
    if reference:
        out["reference"] = list(reference)
    if ident.ours.seeds:
        out["seeds"] = {c: _seg_ref(ident, j) for c, j in ident.ours.seeds.items()}
    return out


def _seg_ref(ident: Identification, j: int) -> dict[str, Any]:
    i = 0
    for tr in ident.traces:
        if j < i + len(tr.bounds):
            a, b = tr.bounds[j - i]
            return {"recording": tr.name, "start": float(a), "end": float(b)}
        i += len(tr.bounds)
    raise IndexError(j)


