"""A peer segmenter beside Algorithm 1 (``SegmentationParams.segmenter="ruptures"``): penalised
changepoint detection by ``ruptures`` (Truong et al. 2020) on the same 16 normalised, low-passed
features, for comparison.

Model: piecewise-constant mean with Gaussian noise (``KernelCPD(kernel="linear")``, the l2 cost, solved
exactly by PELT in ruptures' C code). Penalty by the Bayesian information criterion: each
changepoint adds ``d`` means and one location, so on the residual sum of squares of features scaled to
unit noise the penalty is ``(d + 1) * log(n)``. The noise of each feature is estimated from the
recording itself: the median absolute first difference of the normalised (not low-passed) feature
/ (0.6745 * sqrt(2)) (a robust sigma of white noise; a feature without noise takes the median of the
others). Minimum segment: ``min_spacing_s`` (Algorithm 1's spacing rule). ``ruptures`` is imported
only when this segmenter runs (the ``peer`` extra in pyproject.toml).
"""

from __future__ import annotations

import numpy as np

from ringseg.core.errors import ParameterError


def noise_sigma(values: np.ndarray) -> np.ndarray:
    """(k,) robust white-noise sigma per column of ``values`` (n, k): MAD of first differences /
    (0.6745 sqrt 2); a column with zero MAD takes the median of the positive ones (1 if none)."""
    d = np.diff(values, axis=0)
    mad = np.median(np.abs(d - np.median(d, axis=0)), axis=0) / (0.6745 * np.sqrt(2))
    pos = mad[mad > 0]
    return np.where(mad > 0, mad, np.median(pos) if len(pos) else 1.0)


def ruptures_changepoints(time: np.ndarray, normalised: np.ndarray, filtered: np.ndarray,
                          active: np.ndarray, min_spacing_s: float) -> np.ndarray:
    """Changepoints (s, sorted, strictly inside the trace) by BIC-penalised PELT.

    ``normalised``: (n, k) features divided by their max |value| (noise estimate); ``filtered``: (n, k)
    the same low-passed (the signal segmented); ``active``: (k,) non-idle features (the others are left
    out); ``min_spacing_s``: shortest segment (s).
    """
    try:
        import ruptures as rpt
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ParameterError("segmenter", "'ruptures' needs the ruptures package (pip install ringseg[peer])") from e
    cols = np.flatnonzero(active)
    n = len(time)
    if len(cols) == 0 or n < 4:
        return np.zeros(0)
    x = filtered[:, cols] / noise_sigma(normalised[:, cols])
    fs = 1.0 / float(np.median(np.diff(time)))
    min_size = max(2, int(round(min_spacing_s * fs)))
    pen = (len(cols) + 1) * np.log(n)
    bkps = rpt.KernelCPD(kernel="linear", min_size=min_size).fit(np.ascontiguousarray(x)).predict(pen=pen)
    idx = np.asarray([b for b in bkps if 0 < b < n], dtype=int)
    return np.asarray(time[idx], dtype=float)
