"""The paper's mixed distance between segments (its Eq. 1), computed once for a whole dataset.

``d = sqrt((d_e / d_emax)^2 + (d_h / d_hmax)^2)`` with ``d_e`` the Euclidean distance between f1
vectors and ``d_h`` the fraction of differing Booleans in [f2, f3] (``cdist(metric="hamming")``).
The normalisers are the largest pairwise ``d_e`` and ``d_h`` over the dataset (the paper's "maximum
cost of k-NN with each distance alone"; the practical reading), 1 when that maximum is 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.distance import cdist

from ringseg.identify.features import SegmentFeatures


@dataclass(frozen=True)
class Distances:
    """Pairwise distances of N segments.

    Attributes:
        euclidean: (N, N) d_e on f1.
        hamming: (N, N) d_h on [f2, f3] (a fraction in [0, 1]).
        e_max: the d_e normaliser. h_max: the d_h normaliser.
    """

    euclidean: np.ndarray
    hamming: np.ndarray
    e_max: float
    h_max: float

    def mixed(self) -> np.ndarray:
        """(N, N) the paper's mixed distance on [f1, f2, f3], in [0, sqrt(2)] (computed in place: one
        (N, N) temporary beside the result)."""
        return mixed_of(self.euclidean, self.hamming, self.e_max, self.h_max)

    def boolean(self) -> np.ndarray:
        """(N, N) the distance on [f2, f3] alone (used for short actions), in [0, 1]."""
        return self.hamming / self.h_max

    def kinematic(self) -> np.ndarray:
        """(N, N) the distance on f1 alone (the Despinoy-style baseline), in [0, 1]."""
        return self.euclidean / self.e_max

    def of_kind(self, kind: str) -> np.ndarray:
        """``"mixed"``, ``"boolean"`` or ``"kinematic"``."""
        return {"mixed": self.mixed, "boolean": self.boolean, "kinematic": self.kinematic}[kind]()


def mixed_of(de: np.ndarray, dh: np.ndarray, e_max: float, h_max: float) -> np.ndarray:
    """The mixed distance ``sqrt((de / e_max)^2 + (dh / h_max)^2)`` of same-shape d_e and d_h arrays
    (one temporary beside the result)."""
    d = de / e_max
    np.square(d, out=d)
    h = dh / h_max
    np.square(h, out=h)
    d += h
    del h
    return np.sqrt(d, out=d)


def compute_distances(features: SegmentFeatures) -> Distances:
    """All pairwise distances of the segments in ``features`` (one cdist call per part)."""
    de = cdist(features.f1, features.f1, metric="euclidean")
    b = features.booleans
    dh = cdist(b, b, metric="hamming") if b.shape[1] else np.zeros_like(de)
    e_max = float(de.max()) if de.size and de.max() > 0 else 1.0
    h_max = float(dh.max()) if dh.size and dh.max() > 0 else 1.0
    return Distances(euclidean=de, hamming=dh, e_max=e_max, h_max=h_max)
