"""Algorithm 1's preprocessing: a 16-feature signature made ready for peak detection.

Quaternion signs made continuous (q and -q are one rotation; a flip is a fake step) and the trace's
overall sign fixed (mean quaternion w > 0) so recordings of one motion agree; each feature divided
by its maximum absolute value; a zero-phase Butterworth low-pass (``butter(order, cutoff_hz,
output="sos")`` + ``sosfiltfilt``); the Savitzky-Golay second derivative. Also the idle-feature test
and each arm's tool speed (the speed gate's and the track test's input).
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np
from scipy.ndimage import convolve1d
from scipy.signal import butter, savgol_coeffs, sosfiltfilt

from ringseg.core.errors import ParameterError
from ringseg.core.model import arm_columns
from ringseg.core.rotations import canonical_quaternions

if TYPE_CHECKING:
    from ringseg.identify.segmentation import SegmentationParams

#: Quaternion column blocks of the 16-feature signature.
QUAT_BLOCKS: tuple[slice, slice] = (slice(3, 7), slice(11, 15))

#: A trace longer than this (samples; 2^18, 44 minutes at 100 Hz) is prepared one column at a time
#: (low-pass, second derivative, idle test), each written into an output allocated once:
#: the same float64 operations per column, so the same numbers as the whole-array ones, without
#: the whole-array temporaries (a copy of the signature, the filter's padded copies).
LONG_SAMPLES: int = 1 << 18


def preprocess(time: np.ndarray, values: np.ndarray, params: SegmentationParams,
               overwrite: bool = False) -> np.ndarray:
    """Signs made continuous, divided by max |value|, low-passed: (n, 16) -> (n, 16), unitless.

    ``time``: (n,) s, strictly increasing. NaN columns (a quantity the recording lacks) become 0 and
    so never yield a changepoint. Use :func:`active_features` for the idle test (it needs the values
    before division). ``overwrite``: in a trace longer than :data:`LONG_SAMPLES`, each column's
    low-pass is written over the column itself and ``values`` (a float64 array the caller does not
    read again) is returned; ignored in a shorter trace.
    """
    params.check()
    values = np.asarray(values, dtype=float)
    n = len(time)
    if values.ndim != 2 or values.shape[0] != n:
        raise ParameterError("signature", f"expected ({n}, k) values, got {values.shape}")
    fs = sample_rate(time)
    if params.cutoff_hz >= fs / 2:
        raise ParameterError("cutoff_hz", f"{params.cutoff_hz} Hz is not below the Nyquist frequency "
                             f"{fs / 2:.2f} Hz of this trace")
    sos = lowpass_sos(params.filter_order, params.cutoff_hz, round(fs, 6))
    padlen = 3 * (2 * len(sos) + 1)
    if n <= max(padlen, params.savgol_window):
        raise ParameterError("signature", f"the trace has {n} samples; segmentation needs more than "
                             f"{max(padlen, params.savgol_window)}")
    if n > LONG_SAMPLES:
        return _preprocess_columns(values, sos, values if overwrite else None)
    values = values.copy()
    for block in QUAT_BLOCKS:
        if values.shape[1] >= block.stop and np.isfinite(values[:, block]).all():
            values[:, block] = canonical_quaternions(values[:, block])
    values[:, ~np.isfinite(values).all(axis=0)] = 0.0
    scale = np.abs(values).max(axis=0)
    scale[scale == 0] = 1.0
    values /= scale
    return sosfiltfilt(sos, values, axis=0)


def _preprocess_columns(values: np.ndarray, sos: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """:func:`preprocess`'s steps one column (one quaternion block) at a time: (n, k) -> (n, k),
    written into ``out`` ((n, k) float64; None: a new array; ``values`` itself: in place, each column
    read before it is written, a quaternion block's four before its first)."""
    out = np.empty(values.shape) if out is None else out
    block: dict[int, np.ndarray] = {}  # column -> its canonical quaternion component, one block held
    for j in range(values.shape[1]):
        for b in QUAT_BLOCKS:
            if j == b.start and values.shape[1] >= b.stop and np.isfinite(values[:, b]).all():
                q = canonical_quaternions(values[:, b])
                block = {col: q[:, i] for i, col in enumerate(range(b.start, b.stop))}
                del q
        c = np.array(block.pop(j) if j in block else values[:, j], dtype=float)
        if not np.isfinite(c).all():
            c[:] = 0.0
        scale = np.abs(c).max()
        c /= scale if scale != 0 else 1.0
        out[:, j] = sosfiltfilt(sos, c)
    return out


def normalised(values: np.ndarray) -> np.ndarray:
    """(n, k) ``values`` divided by each column's max |value| (a column of zeros or with NaN: 0),
    not low-passed."""
    v = np.array(values, dtype=float, copy=True)
    v[:, ~np.isfinite(v).all(axis=0)] = 0.0
    scale = np.abs(v).max(axis=0) if len(v) else np.ones(v.shape[1])
    scale[scale == 0] = 1.0
    return v / scale


def active_features(filtered: np.ndarray, values: np.ndarray, params: SegmentationParams,
                    scales: np.ndarray | None = None) -> np.ndarray:
    """(16,) Booleans: the feature's low-passed range in its own units reaches its idle threshold.

    ``filtered`` is the output of :func:`preprocess` for ``values``; the range is scaled back by
    the max |value| the normalisation divided by. ``scales``: in a trace longer than
    :data:`LONG_SAMPLES`, (16,) :func:`column_scales` of ``values`` taken already (``values`` is
    then not read: it may hold the low-pass, :func:`preprocess`'s ``overwrite``); None: from ``values``.
    """
    if len(filtered) > LONG_SAMPLES:
        scale = column_scales(values) if scales is None else scales
        rng = np.array([filtered[:, j].max() - filtered[:, j].min() for j in range(filtered.shape[1])])
        return rng * scale >= params.min_ranges(filtered.shape[1])
    v = np.where(np.isfinite(values), values, 0.0)
    scale = np.abs(v).max(axis=0) if len(v) else np.ones(v.shape[1])
    scale[scale == 0] = 1.0
    rng = (filtered.max(axis=0) - filtered.min(axis=0)) * scale
    return rng >= params.min_ranges(filtered.shape[1])


def column_scales(values: np.ndarray) -> np.ndarray:
    """(n, k) -> (k,) each column's max |value| over its finite values (1 when that is 0), one
    column at a time: the scale :func:`preprocess` divides a column by, in its units."""
    out = np.ones(values.shape[1])
    for j in range(values.shape[1]):
        m = float(np.abs(np.where(np.isfinite(values[:, j]), values[:, j], 0.0)).max()) if len(values) else 0.0
        out[j] = m if m != 0 else 1.0
    return out


def second_derivative(time: np.ndarray, filtered: np.ndarray, params: SegmentationParams,
                      columns: np.ndarray | None = None) -> np.ndarray:
    """Savitzky-Golay second derivative along time: (n, k) -> (n, k), per s^2.

    The filter's convolution kernel (``savgol_coeffs``) applied along axis 0; the first and last
    ``window // 2`` samples use the nearest value beyond the edge (they are masked for detection,
    so ``savgol_filter``'s edge fits are not needed). A trace longer than :data:`LONG_SAMPLES`:
    column by column, and ``columns`` ((k,) Booleans) picks the columns computed (None: all); the
    others are 0, left unwritten (untouched memory).
    """
    kernel = _savgol_kernel(params.savgol_window, params.savgol_polyorder, round(1.0 / sample_rate(time), 9))
    filtered = np.asarray(filtered, dtype=float)
    if len(filtered) > LONG_SAMPLES:
        out = np.zeros((filtered.shape[1], len(filtered)))
        for j in range(filtered.shape[1]) if columns is None else np.flatnonzero(columns):
            out[j] = convolve1d(np.ascontiguousarray(filtered[:, j]), kernel, mode="nearest")
        return out.T
    columns = np.ascontiguousarray(filtered.T)  # time contiguous: 2-3x faster
    return convolve1d(columns, kernel, axis=-1, mode="nearest").T


def gradient_at(values: np.ndarray, time: np.ndarray, samples: np.ndarray, uniform: bool) -> np.ndarray:
    """``np.gradient(values, time)`` ((n,) values along (n,) s) at the interior ``samples`` ((m,)
    indices, 0 < k < n - 1) alone: its second-order central difference by the same float64
    operations, so the same numbers, without (n,) temporaries. ``uniform``: :func:`equal_steps` of
    ``time`` (np.gradient then takes its equal-step form)."""
    k = np.asarray(samples, dtype=np.intp)
    f = np.asarray(values, dtype=float)
    if uniform:
        return (f[k + 1] - f[k - 1]) / (2. * (time[1] - time[0]))
    dx1, dx2 = time[k] - time[k - 1], time[k + 1] - time[k]
    a = -(dx2) / (dx1 * (dx1 + dx2))
    b = (dx2 - dx1) / (dx1 * dx2)
    c = dx1 / (dx2 * (dx1 + dx2))
    return a * f[k - 1] + b * f[k] + c * f[k + 1]


def equal_steps(time: np.ndarray) -> bool:
    """Whether the steps of ``time`` ((n,) s, n >= 2) are all equal."""
    dt = np.diff(time)
    return bool((dt == dt[0]).all())


@lru_cache(maxsize=32)
def lowpass_sos(order: int, cutoff_hz: float, fs: float) -> np.ndarray:
    """Butterworth low-pass in second-order sections: order, cut-off and sampling rate in Hz."""
    return butter(order, cutoff_hz, btype="low", fs=fs, output="sos")


@lru_cache(maxsize=32)
def _savgol_kernel(window: int, polyorder: int, dt: float) -> np.ndarray:
    return savgol_coeffs(window, polyorder, deriv=2, delta=dt, use="conv")


def tool_speeds(time: np.ndarray, values: np.ndarray, cutoff_hz: float, filter_order: int = 2) -> np.ndarray | None:
    """(n, 2) each arm slot's tool speed in m/s: the norm of the gradient of its low-passed (zero
    phase, ``cutoff_hz``) x y z columns; zeros for an arm whose positions are not all finite. None
    when the trace is too short to low-pass. ``values``: (n, 16) signature in its own units."""
    time = np.asarray(time, dtype=float)
    if len(time) < 2:
        return None
    fs = 1.0 / float(np.median(np.diff(time)))
    sos = lowpass_sos(filter_order, min(cutoff_hz, 0.45 * fs), round(fs, 6))
    if len(time) <= 3 * (2 * len(sos) + 1):
        return None
    out = np.zeros((len(time), 2))
    for slot in (0, 1):
        p = np.asarray(values, dtype=float)[:, arm_columns(slot)][:, :3]
        if np.isfinite(p).all():
            out[:, slot] = np.linalg.norm(np.gradient(sosfiltfilt(sos, p, axis=0), time, axis=0), axis=1)
    return out


def sample_rate(time: np.ndarray) -> float:
    """The trace's rate in Hz: 1 / the median step of ``time`` (s, strictly increasing)."""
    dt = np.diff(np.asarray(time, dtype=float))
    if len(dt) == 0 or not (dt > 0).all():
        raise ParameterError("time", "expected at least two strictly increasing stamps")
    return float(1.0 / np.median(dt))
