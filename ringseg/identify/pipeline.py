"""Identification: traces (+ a fluent source each) -> labelled segments.

``identify`` runs Algorithm 1 on every trace, computes f1/f2/f3 of every segment, the distance
matrix once over all segments of all executions, and classifies (``prototype`` or
``unsupervised`` mode, see :mod:`ringseg.identify.classify`), beside the f1-only baseline on the same
segments.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from ringseg.core.errors import ParameterError
from ringseg.core.model import ACTIONS, SHORT_ACTIONS, AuthorsSegments, Trace
from ringseg.identify.blocked import dataset_distances
from ringseg.identify.classify import (
    PrototypeClassifier,
    UnsupervisedClassifier,
    match_clusters,
    reference_seeds,
    split_short,
)
from ringseg.identify.confirmed_events import confirm_events
from ringseg.identify.distance import Distances
from ringseg.identify.features import SegmentFeatures, segment_features
from ringseg.identify.longtrack import (
    features_in_blocks,
    partly_finite,
    track_rows,
    track_signature,
)
from ringseg.identify.params import IdentifyParams
from ringseg.identify.precut import authors_features
from ringseg.identify.segmentation import (
    FluentSource,
    Segmentation,
    changepoint_features,
    segment_signature,
)
from ringseg.identify.signal import LONG_SAMPLES, column_scales, tool_speeds
from ringseg.identify.tracks import ArmFluents, arm_signature, track_slots

#: The longest track (samples) whose signal arrays (low-passed signature, its second derivative:
#: 2 x 128 bytes a sample) are held after its features: the length above which the signal is
#: prepared column by column (2^18, 44 minutes at 100 Hz, 32 MiB an array). A longer track keeps
#: only what ``result.json`` and evaluation read (``TraceSegments.cuts``).
HELD_SAMPLES: int = LONG_SAMPLES

#: A long track's segment features are computed over runs of its segments of at most this many
#: samples (2^16, 11 minutes at 100 Hz), so their temporaries are bounded by the run, not the track.
FEATURE_BLOCK: int = 1 << 16


@dataclass
class TraceSegments:
    """One track of a trace: its segmentation and segment features.

    ``track``: None for the paper's one timeline over both arms, or the arm a per-arm track
    segments (see :mod:`ringseg.identify.tracks`; ``truth`` then holds that arm's true segments, and those
    of no single arm of the pair, such as JIGSAWS's gestures of both hands).
    ``seconds``: segmentation + features, excluding the fluent source (rendering, perception);
    ``fluent_seconds``: the time spent in the fluent source.
    ``cuts``: for a track longer than :data:`HELD_SAMPLES`, the signature columns that cut the trace
    at each changepoint (:func:`ringseg.identify.segmentation.changepoint_features`, what
    ``result.json`` shows), computed once its features are; its segmentation's ``filtered``, ``d2``
    and ``speeds`` are then None (not held); None for a shorter track, which keeps them."""

    name: str
    segmentation: Segmentation | None
    bounds: list[tuple[float, float]]
    fluents: list
    features: SegmentFeatures
    arms: tuple[str, str]
    seconds: float
    truth: tuple | None = None
    fluent_seconds: float = 0.0
    track: str | None = None
    cuts: list[tuple[int, ...]] | None = None


@dataclass
class Classification:
    """A classification of N segments: names, groups, distance to the prototype, retrieved lists."""

    labels: list[str]
    distance: np.ndarray
    rankings: dict[str, np.ndarray]
    groups: list[int] | None = None
    seeds: dict[str, int] | None = None


@dataclass
class Identification:
    """All the segments of a dataset, classified by ours and by the f1-only baseline."""

    params: IdentifyParams
    traces: list[TraceSegments]
    features: SegmentFeatures
    distances: Distances
    short: np.ndarray
    ours: Classification
    baseline: Classification
    truth: list[str | None]
    classes: list[str]
    classify_seconds: float

    def per_trace_ms(self) -> list[float]:
        """Identification time per recording (ms): the segmentation + features of its tracks, plus
        its share of the dataset's classification."""
        seconds = [0.0] * (executions(self.traces)[-1] + 1)
        for e, t in zip(executions(self.traces), self.traces):
            seconds[e] += t.seconds
        share = self.classify_seconds / max(len(seconds), 1)
        return [1000.0 * (s + share) for s in seconds]


def executions(traces: Sequence[TraceSegments]) -> list[int]:
    """The recording index of each track: per-arm tracks of one recording follow each other and
    share its name."""
    out: list[int] = []
    for i, t in enumerate(traces):
        same = i > 0 and t.track is not None and traces[i - 1].track is not None and traces[i - 1].name == t.name
        out.append(out[-1] if same else (out[-1] + 1 if out else 0))
    return out


def segment_trace(trace: Trace, fluents_at: FluentSource | None, params: IdentifyParams,
                  name: str | None = None) -> list[TraceSegments]:
    """Algorithm 1 + segment features on one trace: one :class:`TraceSegments` per track (one
    timeline over both arms, or one per arm where both act at once: ``params.segmentation.tracks``)."""
    t0 = _time.perf_counter()
    sig = trace.signature(allow_missing=True)
    sp = params.segmentation
    speeds = None  # one low-pass of the tool positions serves the track test and the speed gate
    if sp.tracks == "auto" or sp.speed_gate:
        speeds = tool_speeds(sig.time, sig.values, sp.cutoff_hz, sp.filter_order)
    slots = track_slots(sig, sp.tracks, sp.track_speed_mps, sp.track_fraction, sp.cutoff_hz, speeds=speeds)
    shared = _time.perf_counter() - t0  # the signature and the track test: counted once, in the first track
    if len(sig.time) > HELD_SAMPLES:  # each track of a long trace makes its own signature and low-passes it
        sig = None  # in place: one (n, 16) array holds the track's signature, then its low-pass
    out = [_segment_track(trace, sig, fluents_at, params, name, slot, speeds) for slot in slots]
    out[0].seconds += shared
    return out


def _segment_track(trace: Trace, sig, fluents_at: FluentSource | None, params: IdentifyParams,
                   name: str | None, slot: int | None, speeds: np.ndarray | None = None) -> TraceSegments:
    """One track's segmentation and features; ``sig`` None: the track's own signature
    (:func:`ringseg.identify.longtrack.track_signature`), made here and, in a track longer than
    :data:`HELD_SAMPLES`, low-passed in place (its features read its raw rows again from the trace)."""
    own = sig is None
    if own:
        sig = track_signature(trace, slot)
    arm = None if slot is None else sig.arms[slot]
    if arm is not None:
        if not own:
            sig = arm_signature(sig, slot)
        if speeds is not None:  # the other arm is held still
            speeds = np.where(np.arange(2) == slot, speeds, 0.0)
        if fluents_at is not None:
            fluents_at = ArmFluents(fluents_at, arm)
    spent = [0.0]

    def timed(t: float):
        t1 = _time.perf_counter()
        try:
            return fluents_at(t)  # type: ignore[misc]
        finally:
            spent[0] += _time.perf_counter() - t1

    t0 = _time.perf_counter()
    if fluents_at is not None and callable(getattr(fluents_at, "prefetch", None)):
        def prefetch(times):
            t1 = _time.perf_counter()
            try:
                fluents_at.prefetch(times)  # type: ignore[union-attr]
            finally:
                spent[0] += _time.perf_counter() - t1

        timed.prefetch = prefetch  # type: ignore[attr-defined]
    long = len(sig.time) > HELD_SAMPLES
    if long:  # what its features read of the raw values, before the low-pass is written over them
        scale, partial = column_scales(sig.values), partly_finite(sig.values)
    seg = segment_signature(sig, timed if fluents_at is not None else None, params.segmentation, speeds,
                            overwrite=own and long)
    bounds = seg.bounds()
    fluents = seg.fluents
    if isinstance(fluents_at, ArmFluents):  # a track's f2: its arm's fluents and the rings on pegs
        fluents = [fluents_at.features_atoms(a) for a, _ in bounds]
    cuts = None
    if long:  # the features read neither d2 nor speeds
        cuts = changepoint_features(seg, params.segmentation)
        seg, speeds = replace(seg, d2=None, speeds=None), None
        values = sig.values

        def rows(lo: int, hi: int) -> np.ndarray:  # own: its values hold the low-pass
            return track_rows(trace, slot, lo, hi) if own else values[lo:hi]

        feats = features_in_blocks(seg, bounds, fluents, params, rows, sig.arms, slot, scale, partial, FEATURE_BLOCK)
    else:
        feats = segment_features(seg.time, seg.filtered, bounds, fluents, seg.active, params.features,
                                 raw=sig.values, arms=sig.arms, lead=slot)
    truth = None
    if trace.segments:  # a track's: its arm's, and those of no single arm of the pair (JIGSAWS "both")
        truth = tuple((s.start, s.end, s.action) for s in trace.segments
                      if arm is None or s.arm == arm or s.arm not in sig.arms)
    if cuts is not None:
        seg = replace(seg, filtered=None)
    total = _time.perf_counter() - t0
    return TraceSegments(name or trace.source.path, seg, bounds, fluents, feats, sig.arms,
                         total - spent[0], truth, spent[0], arm, cuts)


def overlap_labels(bounds: Sequence[tuple[float, float]], truth: Sequence[tuple] | None) -> list[str | None]:
    """Each segment's true label: the true segment overlapping it most (None: no overlap or no truth)."""
    if not truth:
        return [None] * len(bounds)
    b = np.asarray(bounds, dtype=float).reshape(-1, 2)
    g = np.asarray([(c, d) for c, d, _ in truth], dtype=float)
    ov = np.minimum(b[:, 1:2], g[None, :, 1]) - np.maximum(b[:, 0:1], g[None, :, 0])  # (segments, true)
    best = np.argmax(ov, axis=1)
    return [truth[j][2] if ov[i, j] > 0 else None for i, j in enumerate(best)]


def class_list(labels: Sequence[str | None]) -> list[str]:
    """The classes present: ring-transfer actions in the paper's order, others in first-seen order."""
    present = [x for x in dict.fromkeys(labels) if x is not None]
    others = sorted((x for x in present if x not in ACTIONS), key=_natural)
    return [a for a in ACTIONS if a in present] + others


def _natural(name: str) -> tuple:
    """Sort key: ``G2`` before ``G11``."""
    import re

    return tuple(int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name))


