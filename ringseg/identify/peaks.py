"""Algorithm 1's candidate changepoints: peaks of |second derivative|, where each is placed, the speed gate.

Per feature, peaks of |d2| above ``alpha`` times that feature's max |d2| (``find_peaks(height=...)``),
the first and last ``savgol_window // 2`` samples masked (the filter has no full window there) and
idle features skipped. Each peak is placed by ``placement`` (see
:class:`ringseg.identify.segmentation.SegmentationParams`) and has a strength, the sum over the
active features of |d2| / max|d2| at the peak's sample; the candidates are the union over the features.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from scipy.signal import find_peaks, peak_widths

from ringseg.core.errors import ParameterError

if TYPE_CHECKING:
    from ringseg.identify.segmentation import SegmentationParams

#: Where a changepoint is put relative to its peak of |second derivative| (see SegmentationParams).
PLACEMENTS: tuple[str, ...] = ("peak", "motion")

#: Rows of |d2| that :func:`feature_peaks` holds at once (2^16: 8 MiB for 16 features), so a long
#: trace's peak search adds a block and one column to d2, not d2's size three times over.
ROW_BLOCK = 2 ** 16

#: One feature's peaks: (signature column, sample indices where they are placed, their strengths).
FeaturePeaks = tuple[int, np.ndarray, np.ndarray]


def candidate_peaks(d2: np.ndarray, params: SegmentationParams, active: np.ndarray | None = None,
                    velocity: np.ndarray | None = None, speeds: np.ndarray | None = None,
                    peak_max: np.ndarray | None = None,
                    top: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The union over the features of their placed peaks: ``(sample indices, strengths)``, sorted.

    ``d2``: (n, k) second derivative; ``active``: (k,) non-idle features (None: all); ``velocity``:
    (n, k) first derivative, needed by ``placement="motion"``; ``speeds``: (n, 2) tool speeds in m/s
    (:func:`ringseg.identify.signal.tool_speeds`) for ``params.speed_gate``, None: no gate. A
    sample reached by several peaks keeps the largest strength. ``peak_max``, ``top``: see
    :func:`feature_peaks` and :func:`gate_by_speed` (None: from ``d2`` and ``speeds`` themselves).
    """
    return union_peaks(placed_peaks(d2, params, active, velocity, speeds, peak_max, top))


def union_peaks(found: list[FeaturePeaks]) -> tuple[np.ndarray, np.ndarray]:
    """The union of per-feature peaks: ``(sample indices, strengths)`` sorted by index, a sample
    reached by several keeping the largest strength."""
    if not any(len(i) for _, i, _ in found):
        return np.zeros(0, dtype=int), np.zeros(0)
    idx = np.concatenate([i for _, i, _ in found])
    st = np.concatenate([w for _, _, w in found])
    order = np.lexsort((-st, idx))  # by index, strongest first within an index
    idx, st = idx[order], st[order]
    first = np.r_[True, idx[1:] != idx[:-1]]
    return idx[first], st[first]


def placed_peaks(d2: np.ndarray, params: SegmentationParams, active: np.ndarray | None = None,
                 velocity: np.ndarray | None = None, speeds: np.ndarray | None = None,
                 peak_max: np.ndarray | None = None, top: np.ndarray | None = None) -> list[FeaturePeaks]:
    """:func:`feature_peaks` after the speed gate (:func:`gate_by_speed`); arguments as in
    :func:`candidate_peaks`."""
    return gate_by_speed(feature_peaks(d2, params, active, velocity, peak_max), speeds, params.speed_gate, top)


def placement_velocity(time: np.ndarray, filtered: np.ndarray, params: SegmentationParams) -> np.ndarray | None:
    """(n, k) the first derivative of ``filtered`` along ``time`` (s) when ``placement="motion"``
    needs it, else None."""
    return np.gradient(filtered, time, axis=0) if params.placement == "motion" else None


