"""The online segmenter: Algorithm 1 over a stream, with a bounded delay and bounded memory.

Samples of both arms (the 16-feature signature rows, in their own units) are pushed as they come;
a segment is returned once its end changepoint is decided. Each offline step and its online rule:

- **sign and normalisation**: quaternion signs continuous from sample to sample, the stream's sign
  set by its first sample's agreement with the reference's mean quaternion; each feature divided by
  the *reference's* max |value| (:class:`ReferenceScales`), not the stream's own (unknown until it
  ends);
- **low-pass**: :class:`ringseg.online.filters.FixedLagLowpass`, every ``hop_s`` one backward pass
  over the last ``search_s + lag_s``; samples older than ``lag_s`` are settled (kept for the
  features); the offline Savitzky-Golay second derivative of that window;
- **idle features**: a feature is active once the range seen so far reaches its idle threshold;
- **peaks**: the offline :func:`ringseg.identify.peaks.candidate_peaks` over the last ``search_s``
  of d2, every ``hop_s``, heights and strengths relative to the reference's max |d2| per feature,
  the speed gate relative to the reference's top speed; a candidate is taken once it lies
  ``lookahead_s`` behind the newest d2 sample (the peak placement's look-ahead: a motion's end is
  placed after its |d2| peak, where |d2| has fallen to 10 % of its prominence);
- **spacing**: the offline optimal rule (:func:`ringseg.identify.spacing.heaviest_spaced`) over the
  candidates taken and not decided yet, decided once no candidate arrived for ``horizon_s`` after
  the last one (with ``horizon_s`` = ``min_spacing_s`` it is exact: clusters of candidates farther
  apart than the spacing are independent), or once they span ``max_cluster_s``; a later candidate
  within ``min_spacing_s`` of a decided changepoint is dropped;
- **fluent filter**: as offline, on the changepoints decided so far (the source is asked at a
  changepoint when it is decided, and at the stream's start);
- **tracks**: one timeline, or one per arm (``tracks``); ``"auto"`` runs both and emits, at each
  decision, the per-arm tracks' segments when both tools have moved together for more than
  ``track_fraction`` of the time either moved *so far*, else the joint timeline's.

Decision delay after a changepoint c (s): ``lag_s + savgol_window // 2 / rate + lookahead_s +
horizon_s`` (+ up to ``hop_s``): 0.4 + 0.1 + 0.3 + 0.3 = 1.1 s (+ 0.25) by default. The cost of the
short horizon: the offline optimal spacing needs ``horizon_s`` = ``min_spacing_s`` (1 s) to be exact,
which makes the delay 1.8 s; the README's Online section measures both. Memory: ``memory_s`` of
samples (a segment longer than that is described by its last ``memory_s``), the search window, a
handful of pending candidates, and O(1) counters.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ringseg.core.errors import ParameterError
from ringseg.core.model import arm_columns
from ringseg.core.rotations import continuous_quaternions
from ringseg.fluents.registry import match_atom
from ringseg.identify.features import FeatureParams, segment_features
from ringseg.identify.peaks import feature_peaks, gate_by_speed, union_peaks
from ringseg.identify.segmentation import SegmentationParams
from ringseg.identify.signal import QUAT_BLOCKS, second_derivative
from ringseg.identify.spacing import heaviest_spaced
from ringseg.identify.tracks import arm_atoms
from ringseg.online.filters import FixedLagLowpass, Window
from ringseg.online.records import ClosedSegment, ReferenceScales, StreamError

FluentSource = Callable[[float], "frozenset | None"]


@dataclass
class _Track:
    """One timeline's decision state (candidates pending, the last changepoint, fluents)."""

    slot: int | None
    name: str | None
    columns: np.ndarray                     # (16,) Booleans: the features this track reads
    pending_t: list = field(default_factory=list)
    pending_w: list = field(default_factory=list)
    last_cp: float = -np.inf                # the last decided (spaced) changepoint
    seg_start: float = 0.0                  # the open segment's start
    seg_fluents: frozenset | None = None    # its f2 atoms
    previous: frozenset | None = None       # the fluent filter's previous set
    decided_to: float = -np.inf            # candidates up to here are decided
    taken: dict = field(default_factory=dict)  # candidate times taken lately (ordered)