def classify(features: SegmentFeatures, distances: Distances, short: np.ndarray, params: IdentifyParams,
             kind: str, truth: Sequence[str | None], execution: Sequence[int], classes: Sequence[str],
             sequences: Sequence[int] | None = None,
             reference: tuple[Sequence[Sequence[str]], int] | None = None) -> Classification:
    """One classification (``kind``: ``"f1f2f3"`` ours or ``"f1"`` baseline) in ``params.mode``.

    ``truth`` is read only for the seeds (prototype mode: see :func:`ringseg.identify.classify.reference_seeds`;
    the reference execution's labels, a fallback's when the reference lacks an action) and, in
    unsupervised mode, to name the groups (where it is None the group keeps ``group<id>``).
    ``sequences``: (N,) the track each segment is on (the timelines of the grammar and sequence priors);
    ``reference``: the reference execution's true action sequence per track and its number of found
    segments (prototype mode's sequence prior, ``params.sequence``).
    """
    if params.mode == "prototype":
        ref = [lab if e == params.reference else None for lab, e in zip(truth, execution)]
        if not any(r is not None for r in ref):
            raise ParameterError("reference", f"prototype mode needs labels for the reference execution "
                                 f"#{params.reference} (a .labels.json beside it); none were found "
                                 "(use --mode unsupervised for recordings without any labels)")
        seeds = reference_seeds([lab if lab is not None else "" for lab in truth], execution, params.reference,
                                [c for c in classes if c], _seed_distance(distances, kind, params.seeds))
        clf = PrototypeClassifier(k=params.k, features=kind,
                                  short_classes=[c for c in classes if c in SHORT_ACTIONS],
                                  split_by="seed" if params.split in ("seed", "auto") else "segment",
                                  sequence=params.sequence)
        clf.fit(distances, short, seeds, sequences, reference)
        return Classification(list(clf.labels_), clf.distance_, dict(clf.ranking_), seeds=seeds)
    clf_u = UnsupervisedClassifier(params.n_clusters_long, params.n_clusters_short, kind, params.group_distance,
                                   params.grammar)
    clf_u.fit(distances, features.booleans, sequences)
    groups = clf_u.labels_.tolist()
    known = [(g, t) for g, t in zip(groups, truth) if t is not None]
    names = match_clusters(np.array([g for g, _ in known]), [t for _, t in known]) if known else {}
    name = {g: names.get(g, f"group{g}") for g in set(groups)}
    return Classification([name[g] for g in groups], clf_u.distance_,
                          {name[g]: r for g, r in clf_u.ranking_.items()}, groups=groups)


