"""Per-segment features of the paper (Section II-C): f1 (polynomials), f2 (fluents), f3 (what changes).

Layout of the 16 signature columns: arm slot 1 x y z qx qy qz qw jaw, then arm slot 2 the same.

- **f1** (96 reals): per feature, the degree-5 least-squares polynomial of the segment's normalised,
  low-passed values against time in seconds from the segment's start, coefficients highest degree
  first (the authors' ``coeffs.npy`` layout), 16 x 6 flattened feature-major. Arm invariance: an
  arm that does not move over the segment gets zeros; if only slot 2 moves, it is put first.
- **f2** (12 Booleans): the 6 fluent kinds ``at_ring, at_peg, in_hand, on, closed_gripper,
  at_center`` x 2 slots, colours ignored, ``reachable`` dropped. The paper's rule ("if a fluent holds
  only for one arm, then the first entry is set to true, regardless of the specific arm") makes the
  two slots of a kind a count: [0,0], [1,0] or [1,1]. ``on(ring, peg)`` names no arm; it fills the
  slots the same way from the number of rings on pegs: none [0,0], one [1,0], two or more [1,1].
- **f3** (16 Booleans): feature j changes between the segment's start and end by more than
  ``f3_tolerance`` times its range over the whole trace (and is not idle), arm-ordered like f1.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from ringseg.core.errors import ParameterError
from ringseg.fluents import registry

#: The f2 fluent kinds in column order, read from the fluent registry (the paper's six;
#: ``reachable`` is dropped, as in the paper; a kind registered with ``in_f2`` adds its pair).
F2_KINDS: Sequence[str] = registry.F2_KINDS

N_FEATURES = 16
ARM_WIDTH = 8


@dataclass(frozen=True)
class FeatureParams:
    """Parameters of f1 and f3.

    Attributes:
        degree: polynomial degree of f1 (paper: 5, giving 6 coefficients per feature).
        f3_tolerance: a feature "changes" over a segment when |end - start| exceeds this fraction of
            its range over the trace (paper silent; 0.05).
        f3_min_position_m, f3_min_quaternion, f3_min_jaw_rad: an arm *moves* (for f1's arm
            invariance) when one of its f3 changes also reaches this in the feature's own units
            (paper silent): 10 mm, 0.04, 0.2 rad. Without it an arm that only drifts (sensor noise)
            "moves" and the arm invariance is lost. The f3 Booleans themselves keep the relative
            test (needs ``raw``, the signature in its units).
        f2_slots: ``"acting"`` (default) or ``"count"`` (the paper's sentence read literally, see the
            module doc). ``"acting"``: slot 1 is the arm that moves in the segment (the same order
            as f1; PSM order when both or neither move), slot 2 the other, so "the acting arm holds
            a ring" differs from "the other arm does". The authors' pre-cut segments do not say
            which PSM their first slot is, so they use ``"count"``.
    """

    degree: int = 5
    f3_tolerance: float = 0.05
    f2_slots: str = "acting"
    f3_min_position_m: float = 0.010
    f3_min_quaternion: float = 0.04
    f3_min_jaw_rad: float = 0.2

    def check(self) -> None:
        if not 0 <= self.degree <= 10:
            raise ParameterError("degree", f"expected 0..10, got {self.degree}")
        for name in ("f3_min_position_m", "f3_min_quaternion", "f3_min_jaw_rad"):
            if getattr(self, name) < 0:
                raise ParameterError(name, f"expected >= 0, got {getattr(self, name)}")
        if self.f2_slots not in ("count", "acting"):
            raise ParameterError("f2_slots", f"expected 'count' or 'acting', got {self.f2_slots!r}")
        if not 0.0 <= self.f3_tolerance < 1.0:
            raise ParameterError("f3_tolerance", f"expected 0 <= tol < 1, got {self.f3_tolerance}")


@dataclass(frozen=True)
class SegmentFeatures:
    """Features of N segments (rows).

    Attributes:
        f1: (N, 16 * (degree + 1)) reals.
        f2: (N, 12) Booleans.
        f3: (N, 16) Booleans.
        duration: (N,) seconds (NaN when unknown).
        acting: (N, 2) Booleans, whether arm slot 1 / slot 2 of the signature moves (not reordered).
        extent: (N,) m, the largest range of one position coordinate of either arm over the segment
            (how far the tool travels), NaN when unknown.
    """

    f1: np.ndarray
    f2: np.ndarray
    f3: np.ndarray
    duration: np.ndarray
    acting: np.ndarray
    extent: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.extent is None:
            object.__setattr__(self, "extent", np.full(len(self.f1), np.nan))

    def __len__(self) -> int:
        return len(self.f1)

    @property
    def booleans(self) -> np.ndarray:
        """(N, 28) the Boolean part [f2, f3]."""
        return np.hstack([self.f2, self.f3]).astype(bool)

    @staticmethod
    def concatenate(parts: Sequence["SegmentFeatures"]) -> "SegmentFeatures":
        """Stack the segments of several executions (in order)."""
        if not parts:
            raise ParameterError("features", "no segments to stack")
        return SegmentFeatures(*(np.concatenate([getattr(p, k) for p in parts])
                                 for k in ("f1", "f2", "f3", "duration", "acting", "extent")))


def polynomial_coefficients(t: np.ndarray, y: np.ndarray, degree: int = 5) -> np.ndarray:
    """Least-squares polynomials of ``y`` (m, k) against ``t - t[0]`` (s): (k, degree + 1), highest first.

    Solved on time scaled to [0, 1] (normal equations of a 6-column Vandermonde matrix, well
    conditioned there), then rescaled to seconds. With fewer than ``degree + 1`` samples the degree
    is lowered and the missing leading coefficients are 0.
    """
    t = np.asarray(t, dtype=float) - float(t[0])
    y = np.asarray(y, dtype=float)
    if len(t) == 0:
        raise ParameterError("segment", "a segment with no samples")
    deg = min(degree, len(t) - 1)
    out = np.zeros((y.shape[1], degree + 1))
    span = float(t[-1]) if len(t) > 1 else 1.0
    if deg == 0 or span <= 0:
        out[:, degree] = y[0]
        return out
    tau = t / span
    V = tau[:, None] ** np.arange(deg + 1)[None, :]  # (m, deg+1), lowest first
    coef = np.linalg.solve(V.T @ V, V.T @ y)        # (deg+1, k)
    coef /= (span ** np.arange(deg + 1))[:, None]     # back to seconds
    out[:, degree - deg:] = coef[::-1].T
    return out


def batch_polynomials(time: np.ndarray, y: np.ndarray, i0: np.ndarray, i1: np.ndarray,
                      degree: int = 5) -> np.ndarray:
    """:func:`polynomial_coefficients` of many segments ``[i0[k], i1[k])`` of one trace: (K, k, d+1).

    The normal equations of all segments are summed in one pass (``np.add.reduceat`` over the
    samples of each segment) and solved in one batched call. Segments with fewer than ``degree + 1``
    samples (or overlapping ones) fall back to :func:`polynomial_coefficients`.
    """
    time = np.asarray(time, dtype=float)
    y = np.asarray(y, dtype=float)
    i0, i1 = np.asarray(i0, dtype=int), np.asarray(i1, dtype=int)
    K, d1 = len(i0), degree + 1
    out = np.zeros((K, y.shape[1], d1))
    if K == 0:
        return out
    # samples of segment k: [i0[k], i1[k]); a changepoint sample shared by two segments is counted
    # in both by taking each segment's rows separately when they overlap
    lengths = i1 - i0
    idx = np.concatenate([np.arange(a, b) for a, b in zip(i0, i1)])
    seg = np.repeat(np.arange(K), lengths)
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    span = time[i1 - 1] - time[i0]
    ok = (lengths >= d1) & (span > 0)
    scale = np.where(ok, span, 1.0)
    tau = (time[idx] - time[i0][seg]) / scale[seg]
    P = np.empty((len(tau), 2 * degree + 1))                               # tau^0 .. tau^(2d)
    P[:, 0] = 1.0
    for j in range(1, 2 * degree + 1):
        np.multiply(P[:, j - 1], tau, out=P[:, j])
    S = np.add.reduceat(P, starts, axis=0)                                 # (K, 2d+1)
    G = S[:, np.arange(d1)[:, None] + np.arange(d1)[None, :]]              # (K, d+1, d+1)
    Y = y[idx]
    R = np.stack([P[a:a + n, :d1].T @ Y[a:a + n] for a, n in zip(starts, lengths)])  # (K, d+1, k)
    good = np.flatnonzero(ok)
    if len(good):
        c = np.linalg.solve(G[good], R[good])                              # lowest degree first
        c /= scale[good][:, None, None] ** np.arange(d1)[None, :, None]
        out[good] = c[:, ::-1, :].transpose(0, 2, 1)
    for k in np.flatnonzero(~ok):
        out[k] = polynomial_coefficients(time[i0[k]:i1[k]], y[i0[k]:i1[k]], degree)
    return out


def arm_order(moving: np.ndarray, lead: int | None = None) -> tuple[int, int]:
    """Slot order for arm invariance: slot 2 first when only slot 2 moves, else (0, 1); with
    ``lead`` (a per-arm track's slot) that slot first whatever moves."""
    if lead is not None:
        return (0, 1) if lead == 0 else (1, 0)
    return (1, 0) if (not moving[0] and moving[1]) else (0, 1)


def arrange_f1(coef: np.ndarray, moving: np.ndarray, lead: int | None = None) -> np.ndarray:
    """(16, d+1) coefficients -> f1: idle arms zeroed, the moving arm (or ``lead``) first; flattened."""
    coef = np.array(coef, dtype=float, copy=True).reshape(2, ARM_WIDTH, -1)
    for a in (0, 1):
        if not moving[a]:
            coef[a] = 0.0
    return coef[list(arm_order(moving, lead))].reshape(-1)


def arrange_f3(changed: np.ndarray, moving: np.ndarray, lead: int | None = None) -> np.ndarray:
    """(16,) f3 in the same arm order as f1."""
    c = np.asarray(changed, dtype=bool).reshape(2, ARM_WIDTH)
    return c[list(arm_order(moving, lead))].reshape(-1)


def f2_from_atoms(atoms: Iterable[tuple] | None, slots: Sequence[str] | None = None) -> np.ndarray:
    """(2 x len(F2_KINDS),) f2 of a fluent set (see the module doc); None (no frame) gives all False.

    Per f2 kind, the distinct values of its subject (``FluentKind.subject``: the arm, or for ``on``
    the ring) over its atoms fill the kind's two slots as a count. ``slots``: the two arm names in
    slot order for the ``"acting"`` reading (a kind whose subject is an arm then marks each arm's
    own slot); None: the paper's count.
    """
    f2 = registry.f2_kinds()
    out = np.zeros((len(f2), 2), dtype=bool)
    if atoms is None:
        return out.reshape(-1)
    subjects: dict[str, set[str]] = {k.name: set() for k in f2}
    for atom in atoms:
        name, subject = registry.atom_subject(atom)
        if name in subjects:
            subjects[name].add(subject)
    for i, kind in enumerate(f2):
        held = subjects[kind.name]
        if slots is not None and kind.counts_arms:
            out[i] = [slots[0] in held, slots[1] in held]
        else:
            out[i, :min(len(held), 2)] = True
    return out.reshape(-1)


def segment_features(time: np.ndarray, filtered: np.ndarray, bounds: Sequence[tuple[float, float]],
                     fluents: Sequence[Iterable[tuple] | None], active: np.ndarray | None = None,
                     params: FeatureParams | None = None, raw: np.ndarray | None = None,
                     arms: tuple[str, str] = ("PSM1", "PSM2"), lead: int | None = None,
                     trace_range: np.ndarray | None = None, raw_scale: np.ndarray | None = None) -> SegmentFeatures:
    """Features of the segments ``bounds`` (seconds) of one trace.

    Args:
        time: (n,) seconds.
        filtered: (n, 16) normalised low-passed signature (``Segmentation.filtered``).
        bounds: [(start, end)] of each segment.
        fluents: one fluent set (or None) per segment, holding at its start.
        active: (16,) non-idle features, or None for all.
        raw: (n, 16) the signature in its own units (m), for ``extent``; None leaves it NaN.
        arms: the arm names of the signature's two slots (for ``f2_slots="acting"``).
        lead: the slot put first in f1, f2 and f3 of every segment (a per-arm track's arm, see
            :mod:`ringseg.identify.tracks`); None: the moving arm (arm invariance).
        trace_range: (16,) the range of ``filtered`` f3's tolerance is relative to; None: over ``filtered``.
        raw_scale: (16,) the max |value| ``filtered`` was divided by (the arm-moves floor reads it);
            None: from ``raw``. Both given when ``time`` is a window of a longer stream.
    """
    params = params or FeatureParams()
    params.check()
    if len(fluents) != len(bounds):
        raise ParameterError("fluents", f"expected one fluent set per segment ({len(bounds)}), got {len(fluents)}")
    time = np.asarray(time, dtype=float)
    n = len(time)
    b = np.asarray(bounds, dtype=float).reshape(-1, 2)
    i0 = np.minimum(np.searchsorted(time, b[:, 0], side="left"), n - 1)
    i1 = np.maximum(np.searchsorted(time, b[:, 1], side="right"), i0 + 1)
    if trace_range is None:
        trace_range = filtered.max(axis=0) - filtered.min(axis=0)
    start, end = filtered[i0], filtered[i1 - 1]
    changed = np.abs(end - start) > params.f3_tolerance * trace_range
    if active is not None:
        changed &= np.asarray(active, dtype=bool)[None, :]
    significant = changed
    if raw is not None:  # an arm moves when a change also reaches the floor in the feature's own units
        if raw_scale is None:
            r = np.where(np.isfinite(raw), np.asarray(raw, dtype=float), 0.0)
            scale = np.abs(r).max(axis=0)
            scale[scale == 0] = 1.0
        else:
            scale = np.asarray(raw_scale, dtype=float)
        floor = np.resize([params.f3_min_position_m] * 3 + [params.f3_min_quaternion] * 4 + [params.f3_min_jaw_rad],
                          N_FEATURES)
        significant = changed & (np.abs(end - start) * scale > floor)
    moving = significant.reshape(-1, 2, ARM_WIDTH).any(axis=2)
    coefs = batch_polynomials(time, filtered, i0, i1, params.degree)
    f1 = np.empty((len(b), N_FEATURES * (params.degree + 1)))
    f3 = np.empty((len(b), N_FEATURES), dtype=bool)
    for k in range(len(b)):
        f1[k] = arrange_f1(coefs[k], moving[k], lead)
        f3[k] = arrange_f3(changed[k], moving[k], lead)
    if params.f2_slots == "acting":
        order = [arms[::-1] if arm_order(m, lead) == (1, 0) else arms for m in moving]
        f2 = np.array([f2_from_atoms(fl, o) for fl, o in zip(fluents, order)])
    else:
        f2 = np.array([f2_from_atoms(fl) for fl in fluents])
    f2 = f2.reshape(len(b), 2 * len(F2_KINDS))
    extent = np.full(len(b), np.nan)
    if raw is not None and len(b):
        pos = np.asarray(raw, dtype=float)[:, [0, 1, 2, 8, 9, 10]]
        ok = np.isfinite(pos).all(axis=0)
        if ok.any():
            pos = pos[:, ok]
            ext = [np.ptp(pos[i0[k]:i1[k]], axis=0).max() for k in range(len(b))]
            extent = np.asarray(ext, dtype=float)
    return SegmentFeatures(f1, f2, f3, b[:, 1] - b[:, 0], moving, extent)
