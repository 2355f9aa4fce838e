"""Distances of many segments without (N, N) matrices: blocks computed on demand.

:func:`dataset_distances` gives the full matrices of :func:`ringseg.identify.distance.compute_distances`
up to :data:`FULL_MAX` segments and an :class:`OnDemandDistances` above. The rule: one (N, N) float64
matrix is 8 N^2 bytes and the full path holds about five at once (d_e, d_h, a mixed distance and its
temporary, PAM's), so at ``FULL_MAX = 2048`` one matrix is 32 MiB and the full path peaks near
160 MiB; a two-arm 100 Hz recording gives about 3,200 segments an hour, so a 10-hour one (31,700
segments) would need 8 GB a matrix.

Above the limit every distance is computed from the features when it is indexed (``D[:, idx]``,
``D[np.ix_(rows, cols)]``), by the same cdist per pair, so every value is the full matrix's, bit for
bit; the normalisers are the maxima over row blocks (exact). Nearest-prototype classification needs
only (N, k) columns and is unchanged. k-medoids runs CLARA-style: PAM on :func:`clara_sample` (an
evenly spaced sample of ``FULL_MAX`` segments), then every segment goes to its nearest medoid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.distance import cdist

from ringseg.identify.distance import Distances, compute_distances, mixed_of
from ringseg.identify.features import SegmentFeatures

#: The most segments classified on full (N, N) matrices, and the size of the CLARA sample above it.
FULL_MAX: int = 2048
#: Entries of one computed block (2^22 float64: 32 MiB); row blocks hold at most this many.
BLOCK_ENTRIES: int = 1 << 22

KINDS: tuple[str, ...] = ("euclidean", "hamming", "mixed", "boolean", "kinematic")


class DistanceMatrix:
    """An (N, N) distance of one kind (:data:`KINDS`) computed on demand from N segments' features.

    Indexed like an array with two axes (each a slice, an int or a 1-D index array, or an
    ``np.ix_`` pair): ``D[:, idx]`` is (N, len(idx)), ``D[rows, j]`` (len(rows),). ``f1``: (N, F)
    floats; ``booleans``: (N, B) [f2, f3]; ``e_max``, ``h_max``: the normalisers.
    """

    def __init__(self, f1: np.ndarray, booleans: np.ndarray, kind: str, e_max: float = 1.0, h_max: float = 1.0):
        if kind not in KINDS:
            raise ValueError(f"kind: expected one of {', '.join(KINDS)}, got {kind!r}")
        self.f1, self.booleans, self.kind, self.e_max, self.h_max = f1, booleans, kind, e_max, h_max
        self.shape = (len(f1), len(f1))

    def __len__(self) -> int:
        return self.shape[0]

    def __getitem__(self, key) -> np.ndarray:
        if not (isinstance(key, tuple) and len(key) == 2):
            raise TypeError("a DistanceMatrix is indexed by (rows, cols)")
        r, c = (np.asarray(k) if not isinstance(k, slice) else k for k in key)
        if isinstance(r, np.ndarray) and isinstance(c, np.ndarray) and r.ndim == c.ndim == 1 and r.size and c.size:
            raise TypeError("paired index arrays are not supported: use np.ix_(rows, cols)")
        rows, cols = _positions(r, len(self)), _positions(c, len(self))
        out = self.block(rows, cols)
        return out[_squeezed(r), _squeezed(c)]

    def block(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """(len(rows), len(cols)) the distances between the segments ``rows`` and ``cols``."""
        de = dh = None
        if self.kind in ("euclidean", "kinematic", "mixed"):
            de = cdist(self.f1[rows], self.f1[cols], metric="euclidean")
        if self.kind in ("hamming", "boolean", "mixed"):
            b = self.booleans
            dh = cdist(b[rows], b[cols], metric="hamming") if b.shape[1] else np.zeros((len(rows), len(cols)))
        if self.kind == "euclidean":
            return de
        if self.kind == "hamming":
            return dh
        if self.kind == "kinematic":
            return de / self.e_max
        if self.kind == "boolean":
            return dh / self.h_max
        return mixed_of(de, dh, self.e_max, self.h_max)


def _squeezed(k) -> int | slice:
    """0 where an int index drops its axis, ``:`` otherwise."""
    return 0 if not isinstance(k, slice) and np.ndim(k) == 0 else slice(None)


def _positions(k, n: int) -> np.ndarray:
    """The 1-D row (or column) positions an index names: a slice, an int, or an index array (any shape)."""
    if isinstance(k, slice):
        return np.arange(n)[k]
    return np.asarray(k, dtype=np.intp).reshape(-1)


@dataclass(frozen=True)
class OnDemandDistances(Distances):
    """:class:`Distances` whose matrices are :class:`DistanceMatrix` objects (nothing (N, N) is held)."""

    def _of(self, kind: str) -> DistanceMatrix:
        e: DistanceMatrix = self.euclidean  # type: ignore[assignment]
        return DistanceMatrix(e.f1, e.booleans, kind, self.e_max, self.h_max)

    def mixed(self) -> DistanceMatrix:  # type: ignore[override]
        return self._of("mixed")

    def boolean(self) -> DistanceMatrix:  # type: ignore[override]
        return self._of("boolean")

    def kinematic(self) -> DistanceMatrix:  # type: ignore[override]
        return self._of("kinematic")


def row_blocks(n_rows: int, n_cols: int) -> list[slice]:
    """Consecutive slices of ``range(n_rows)`` whose (rows, n_cols) block holds at most
    :data:`BLOCK_ENTRIES` entries (one row at least)."""
    step = max(1, BLOCK_ENTRIES // max(n_cols, 1))
    return [slice(a, min(a + step, n_rows)) for a in range(0, n_rows, step)]


def normalisers(f1: np.ndarray, booleans: np.ndarray) -> tuple[float, float]:
    """The d_e and d_h normalisers (the largest pairwise distances; 1 when 0), by row blocks of the
    upper triangle: the values :func:`ringseg.identify.distance.compute_distances` gives."""
    n = len(f1)
    e_max = h_max = 0.0
    for s in row_blocks(n, n):
        e_max = max(e_max, float(cdist(f1[s], f1[s.start:], metric="euclidean").max()))
        if booleans.shape[1]:
            h_max = max(h_max, float(cdist(booleans[s], booleans[s.start:], metric="hamming").max()))
    return (e_max if e_max > 0 else 1.0), (h_max if h_max > 0 else 1.0)


def dataset_distances(features: SegmentFeatures, full_max: int | None = None) -> Distances:
    """The distances of the N segments of ``features``: full (N, N) matrices while N <= ``full_max``
    (default :data:`FULL_MAX`), an :class:`OnDemandDistances` above."""
    if len(features.f1) <= (FULL_MAX if full_max is None else full_max):
        return compute_distances(features)
    f1 = np.asarray(features.f1, dtype=float)
    b = features.booleans
    e_max, h_max = normalisers(f1, b)
    return OnDemandDistances(euclidean=DistanceMatrix(f1, b, "euclidean", e_max, h_max),
                             hamming=DistanceMatrix(f1, b, "hamming", e_max, h_max), e_max=e_max, h_max=h_max)


def clara_sample(n: int, size: int | None = None) -> np.ndarray:
    """(min(n, size),) sorted item indices evenly spaced over ``range(n)`` (segments are in time order
    within each track, so every stretch of a recording is represented in proportion); all when n <= size
    (default :data:`FULL_MAX`)."""
    size = FULL_MAX if size is None else size
    if n <= size:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, size)).astype(int))


def row_sums(D, rows: np.ndarray) -> np.ndarray:
    """(len(rows),) each of ``rows``' sum of distances to all of ``rows`` (``D[np.ix_(rows, rows)].sum(axis=1)``),
    by row blocks when ``D`` is a :class:`DistanceMatrix`."""
    rows = np.asarray(rows, dtype=np.intp)
    if not isinstance(D, DistanceMatrix):
        return np.asarray(D)[np.ix_(rows, rows)].sum(axis=1)
    return np.concatenate([D.block(rows[s], rows).sum(axis=1) for s in row_blocks(len(rows), len(rows))]
                          or [np.zeros(0)])
