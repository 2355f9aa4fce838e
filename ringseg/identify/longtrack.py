"""A long track's signature and segment features, without its (n, 16) signature held beside its low-pass.

A track longer than ``HELD_SAMPLES`` (:mod:`ringseg.identify.pipeline`) is low-passed in its own
signature's array (:func:`ringseg.identify.segmentation.segment_signature`'s ``overwrite``), so its
raw values are gone once it is segmented. Its segment features read them only for each segment's
extent (the position columns), so they are made again from the trace a run of segments at a time
(:func:`track_rows`): the same float64 values as the whole signature's rows.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from ringseg.core.model import Signature, Trace
from ringseg.identify.features import SegmentFeatures, segment_features
from ringseg.identify.params import IdentifyParams
from ringseg.identify.segmentation import Segmentation
from ringseg.identify.tracks import arm_signature

#: The signature's position columns (x y z of each arm slot), which a segment's extent reads.
POSITION_COLUMNS: tuple[int, ...] = (0, 1, 2, 8, 9, 10)

#: The arm arrays :meth:`ringseg.core.model.Trace.signature` reads.
SIGNATURE_ARRAYS: tuple[str, ...] = ("jaw", "position", "orientation", "local_position", "local_orientation")

#: ``rows(lo, hi)``: (hi - lo, 16) rows lo:hi of a track's signature in its own units.
Rows = Callable[[int, int], np.ndarray]


def track_signature(trace: Trace, slot: int | None) -> Signature:
    """The (n, 16) signature of a track, in an array of its own: the trace's, with the other arm
    held still for a per-arm track (``slot``: its arm slot; None: both arms)."""
    sig = trace.signature(allow_missing=True)
    return sig if slot is None else arm_signature(sig, slot, copy=False)


def track_rows(trace: Trace, slot: int | None, lo: int, hi: int) -> np.ndarray:
    """(hi - lo, 16) rows lo:hi of :func:`track_signature`, made from the trace's row 0 (where a
    per-arm track holds the other arm still) and rows lo:hi only."""
    rows = np.r_[0, lo:hi]
    arms = {name: replace(a, **{f: getattr(a, f)[rows] for f in SIGNATURE_ARRAYS if getattr(a, f) is not None})
            for name, a in trace.arms.items()}
    return track_signature(replace(trace, time=trace.time[rows], arms=arms), slot).values[1:]


def partly_finite(values: np.ndarray) -> bool:
    """Whether a position column of the (n, 16) signature ``values`` is finite in part only."""
    return any(np.isfinite(c).any() and not np.isfinite(c).all() for c in (values[:, j] for j in POSITION_COLUMNS))


def features_in_blocks(seg: Segmentation, bounds: list[tuple[float, float]], fluents: list, params: IdentifyParams,
                       rows: Rows, arms: tuple[str, str], slot: int | None, scale: np.ndarray, partial: bool,
                       block: int) -> SegmentFeatures:
    """:func:`segment_features` of a long track, over runs of segments spanning at most ``block``
    samples each (views of the track's low-pass, ``rows`` of its signature), with the trace's range
    and ``scale`` ((16,) :func:`ringseg.identify.signal.column_scales` of its signature): each
    segment's features are computed by the same operations on the same samples. One call over the
    whole track when ``partial`` (:func:`partly_finite`: a position column's extent test is made
    over the whole column)."""
    time, n = seg.time, len(seg.time)
    if partial:
        return segment_features(time, seg.filtered, bounds, fluents, seg.active, params.features,
                                raw=rows(0, n), arms=arms, lead=slot)
    b = np.asarray(bounds, dtype=float).reshape(-1, 2)
    s0 = np.searchsorted(time, b[:, 0], side="left")
    s1 = np.searchsorted(time, b[:, 1], side="right")
    trace_range = seg.filtered.max(axis=0) - seg.filtered.min(axis=0)
    parts, k0 = [], 0
    while k0 < len(b):
        k1 = max(int(np.searchsorted(s1, s0[k0] + block, side="right")), k0 + 1)
        lo, hi = int(s0[k0]), int(s1[k1 - 1])
        parts.append(segment_features(time[lo:hi], seg.filtered[lo:hi], bounds[k0:k1], fluents[k0:k1], seg.active,
                                      params.features, raw=rows(lo, hi), arms=arms, lead=slot,
                                      trace_range=trace_range, raw_scale=scale))
        k0 = k1
    return SegmentFeatures.concatenate(parts)