def _seed_distance(distances: Distances, kind: str, how: str) -> Callable[[str], np.ndarray] | None:
    """class -> the (N, N) distance its seed is chosen on (``how="medoid"``), or None (``"first"``)."""
    if how == "first":
        return None
    cache: dict[str, np.ndarray] = {}

    def of_class(c: str) -> np.ndarray:
        which = "kinematic" if kind == "f1" else ("boolean" if c in SHORT_ACTIONS else "mixed")
        if which not in cache:
            cache[which] = distances.of_kind(which)
        return cache[which]

    return of_class


def identify_segments(traces: list[TraceSegments], params: IdentifyParams) -> Identification:
    """Classify the segments of already segmented traces (ours and the baseline)."""
    if not traces:
        raise ParameterError("recordings", "nothing to identify")
    t0 = _time.perf_counter()
    feats = SegmentFeatures.concatenate([t.features for t in traces])
    truth = [lab for t in traces for lab in overlap_labels(t.bounds, t.truth)]
    execution = [e for e, t in zip(executions(traces), traces) for _ in t.bounds]
    return _classify_all(params, traces, feats, truth, execution, t0)


def split_segments(feats: SegmentFeatures, split: str | float) -> np.ndarray:
    """The label-free short/long split (see :class:`IdentifyParams`)."""
    still = ~feats.acting.any(axis=1)
    if split in ("seed", "auto"):  # prototype mode decides per seed; a segment split falls back to extent
        split = "extent"
    if split == "extent":
        if np.isfinite(feats.extent).all():
            return split_short(feats.extent, "otsu", still=still)
        split = "otsu"  # no positions (the authors' segments): estimated durations
    return split_short(feats.duration, split, still=still)


