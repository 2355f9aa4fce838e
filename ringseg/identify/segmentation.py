"""Action segmentation (the paper's Algorithm 1): changepoints from kinematics, filtered by fluents.

Steps, each with its parameter in :class:`SegmentationParams`:

1. preprocessing (:mod:`ringseg.identify.signal`): quaternion signs made continuous and the trace's
   overall sign fixed; each of the 16 features divided by its maximum absolute value; zero-phase
   Butterworth low-pass; second derivative by a Savitzky-Golay filter over ``savgol_window`` samples;
2. candidates (:mod:`ringseg.identify.peaks`): per feature, peaks of |second derivative| above
   ``alpha`` of its max, placed where their motion starts or stops (``placement="motion"``), those
   inside a fast tool motion dropped (``speed_gate``); the union over the features;
3. the spacing rule (:mod:`ringseg.identify.spacing`): no two changepoints closer than
   ``min_spacing_s``;
4. the fluent filter (:func:`filter_by_fluents`): a changepoint whose fluent set equals the previous
   one's is dropped.

A fluent source is a plain callable ``fluents_at(t) -> frozenset | None`` (None: no frame there; the
changepoint is then kept, since nothing says it repeats). It is called only at candidates that
survive the spacing rule, so frames are rendered/perceived only where a candidate needs them. A
source with a ``prefetch(times)`` method is told those times first (so that a replay can render
them all in one pass).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np

from ringseg.core.errors import ParameterError
from ringseg.core.model import Signature
from ringseg.identify.adaptive import jaw_scales, signature_jaw_events
from ringseg.identify.merge import merge_similar
from ringseg.identify.peaks import (
    PLACEMENTS,
    feature_peaks,
    gate_by_speed,
    placed_peaks,
    placement_velocity,
    union_peaks,
)
from ringseg.identify.peer import ruptures_changepoints
from ringseg.identify.signal import (
    LONG_SAMPLES,
    active_features,
    column_scales,
    equal_steps,
    gradient_at,
    normalised,
    preprocess,
    second_derivative,
    tool_speeds,
)
from ringseg.identify.spacing import SPACINGS, space_candidates

FluentSource = Callable[[float], "frozenset[tuple] | None"]

#: Merging of adjacent segments the kinematics do not tell apart (:mod:`ringseg.identify.merge`):
#: ``"off"`` (default); ``"similar"``: any changepoint may go; ``"fluents"``: only those where the
#: fluents stay the same (a change of fluents is kept).
MERGES: tuple[str, ...] = ("off", "similar", "fluents")

#: Where the changepoints come from: ``"algorithm1"`` (the paper's |d2| peaks and the spacing rule) or
#: ``"ruptures"``, the peer (:mod:`ringseg.identify.peer`); the fluent filter follows both.
SEGMENTERS: tuple[str, ...] = ("algorithm1", "ruptures")

#: Where the changepoints' candidates come from: ``"none"``, Algorithm 1's |d2| peaks (the paper's), or
#: ``"jaw-only"``, the recording's lasting jaw closings and openings alone (:mod:`ringseg.identify.adaptive`).
ANCHORS: tuple[str, ...] = ("none", "jaw-only")

#: Which timelines a trace is segmented on (see SegmentationParams and :mod:`ringseg.identify.tracks`).
TRACKS: tuple[str, ...] = ("auto", "joint", "apart")


@dataclass(frozen=True)
class SegmentationParams:
    """Every parameter of Algorithm 1 (defaults: the paper's values where it gives them).

    Attributes:
        alpha: peak height as a fraction of each feature's max |second derivative| (paper: 0.20).
        cutoff_hz: low-pass cut-off (paper: 1.5 Hz).
        filter_order: Butterworth order (paper silent; 2, run forward and backward: 4 overall).
        savgol_window: Savitzky-Golay window in samples (paper: 21).
        savgol_polyorder: its polynomial order (paper silent; 2 is the lowest giving a 2nd derivative,
            and for a symmetric window order 3 gives the same 2nd-derivative kernel).
        min_spacing_s: minimum spacing between consecutive changepoints, and between a changepoint
            and either end of the trace (paper: 1 s; silent on the ends: the segment there would be
            shorter than the shortest action).
        spacing: ``"optimal"`` (default) or ``"strongest"`` (the paper preset's), see
            :mod:`ringseg.identify.spacing`.
        placement: ``"motion"`` (default) or ``"peak"`` (the paper's figure, a changepoint at the
            sample of the peak's maximum), see :func:`ringseg.identify.peaks.feature_peaks`. A
            smooth move has two |d2| peaks, speeding up about 21 % and slowing down about 79 % into
            it: ``"peak"`` puts a changepoint inside every move longer than the spacing, ``"motion"``
            puts both near the move's ends.
        onset_height: for ``placement="motion"``, the crossing height as a fraction of the peak's
            prominence (0 < h < 1; 0.9, nearly the peak's base).
        min_range_position_m, min_range_quaternion, min_range_jaw_rad: a feature whose low-passed
            range over the trace is below this is idle (sensor noise only) and gives no peaks
            (paper: none). Dividing a near-constant feature by its max |value| would otherwise blow
            its noise up to full scale, and alpha * its own max would pick that noise.
        tracks: ``"auto"`` (default), ``"joint"`` or ``"apart"`` (see :mod:`ringseg.identify.tracks`):
            ``"joint"`` is the paper's one timeline over the 16 features; ``"apart"`` segments each
            arm on its own 8 features, its changepoints filtered by its own fluents; ``"auto"``
            segments apart the traces where both tools move at once (paper: one timeline, silent on
            its simultaneous execution).
        track_speed_mps: for ``"auto"``, a tool moves when its low-passed speed exceeds this (m/s).
        track_fraction: for ``"auto"``, a trace is segmented per arm when both tools move during
            more than this fraction of the time either moves.
        speed_gate: a position or orientation peak is a candidate only where its arm's tool moves
            slower than this fraction of the arm's top speed (the 99th percentile of its low-passed
            3-D speed over the trace); jaw peaks are always candidates; 0 turns the gate off (the
            paper: no gate). A move with a via point has a sub-movement starting inside it (the
            approach descent begins while the transport still runs), and ``"motion"`` placement
            puts that peak where the sub-movement starts, in the middle of the arm's motion; an
            action starts or ends where the tool is slow. Needs ``placement="motion"`` (a peak
            placed at its maximum lies inside the motion): 0 otherwise.
        merge: after the fluent filter, merge adjacent segments whose mean signatures are closer
            than the recording's median within-segment spread (:data:`MERGES`,
            :mod:`ringseg.identify.merge`); ``"off"`` by default.
        anchors: :data:`ANCHORS`; ``"jaw-only"``: where the jaws give an event
            (:func:`ringseg.identify.adaptive.signature_jaw_events`), the events are the only candidates (the
            kinematic fluents change only there), less the blips: a jaw state left again within
            ``min_spacing_s`` (the shortest action) drops both its events; a trace without an event
            keeps Algorithm 1's candidates. ``IdentifyParams.for_inputs`` sets it where no camera
            gives fluents.
        dropped_events: with ``anchors="jaw-only"``, the kinds of jaw event that cut nothing,
            ``"<arm> closes"`` or ``"<arm> opens"`` (:func:`ringseg.identify.adaptive.event_kind`):
            learned from the reference execution by :func:`ringseg.identify.confirmed_events.confirm_events`
            (a kind the reference's boundaries never confirm); () cuts at every event.
        segmenter: :data:`SEGMENTERS`; ``"ruptures"`` replaces the candidates and the spacing rule by
            BIC-penalised PELT (:mod:`ringseg.identify.peer`), for comparison.
    """

    alpha: float = 0.20
    cutoff_hz: float = 1.5
    filter_order: int = 2
    savgol_window: int = 21
    savgol_polyorder: int = 2
    min_spacing_s: float = 1.0
    spacing: str = "optimal"
    placement: str = "motion"
    onset_height: float = 0.9
    min_range_position_m: float = 0.002
    min_range_quaternion: float = 0.01
    min_range_jaw_rad: float = 0.02
    tracks: str = "auto"
    track_speed_mps: float = 0.01
    track_fraction: float = 0.2
    speed_gate: float = 0.4
    merge: str = "off"
    segmenter: str = "algorithm1"
    anchors: str = "none"
    dropped_events: tuple[str, ...] = ()

    def check(self) -> None:
        """Raise :class:`ParameterError` for a value outside its valid range (before any work)."""
        if not 0.0 < self.alpha < 1.0:
            raise ParameterError("alpha", f"expected 0 < alpha < 1, got {self.alpha}")
        if not self.cutoff_hz > 0:
            raise ParameterError("cutoff_hz", f"expected a positive frequency, got {self.cutoff_hz}")
        if self.filter_order < 1:
            raise ParameterError("filter_order", f"expected >= 1, got {self.filter_order}")
        if self.savgol_window < 5 or self.savgol_window % 2 == 0:
            raise ParameterError("savgol_window", f"expected an odd number >= 5, got {self.savgol_window}")
        if not 2 <= self.savgol_polyorder < self.savgol_window:
            raise ParameterError("savgol_polyorder",
                                 f"expected 2 <= order < window ({self.savgol_window}), got {self.savgol_polyorder}")
        if not self.min_spacing_s >= 0:
            raise ParameterError("min_spacing_s", f"expected >= 0, got {self.min_spacing_s}")
        check_choice("placement", self.placement, PLACEMENTS)
        if not 0.0 < self.onset_height < 1.0:
            raise ParameterError("onset_height", f"expected 0 < h < 1, got {self.onset_height}")
        check_choice("spacing", self.spacing, SPACINGS)
        check_choice("tracks", self.tracks, TRACKS)
        if not self.track_speed_mps > 0:
            raise ParameterError("track_speed_mps", f"expected a positive speed in m/s, got {self.track_speed_mps}")
        if not 0.0 <= self.track_fraction < 1.0:
            raise ParameterError("track_fraction", f"expected 0 <= f < 1, got {self.track_fraction}")
        if not (np.isfinite(self.speed_gate) and self.speed_gate >= 0):
            raise ParameterError("speed_gate", f"expected a fraction of the top speed >= 0 (0: off), got {self.speed_gate}")
        check_choice("merge", self.merge, MERGES)
        check_choice("segmenter", self.segmenter, SEGMENTERS)
        check_choice("anchors", self.anchors, ANCHORS)
        for kind in self.dropped_events:
            if not (isinstance(kind, str) and kind.rpartition(" ")[2] in ("closes", "opens") and " " in kind):
                raise ParameterError("dropped_events", f"expected kinds '<arm> closes' or '<arm> opens', got {kind!r}")
        if self.speed_gate and self.placement != "motion":
            raise ParameterError("speed_gate", f"keeps peaks placed where the tool is slow, which needs placement "
                                 f"'motion' (a {self.placement!r} peak lies inside the motion); use 0 with "
                                 f"placement {self.placement!r}")
        for name in ("min_range_position_m", "min_range_quaternion", "min_range_jaw_rad"):
            if not getattr(self, name) >= 0:
                raise ParameterError(name, f"expected >= 0, got {getattr(self, name)}")

    def min_ranges(self, n_features: int = 16) -> np.ndarray:
        """Per-column idle threshold for the x y z qx qy qz qw jaw layout, repeated per arm."""
        arm = [self.min_range_position_m] * 3 + [self.min_range_quaternion] * 4 + [self.min_range_jaw_rad]
        return np.resize(np.asarray(arm, dtype=float), n_features)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Segmentation:
    """What Algorithm 1 found on one trace.

    Attributes:
        time: (n,) seconds.
        filtered: (n, 16) normalised, low-passed signature (NaN columns set to 0).
        d2: (n, 16) its Savitzky-Golay second derivative (1/s^2, normalised units); in a trace longer
            than :data:`ringseg.identify.signal.LONG_SAMPLES`, 0 in the idle features' columns
            (they give no peaks).
        active: (16,) Booleans, features that are not idle (see :func:`ringseg.identify.signal.active_features`).
        candidates: seconds, the union of peaks over the features (before any filtering).
        spaced: seconds, candidates that pass the spacing rule.
        changepoints: seconds, those kept by the fluent filter.
        fluents: one fluent set (or None) per kept changepoint, plus the trace's start first.
        removed_by_fluents: seconds, spaced candidates dropped because their fluents repeat.
        frames_requested: how many times the fluent source was called.
        speeds: (n, 2) each arm's tool speed (m/s) used by the speed gate, or None (gate off).
        placed: the placed peaks of each feature, ``(column, sample indices, strengths)``
            (:func:`ringseg.identify.peaks.placed_peaks`), or with ``anchors="jaw-only"`` each jaw's
            events at its column, which ``candidates`` are the union of.
    """

    time: np.ndarray
    filtered: np.ndarray
    d2: np.ndarray
    active: np.ndarray
    candidates: np.ndarray
    spaced: np.ndarray
    changepoints: np.ndarray
    fluents: list = field(default_factory=list)
    removed_by_fluents: np.ndarray = field(default_factory=lambda: np.zeros(0))
    frames_requested: int = 0
    speeds: np.ndarray | None = None
    placed: list | None = None

    def bounds(self) -> list[tuple[float, float]]:
        """The segments ``[(start, end), ...]`` in seconds: trace start, changepoints, trace end."""
        edges = [float(self.time[0]), *map(float, self.changepoints), float(self.time[-1])]
        return list(zip(edges[:-1], edges[1:]))


def check_choice(name: str, value: object, choices: tuple[str, ...]) -> None:
    """Raise :class:`ParameterError` naming ``name`` unless ``value`` is one of ``choices``."""
    if value not in choices:
        raise ParameterError(name, f"expected one of {', '.join(choices)}, got {value!r}")


def filter_by_fluents(times: np.ndarray, fluents_at: FluentSource | None,
                      start: float | None = None) -> tuple[np.ndarray, list, np.ndarray, int]:
    """Drop a changepoint whose fluent set equals the previous changepoint's (Algorithm 1).

    Returns ``(kept times, fluents [start's, then one per kept time], removed times, calls)``.
    ``start``: when given, the fluents at the trace's start are read too (they are the first
    segment's ``f2``); they do not filter the first changepoint (Algorithm 1 starts with F = []).
    """
    times = np.asarray(times, dtype=float)
    calls = 0
    first = None
    if fluents_at is not None and start is not None:
        first = fluents_at(float(start))
        calls += 1
    if fluents_at is None:
        return times, [first] + [None] * len(times), np.zeros(0), calls
    kept, fl, removed = [], [first], []
    previous: frozenset | None = None
    for c in times:
        f = fluents_at(float(c))
        calls += 1
        if f is not None and previous is not None and frozenset(f) == previous:
            removed.append(c)
            continue
        kept.append(c)
        fl.append(None if f is None else frozenset(f))
        previous = None if f is None else frozenset(f)
    return np.asarray(kept, dtype=float), fl, np.asarray(removed, dtype=float), calls


def segment_signature(signature: Signature, fluents_at: FluentSource | None = None,
                      params: SegmentationParams | None = None, speeds: np.ndarray | None = None,
                      overwrite: bool = False) -> Segmentation:
    """Run Algorithm 1 on a 16-feature signature; ``fluents_at=None`` is kinematics only.
    ``speeds``: (n, 2) tool speeds in m/s (:func:`ringseg.identify.signal.tool_speeds`) for the speed gate, when the caller has
    them already; computed here otherwise. ``overwrite``: the signature's values are not read after
    this call, so a trace longer than :data:`ringseg.identify.signal.LONG_SAMPLES` is low-passed in
    them (``signature.values`` is then ``filtered``), the raw values read first."""
    params = params or SegmentationParams()
    params.check()
    time = np.asarray(signature.time, dtype=float)
    speeds, jaws_rad, values_normalised, scales = _raw_reads(time, signature.values, params, speeds)
    filtered = preprocess(time, signature.values, params, overwrite)  # with overwrite, over the values just read
    active = active_features(filtered, signature.values, params, scales)
    if len(time) > LONG_SAMPLES:
        d2, placed = _long_peaks(time, filtered, active, speeds, params)
    else:
        d2 = second_derivative(time, filtered, params)
        placed = placed_peaks(d2, params, active, placement_velocity(time, filtered, params), speeds)
    idx, strength = union_peaks(placed)
    cand = time[idx]
    if params.anchors == "jaw-only":
        per_jaw = [(j, times[np.array([k not in params.dropped_events for k in kinds], dtype=bool)])
                   for j, times, kinds in signature_jaw_events(time, filtered, jaws_rad, signature.arms,
                                                               params.min_spacing_s) if len(times)]
        events = np.sort(np.concatenate([e for _, e in per_jaw])) if per_jaw else np.zeros(0)
        if len(events):  # the jaws' events cut the trace: each is placed at its jaw's column
            cand, strength = events, np.ones(len(events))
            placed = [(j, np.searchsorted(time, e), np.ones(len(e))) for j, e in per_jaw if len(e)]
    spaced = space_candidates(cand, float(time[0]), float(time[-1]), params, strength)
    if params.segmenter == "ruptures":
        spaced = ruptures_changepoints(time, values_normalised, filtered, active, params.min_spacing_s)
    prefetch = getattr(fluents_at, "prefetch", None)
    if callable(prefetch):  # a source that makes all its frames in one pass (the twin's replay)
        prefetch([float(time[0]), *map(float, spaced)])
    kept, fl, removed, calls = filter_by_fluents(spaced, fluents_at, start=float(time[0]))
    if params.merge != "off" and len(kept):
        held = np.zeros(len(kept), dtype=bool)
        if params.merge == "fluents":
            held = np.array([a is not None and b is not None and a != b for a, b in zip(fl[:-1], fl[1:])])
        left = merge_similar(time, filtered, kept, held)
        fl = [fl[0]] + [f for c, f in zip(kept, fl[1:]) if c in set(left)]
        removed = np.sort(np.r_[removed, np.setdiff1d(kept, left)])
        kept = left
    return Segmentation(time=time, filtered=filtered, d2=d2, active=active, candidates=cand, spaced=spaced,
                        changepoints=kept, fluents=fl, removed_by_fluents=removed, frames_requested=calls,
                        speeds=speeds, placed=placed)


def _raw_reads(time: np.ndarray, values: np.ndarray, params: SegmentationParams,
               speeds: np.ndarray | None) -> tuple:
    """What segmentation reads of the (n, 16) signature ``values`` besides their low-pass:
    ``(speeds, jaw scales, normalised values, column scales)``: the (n, 2) tool speeds (m/s; None
    with the speed gate off), each jaw's max |value| (rad; with ``anchors="jaw-only"``, else
    none), the (n, 16) :func:`ringseg.identify.signal.normalised` values (``segmenter="ruptures"``,
    else None) and, in a trace longer than :data:`ringseg.identify.signal.LONG_SAMPLES`, the (16,)
    :func:`ringseg.identify.signal.column_scales` (else None)."""
    if not params.speed_gate:
        speeds = None
    elif speeds is None:
        speeds = tool_speeds(time, values, params.cutoff_hz, params.filter_order)
    scales_jaw = jaw_scales(values) if params.anchors == "jaw-only" else []
    values_normalised = normalised(values) if params.segmenter == "ruptures" else None
    scales = column_scales(values) if len(time) > LONG_SAMPLES else None
    return speeds, scales_jaw, values_normalised, scales


def _long_peaks(time: np.ndarray, filtered: np.ndarray, active: np.ndarray, speeds: np.ndarray | None,
                params: SegmentationParams) -> tuple[np.ndarray, list]:
    """``(d2, placed peaks)`` of a trace longer than :data:`ringseg.identify.signal.LONG_SAMPLES`:
    the second derivative of the active features only, column by column (0 in the idle features'
    columns), and a column's velocity only at its peaks; the same peaks and strengths
    as :func:`ringseg.identify.peaks.placed_peaks` on the whole arrays."""
    d2 = second_derivative(time, filtered, params, active)
    uniform = equal_steps(time)

    def velocity(j: int, samples: np.ndarray) -> np.ndarray:  # column j's at its peaks alone (1/s)
        return gradient_at(filtered[:, j], time, samples, uniform)

    found = feature_peaks(d2, params, active, velocity if params.placement == "motion" else None)
    return d2, gate_by_speed(found, speeds, params.speed_gate)


def changepoint_features(seg: Segmentation, params: SegmentationParams) -> list[tuple[int, ...]]:
    """For each of ``seg.changepoints``: the signature columns whose peak was placed at it (the
    features that cut the trace there), in column order, from ``seg.placed`` (a jaw event: its
    jaw's column)."""
    at: dict[int, list[int]] = {}
    for j, idx, _ in seg.placed or ():
        for i in np.unique(idx):
            at.setdefault(int(i), []).append(j)
    samples = np.searchsorted(seg.time, np.asarray(seg.changepoints, dtype=float))
    return [tuple(sorted(at.get(int(i), ()))) for i in samples]