class OnlineSegmenter:
    """Algorithm 1 online (see the module doc for each rule and the lag).

    Args:
        scales: the reference's :class:`ReferenceScales`.
        params: Algorithm 1's parameters (the offline ones).
        feature_params: f1/f2/f3's.
        fluents_at: the fluent source (``t -> frozenset | None``), None: kinematics only.
        arms: the arm names of the two signature slots.
        lag_s, lookahead_s, horizon_s, hop_s, search_s, memory_s, max_cluster_s: s, see the module doc.
        max_gap_s: a gap between samples longer than this stops the stream (a :class:`StreamError`).

    Stream state (trailing underscore): ``t0_``, ``t_last_`` (s), ``active_`` (16,), the tracks'
    pending candidates, the buffers.
    """

    def __init__(self, scales: ReferenceScales, params: SegmentationParams | None = None,
                 feature_params: FeatureParams | None = None, fluents_at: FluentSource | None = None,
                 arms: tuple[str, str] = ("PSM1", "PSM2"), lag_s: float = 0.4, lookahead_s: float = 0.3,
                 horizon_s: float = 0.3, hop_s: float = 0.25, search_s: float = 3.0, memory_s: float = 60.0,
                 max_cluster_s: float = 5.0, max_gap_s: float = 0.5):
        self.scales = scales
        self.params = params or SegmentationParams()
        self.params.check()
        self.feature_params = feature_params or FeatureParams()
        self.fluents_at = fluents_at
        self.arms = arms
        self.lag_s, self.lookahead_s, self.horizon_s, self.hop_s = lag_s, lookahead_s, horizon_s, hop_s
        self.search_s, self.memory_s, self.max_cluster_s, self.max_gap_s = search_s, memory_s, max_cluster_s, max_gap_s
        for name in ("lookahead_s", "horizon_s", "hop_s"):
            if not getattr(self, name) >= 0:
                raise ParameterError(name, f"expected >= 0 s, got {getattr(self, name)}")
        if not search_s > lookahead_s + 1.0 or not memory_s >= search_s:
            raise ParameterError("search_s", f"expected lookahead_s + 1 < search_s ({search_s}) <= memory_s ({memory_s})")
        rate = scales.rate_hz
        self.dt = 1.0 / rate
        cap = int(round(memory_s * rate))
        self._search = int(round(search_s * rate))
        self._lag = max(int(round(lag_s * rate)), 1)
        self._lp = FixedLagLowpass(self.params.cutoff_hz, self.params.filter_order, rate,
                                   capacity=self._search + self._lag)
        self._raw = Window(cap, 17)       # time, 16 values in own units
        self._filt = Window(cap, 16)      # normalised, low-passed, settled (lag_s behind)
        self._hop = max(int(round(hop_s * rate)), 1)
        self._min_ranges = self.params.min_ranges(16)
        self.tracks_: list[_Track] = []
        self.mode_ = "joint"
        self.t0_: float | None = None
        self.t_last_: float | None = None
        self._q_prev: list[np.ndarray | None] = [None, None]
        self._q_sign = [1.0, 1.0]
        self._lo = np.full(16, np.inf)
        self._hi = np.full(16, -np.inf)
        self.active_ = np.zeros(16, dtype=bool)
        self._frontier = -np.inf
        self._last_process = 0
        self._speed_idx = 0
        self._either = 0
        self._both = 0
        self.closed_ = False
        self.quiet_s = 2.0  # how far before the frontier a peak of a new candidate may lie (s)
        self.late_s = 0.5   # how late a candidate's peak may be confirmed after the frontier passed it (s)
        self.apart_ = False

    # -- configuration ------------------------------------------------------------------------

    def set_tracks(self, tracks: str, track_speed_mps: float = 0.01, track_fraction: float = 0.2) -> None:
        """``"joint"``, ``"apart"`` or ``"auto"`` (both, emitted by the running track test)."""
        if tracks not in ("joint", "apart", "auto"):
            raise ParameterError("tracks", f"expected joint, apart or auto, got {tracks!r}")
        self.mode_ = tracks
        self.track_speed_mps, self.track_fraction = track_speed_mps, track_fraction
        self.tracks_ = []
        everything = np.ones(16, dtype=bool)
        if tracks in ("joint", "auto"):
            self.tracks_.append(_Track(None, None, everything))
        if tracks in ("apart", "auto"):
            for slot in (0, 1):
                cols = np.zeros(16, dtype=bool)
                cols[arm_columns(slot)] = True
                self.tracks_.append(_Track(slot, self.arms[slot], cols))

    # -- the stream ---------------------------------------------------------------------------

    def push(self, time: np.ndarray, values: np.ndarray) -> list[ClosedSegment]:
        """Take new samples: ``time`` (m,) s, increasing and after the last one; ``values`` (m, 16)
        in their own units (NaN columns count as 0). Returns the segments decided by them."""
        if self.closed_:
            raise ParameterError("push", "the stream is closed")
        if not self.tracks_:
            self.set_tracks("joint")
        time = np.asarray(time, dtype=float).reshape(-1)
        values = np.asarray(values, dtype=float).reshape(len(time), -1)
        if not len(time):
            return []
        if values.shape[1] != 16:
            raise ParameterError("values", f"expected (m, 16) signature rows, got {values.shape}")
        self._check_time(time)
        values = np.where(np.isfinite(values), values, 0.0)
        values = self._signs(values)
        out: list[ClosedSegment] = []
        if self.t0_ is None:
            self.t0_ = float(time[0])
            for tr in self.tracks_:
                tr.seg_start = self.t0_
                tr.seg_fluents = self._segment_atoms(tr, self._read_fluents(self.t0_))
        self.t_last_ = float(time[-1])
        self._raw.append(np.column_stack([time, values]))
        self._lp.push(values / self.scales.scale)
        if self._lp.end_ - self._last_process >= self._hop:
            out.extend(self._process(final=False))
        return out

    def close(self) -> list[ClosedSegment]:
        """The stream has ended: settle what is held, decide the rest and close every open segment."""
        if self.closed_ or self.t0_ is None:
            self.closed_ = True
            return []
        out = self._process(final=True)
        t_end = float(self._raw.view()[-1, 0])
        for tr in self.tracks_:
            if t_end > tr.seg_start:
                out.extend(self._emit(tr, tr.seg_start, t_end, tr.seg_fluents))
        self.closed_ = True
        return out

    # -- steps --------------------------------------------------------------------------------

    def _check_time(self, time: np.ndarray) -> None:
        steps = np.diff(time)
        if self.t_last_ is not None:
            steps = np.r_[time[0] - self.t_last_, steps]
        bad = np.flatnonzero(~(steps > 0))
        if len(bad):
            i = int(bad[0]) + (0 if self.t_last_ is not None else 1)
            raise StreamError("stream", f"time goes backwards or repeats at {time[i]:.3f} s")
        gap = np.flatnonzero(steps > self.max_gap_s)
        if len(gap):
            i = int(gap[0]) + (0 if self.t_last_ is not None else 1)
            raise StreamError("stream", f"a gap of {steps[gap[0]]:.2f} s before {time[i]:.3f} s "
                              f"(more than {self.max_gap_s} s: the filters cannot bridge it)")

    def _signs(self, values: np.ndarray) -> np.ndarray:
        values = values.copy()
        for a, block in enumerate(QUAT_BLOCKS):
            q = values[:, block]
            if self._q_prev[a] is None:
                self._q_sign[a] = -1.0 if float(q[0] @ self.scales.quat_mean[a]) < 0 else 1.0
                q = continuous_quaternions(q)
            else:
                q = continuous_quaternions(np.vstack([self._q_prev[a], q]))[1:]
            q = q * self._q_sign[a]
            self._q_prev[a] = q[-1] * self._q_sign[a]
            values[:, block] = q
        return values

    def _settle(self, rows: np.ndarray) -> None:
        if not len(rows):
            return
        self._filt.append(rows)
        self._lo = np.minimum(self._lo, rows.min(axis=0))
        self._hi = np.maximum(self._hi, rows.max(axis=0))
        self.active_ = (self._hi - self._lo) * self.scales.scale >= self._min_ranges

    def _process(self, final: bool) -> list[ClosedSegment]:
        end = self._lp.end_
        self._last_process = end
        filt = self._lp.smoothed(self._search + self._lag)   # one backward pass: no seams
        start = end - len(filt)
        settled_to = end if final else end - self._lag
        if settled_to > self._filt.end_:
            self._settle(filt[self._filt.end_ - start:settled_to - start])
        if len(filt) <= max(3 * (2 * len(self._lp.sos) + 1), self.params.savgol_window) + self._lag * (not final):
            return []
        time = self._raw.view()[start - self._raw.start_:end - self._raw.start_, 0]
        d2 = second_derivative(time, filt, self.params)
        speeds = None
        if self.params.speed_gate or self.mode_ == "auto":
            speeds = np.stack([np.linalg.norm(np.gradient(filt[:, arm_columns(s)][:, :3] * self.scales.scale[arm_columns(s)][:3],
                                                          time, axis=0), axis=1) for s in (0, 1)], axis=1)
            new = max(self._speed_idx, start) - start
            moving = speeds[new:] > self.track_speed_mps if self.mode_ == "auto" else None
            if moving is not None:
                self._either += int((moving[:, 0] | moving[:, 1]).sum())
                self._both += int((moving[:, 0] & moving[:, 1]).sum())
            self._speed_idx = end
        half = self.params.savgol_window // 2
        frontier = float(time[-1]) if final else float(time[-1 - self._lag - half]) - self.lookahead_s
        # features whose |d2| reaches its peak height near the frontier: the others have no new peak
        recent = time >= min(self._frontier, frontier) - self.quiet_s
        height = self.params.alpha * self.scales.peak_max
        loud = (np.abs(d2[recent]) > height).any(axis=0) if recent.any() else np.zeros(16, dtype=bool)
        velocity = None
        if self.params.placement == "motion":  # read only at the peaks of the features searched
            velocity = np.zeros_like(filt)
            if loud.any():
                velocity[:, loud] = np.gradient(filt[:, loud], time, axis=0)
        out: list[ClosedSegment] = []
        for tr in self.tracks_:
            active = self.active_ & tr.columns
            sp = speeds
            if sp is not None and tr.slot is not None:
                sp = np.where(np.arange(2) == tr.slot, sp, 0.0)
            if (active & loud).any():
                found = gate_by_speed(feature_peaks(d2, self.params, active, velocity, self.scales.peak_max, loud),
                                      sp if self.params.speed_gate else None, self.params.speed_gate,
                                      self.scales.top_speed)
                idx, strength = union_peaks(found)
            else:
                idx, strength = np.zeros(0, dtype=int), np.zeros(0)
            ct = time[idx] if len(idx) else np.zeros(0)
            # taken once behind the frontier; one whose peak was confirmed late (up to late_s after
            # the frontier passed it) still joins, unless its time was decided already
            take = (ct > self._frontier - self.late_s) & (ct <= frontier) & (ct > tr.decided_to)
            for c, w in zip(ct[take], strength[take]):
                c = float(c)
                if c in tr.taken:
                    continue
                tr.taken[c] = None
                tr.pending_t.append(c)
                tr.pending_w.append(float(w))
            while tr.taken and next(iter(tr.taken)) < frontier - self.late_s - 1.0:  # bounded
                del tr.taken[next(iter(tr.taken))]
            out.extend(self._decide(tr, frontier, final))
        self._frontier = frontier
        return out

    def _decide(self, tr: _Track, frontier: float, final: bool) -> list[ClosedSegment]:
        if not tr.pending_t:
            return []
        span = tr.pending_t[-1] - tr.pending_t[0]
        if not (final or frontier >= tr.pending_t[-1] + self.horizon_s or span >= self.max_cluster_s):
            return []
        gap = self.params.min_spacing_s
        order = np.argsort(tr.pending_t, kind="stable")
        t = np.asarray(tr.pending_t)[order]
        w = np.asarray(tr.pending_w)[order]
        tr.decided_to = float(t[-1])
        tr.pending_t, tr.pending_w = [], []
        ok = (t - self.t0_ >= gap) & (t - tr.last_cp >= gap) & (w > 0)
        if final:
            ok &= float(self._raw.view()[-1, 0]) - t >= gap
        out: list[ClosedSegment] = []
        for c in heaviest_spaced(t[ok], w[ok], gap):
            tr.last_cp = float(c)
            atoms = self._read_fluents(float(c))
            f = self._filter_atoms(tr, atoms)
            if f is not None and tr.previous is not None and f == tr.previous:
                continue
            tr.previous = f
            out.extend(self._emit(tr, tr.seg_start, float(c), tr.seg_fluents))
            tr.seg_start = float(c)
            tr.seg_fluents = self._segment_atoms(tr, atoms)
        return out

    def _read_fluents(self, t: float) -> frozenset | None:
        if self.fluents_at is None:
            return None
        atoms = self.fluents_at(t)
        return None if atoms is None else frozenset(atoms)

    @staticmethod
    def _filter_atoms(tr: _Track, atoms: frozenset | None) -> frozenset | None:
        """The atoms the fluent filter compares: all (one timeline) or the track's arm's."""
        if atoms is None or tr.name is None:
            return atoms
        return arm_atoms(atoms, tr.name)

    @staticmethod
    def _segment_atoms(tr: _Track, atoms: frozenset | None) -> frozenset | None:
        """A segment's f2 atoms: all, or the track's arm's and those naming no arm (as offline)."""
        if atoms is None or tr.name is None:
            return atoms
        return arm_atoms(atoms, tr.name) | {a for a in atoms if not match_atom(a).arms}

    def _emit(self, tr: _Track, a: float, b: float, atoms: frozenset | None) -> list[ClosedSegment]:
        if self.mode_ == "auto":  # the running track test, with hysteresis (early fractions are noisy)
            together = self._both / self._either if self._either else 0.0
            if not self.apart_ and together > 2 * self.track_fraction:
                self.apart_ = True
            elif self.apart_ and together <= self.track_fraction:
                self.apart_ = False
            if (tr.slot is None) == self.apart_:
                return []
        raw = self._raw.view()
        filt = self._filt.view()
        lo = max(self._raw.start_, self._filt.start_)
        hi = min(self._raw.end_, self._filt.end_)
        time = raw[lo - self._raw.start_:hi - self._raw.start_, 0]
        i0 = int(np.searchsorted(time, a, side="left"))
        i1 = int(np.searchsorted(time, b, side="right"))
        i0 = min(i0, max(i1 - 1, 0))
        seg_t = time[i0:i1]
        seg_f = filt[lo - self._filt.start_ + i0:lo - self._filt.start_ + i1].copy()
        seg_r = raw[lo - self._raw.start_ + i0:lo - self._raw.start_ + i1, 1:].copy()
        active = self.active_ & tr.columns
        if tr.slot is not None:  # the other arm held still, as the offline per-arm signature
            other = arm_columns(1 - tr.slot)
            seg_f[:, other] = seg_f[0, other]
            seg_r[:, other] = seg_r[0, other]
        feats = segment_features(seg_t, seg_f, [(a, b)], [atoms], active, self.feature_params, raw=seg_r,
                                 arms=self.arms, lead=tr.slot, trace_range=self.scales.trace_range,
                                 raw_scale=self.scales.scale)
        arms = (tr.name,) if tr.name else tuple(n for n, m in zip(self.arms, feats.acting[0]) if m)
        return [ClosedSegment(a, b, tr.name, atoms, feats, float(self.t_last_), arms)]

    def nbytes(self) -> int:
        """Bytes held by the sample buffers (bounded by ``memory_s``)."""
        return self._raw.nbytes() + self._filt.nbytes() + self._lp.capacity * 2 * 16 * 8
