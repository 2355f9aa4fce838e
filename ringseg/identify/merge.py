"""Merging adjacent segments that the kinematics do not tell apart (``SegmentationParams.merge``).

A segment's signature is the mean of the normalised, low-passed features over its samples; its
spread is the RMS distance of its samples from that mean. Two adjacent segments are one motion when
their means are closer than the recording's typical within-segment spread (the median spread over
its segments): the cut between them separates nothing the trace itself varies by. The closest such
pair is merged first, the merged segment's mean and spread recomputed, until no pair is closer than
the (fixed) typical spread. No label and no per-task constant: the threshold is the recording's own.
"""

from __future__ import annotations

import numpy as np


def _stats(x: np.ndarray) -> tuple[np.ndarray, float]:
    mean = x.mean(axis=0)
    return mean, float(np.sqrt(((x - mean) ** 2).sum(axis=1).mean()))


def merge_similar(time: np.ndarray, features: np.ndarray, changepoints: np.ndarray,
                  keep: np.ndarray | None = None) -> np.ndarray:
    """The ``changepoints`` (s, sorted) left after merging (module docstring).

    ``time``: (n,) s; ``features``: (n, k) normalised low-passed signature; ``keep``: Booleans, one
    per changepoint, that are never removed (e.g. a change of fluents); None: all may go.
    """
    cps = np.asarray(changepoints, dtype=float)
    if len(cps) == 0:
        return cps
    keep = np.zeros(len(cps), dtype=bool) if keep is None else np.asarray(keep, dtype=bool)
    edges = np.searchsorted(time, cps)
    bounds = [0, *map(int, edges), len(time)]
    segs = [features[a:b] for a, b in zip(bounds[:-1], bounds[1:])]
    stats = [_stats(s) if len(s) else (np.zeros(features.shape[1]), 0.0) for s in segs]
    typical = float(np.median([s for _, s in stats]))
    alive = list(range(len(cps)))  # indices of changepoints still standing
    parts = [(bounds[i], bounds[i + 1]) for i in range(len(segs))]
    while alive:
        gaps = [np.linalg.norm(stats[k][0] - stats[k + 1][0]) if not keep[alive[k]] else np.inf
                for k in range(len(alive))]
        k = int(np.argmin(gaps))
        if not gaps[k] < typical:
            break
        a, b = parts[k][0], parts[k + 1][1]
        parts[k:k + 2] = [(a, b)]
        stats[k:k + 2] = [_stats(features[a:b])]
        del alive[k]
    return cps[alive]
