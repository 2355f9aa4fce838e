"""What an online segmenter is given and gives: the reference's fixed scales, the segments a stream
closes, and the error of a bad stream."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ringseg.core.errors import InputFileError
from ringseg.core.model import Signature
from ringseg.identify.features import SegmentFeatures
from ringseg.identify.segmentation import SegmentationParams
from ringseg.identify.signal import QUAT_BLOCKS, preprocess, sample_rate, second_derivative, tool_speeds


class StreamError(InputFileError):
    """A sample that cannot be used mid-stream (time going backwards, a gap, a bad value)."""


@dataclass(frozen=True)
class ReferenceScales:
    """What the online rules take from a reference execution instead of the stream's own trace.

    Attributes:
        scale: (16,) max |value| per feature in its own units (the normalisation).
        peak_max: (16,) max |d2| per feature of the normalised, low-passed reference (per s^2).
        top_speed: (2,) each arm's top tool speed (m/s, 99th percentile).
        trace_range: (16,) range of the normalised, low-passed reference (f3's tolerance).
        quat_mean: (2, 4) each arm's mean quaternion (x y z w) after the offline sign rule.
        rate_hz: the reference's sample rate (Hz).
    """

    scale: np.ndarray
    peak_max: np.ndarray
    top_speed: np.ndarray
    trace_range: np.ndarray
    quat_mean: np.ndarray
    rate_hz: float

    @staticmethod
    def of(signature: Signature, params: SegmentationParams) -> "ReferenceScales":
        """The scales of a reference ``signature`` with the offline functions (``preprocess``,
        ``second_derivative``, ``tool_speeds``)."""
        time = np.asarray(signature.time, dtype=float)
        values = np.where(np.isfinite(signature.values), signature.values, 0.0)
        filtered = preprocess(time, values, params)
        edge = params.savgol_window // 2
        d2 = np.abs(second_derivative(time, filtered, params))[edge:len(time) - edge]
        canon = values.copy()
        from ringseg.core.rotations import canonical_quaternions

        for block in QUAT_BLOCKS:
            canon[:, block] = canonical_quaternions(values[:, block])
        scale = np.abs(canon).max(axis=0)
        scale[scale == 0] = 1.0
        speeds = tool_speeds(time, values, params.cutoff_hz, params.filter_order)
        top = np.percentile(speeds, 99, axis=0) if speeds is not None else np.zeros(2)
        quat_mean = np.stack([canon[:, b].mean(axis=0) for b in QUAT_BLOCKS])
        return ReferenceScales(scale, d2.max(axis=0), top, filtered.max(axis=0) - filtered.min(axis=0),
                               quat_mean, sample_rate(time))


@dataclass
class ClosedSegment:
    """A segment decided by the online segmenter.

    Attributes:
        start, end: s on the stream's clock.
        track: None (one timeline) or the arm of a per-arm track.
        fluents: the atoms holding at ``start`` (None without a frame).
        features: its f1, f2, f3 (one row).
        decided_at: the stream time (s, its newest sample) at which it was decided.
        arms: the arms that move in it (or the track's arm).
    """

    start: float
    end: float
    track: str | None
    fluents: frozenset | None
    features: SegmentFeatures
    decided_at: float
    arms: tuple[str, ...] = ()