def _classify_all(params: IdentifyParams, traces: list, feats: SegmentFeatures, truth: list,
                  execution: list[int], t0: float) -> Identification:
    dist = dataset_distances(feats)
    short = split_segments(feats, params.split)
    classes = class_list(truth)
    sequences = [i for i, t in enumerate(traces) for _ in t.bounds]
    ours = classify(feats, dist, short, params, "f1f2f3", truth, execution, classes, sequences,
                    reference_sequence(traces, execution, params.reference))
    seconds = _time.perf_counter() - t0  # ours only: the baseline is not part of identification
    base = classify(feats, dist, short, params, "f1", truth, execution, classes)
    return Identification(params, traces, feats, dist, short, ours, base, truth, classes, seconds)


def reference_sequence(traces: Sequence[TraceSegments], execution: Sequence[int],
                       reference: int) -> tuple[list[list[str]], int]:
    """The reference execution's true action sequence on each of its tracks (time order) and its
    number of found segments (``execution``: (N,) each segment's recording)."""
    ref = [t for e, t in zip(executions(traces), traces) if e == reference]
    return [[s[2] for s in sorted(t.truth or ())] for t in ref], sum(1 for e in execution if e == reference)


def identify(traces: Sequence[Trace], sources: Sequence[FluentSource | None], params: IdentifyParams | None = None,
             names: Sequence[str] | None = None,
             on_trace: Callable[[int], None] | None = None) -> Identification:
    """Segment every trace with its fluent source, then classify all segments together (the jaw
    events' kinds confirmed by the reference execution ``traces[params.reference]`` first:
    :func:`ringseg.identify.confirmed_events.confirm_events`)."""
    params = params or IdentifyParams()
    params.check()
    if len(sources) != len(traces):
        raise ParameterError("frames", f"one fluent source per trace expected ({len(traces)}), got {len(sources)}")
    t0 = _time.perf_counter()
    params = confirm_events(params, traces[params.reference] if params.reference < len(traces) else None)
    confirming = _time.perf_counter() - t0  # counted in the reference's segmentation time
    names = list(names) if names is not None else [t.source.path for t in traces]
    out = []
    for i, (tr, src) in enumerate(zip(traces, sources)):
        tracks = segment_trace(tr, src, params, names[i])
        if i == params.reference:
            tracks[0].seconds += confirming
        out.extend(tracks)
        if on_trace:
            on_trace(i)
    return identify_segments(out, params)


def identify_authors(executions_: Sequence[AuthorsSegments], params: IdentifyParams | None = None) -> Identification:
    """Classify the authors' pre-cut segments of several executions together (no times: the
    segments' order stands in for time, so only classification and edit scores are meaningful)."""
    params = params or IdentifyParams()
    params.check()
    if params.split == "auto":  # pre-cut true segments: their (estimated) durations are informative
        params = replace(params, split="otsu")
    traces = []
    for segs in executions_:
        t0 = _time.perf_counter()
        feats = authors_features(segs)
        bounds = [(float(i), float(i + 1)) for i in range(len(segs))]
        truth = tuple((a, b, lab) for (a, b), lab in zip(bounds, segs.actions))
        traces.append(TraceSegments(str(segs.folder), None, bounds, list(segs.atoms), feats, ("PSM1", "PSM2"),
                                    _time.perf_counter() - t0, truth))
    t0 = _time.perf_counter()
    feats = SegmentFeatures.concatenate([t.features for t in traces])
    truth = [s[2] for t in traces for s in t.truth]
    execution = [e for e, t in zip(executions(traces), traces) for _ in t.bounds]
    return _classify_all(params, traces, feats, truth, execution, t0)