def feature_peaks(d2: np.ndarray, params: SegmentationParams, active: np.ndarray | None = None,
                  velocity: np.ndarray | Callable[[int, np.ndarray], np.ndarray] | None = None, peak_max: np.ndarray | None = None,
                  search: np.ndarray | None = None) -> list[FeaturePeaks]:
    """Per feature with peaks: ``(column, sample indices where its peaks are placed, their strengths)``.

    ``placement="peak"``: at the peak's maximum; ``"motion"``: a peak where the feature speeds up
    (d2 and ``velocity`` have one sign) at its left crossing of ``onset_height`` of its prominence
    (``peak_widths``), where the motion starts; one where it slows down at its right crossing,
    where the motion stops (``velocity``: (n, k), or a function ``velocity(column, samples)`` giving
    that column's velocity at the (m,) sample indices, made when needed). ``peak_max``: (k,) each feature's max |d2| that ``alpha`` and the
    strengths are relative to; None: the max over ``d2`` (less the masked edges), as offline.
    ``search``: (k,) Booleans, the features whose peaks are looked for (None: every active one);
    strengths still sum over every active feature.
    """
    if params.placement == "motion" and (velocity is None or not callable(velocity) and np.shape(velocity) != np.shape(d2)):
        raise ParameterError("velocity", f"placement 'motion' needs a velocity of shape {np.shape(d2)}")
    n = d2.shape[0]
    edge = params.savgol_window // 2
    inner = d2[edge:n - edge]  # a view; |d2| is taken a block of rows or one column at a time
    if inner.size == 0:
        return []
    blocks = range(0, len(inner), ROW_BLOCK)
    if peak_max is None:
        peak_max = np.max([np.abs(inner[a:a + ROW_BLOCK]).max(axis=0) for a in blocks], axis=0)
    peak_max = np.asarray(peak_max, dtype=float)
    if active is not None:
        peak_max = np.where(active, peak_max, 0.0)
    on = peak_max > 0
    total = np.empty(len(inner))
    for a in blocks:  # each row's sum is its own: the same numbers as one block
        total[a:a + ROW_BLOCK] = (np.abs(inner[a:a + ROW_BLOCK])[:, on] / peak_max[on]).sum(axis=1)
    out: list[FeaturePeaks] = []
    for j in np.flatnonzero(on if search is None else on & np.asarray(search, dtype=bool)):
        column = np.abs(inner[:, j])
        idx, _ = find_peaks(column, height=params.alpha * peak_max[j])
        strength = total[idx]
        if params.placement == "motion" and len(idx):
            _, _, left, right = peak_widths(column, idx, rel_height=params.onset_height)
            at = idx + edge
            slowing = d2[at, j] * (velocity(j, at) if callable(velocity) else velocity[at, j]) < 0
            idx = np.where(slowing, np.floor(right), np.ceil(left)).astype(int)
        out.append((int(j), idx + edge, strength))
    return out


def gate_by_speed(found: list[FeaturePeaks], speeds: np.ndarray | None, fraction: float,
                  top: np.ndarray | None = None) -> list[FeaturePeaks]:
    """Drop the position/orientation peaks of :func:`feature_peaks` placed where their arm's tool is
    faster than ``fraction`` x its top speed (99th percentile; ``speeds`` (n, 2) m/s from
    :func:`ringseg.identify.signal.tool_speeds`). Jaw peaks, arms that never move, ``fraction`` 0
    and ``speeds`` None: kept. ``top``: (2,) each arm's top speed in m/s; None: the 99th
    percentile of ``speeds``, as offline."""
    if not fraction or speeds is None:
        return found
    top = np.percentile(speeds, 99, axis=0) if top is None else np.asarray(top, dtype=float)
    out = []
    for j, idx, strength in found:
        slot, col = divmod(j, 8)
        if col == 7 or slot > 1 or not top[slot] > 0:
            out.append((j, idx, strength))
            continue
        slow = speeds[idx, slot] < fraction * top[slot]
        out.append((j, idx[slow], strength[slow]))
    return out
