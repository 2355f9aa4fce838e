"""The online identifier: prototypes fixed beforehand, segments labelled as they are decided.

``OnlineIdentifier(...).fit(reference)`` runs the offline identification on a labelled reference
execution (prototype mode: each action's seed is the medoid of its segments there, as offline) or
on unlabelled ones (unsupervised mode: the PAM groups' medoids, fixed beforehand); ``start()`` opens
a stream; ``push(time, values)`` returns the :class:`OnlineSegment` s decided by those samples;
``close()`` the rest. Online rules for the offline choices that need the whole dataset:

- the distance normalisers ``d_emax``, ``d_hmax`` are the reference's (offline: the dataset's);
- the z-scoring of each seed's distances uses the mean and standard deviation of the reference's
  segments' distances to that seed (offline: of every segment of the dataset);
- unsupervised: a segment joins the nearest group medoid on the group distance.

Segmentation's rules and lag: :mod:`ringseg.online.stream`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ringseg.core.errors import ParameterError
from ringseg.core.model import SHORT_ACTIONS, Trace
from ringseg.identify.features import SegmentFeatures
from ringseg.identify.params import IdentifyParams
from ringseg.online.records import ClosedSegment, ReferenceScales
from ringseg.online.stream import FluentSource, OnlineSegmenter


@dataclass
class OnlineSegment:
    """A labelled segment, decided online.

    Attributes:
        start, end: s. action: its label. arms: the arms that move in it (or the track's arm).
        track: None or the per-arm track's arm. distance: to the assigned prototype.
        decided_at: the stream time (s) of the newest sample when it was decided;
        delay: ``decided_at - end`` (s).
        fluents: atoms at its start (None without frames).
    """

    start: float
    end: float
    action: str
    arms: tuple[str, ...]
    track: str | None
    distance: float
    decided_at: float
    fluents: frozenset | None = None

    @property
    def delay(self) -> float:
        return self.decided_at - self.end

    def to_dict(self) -> dict:
        from ringseg.fluents.registry import format_atom

        return {"start": round(self.start, 4), "end": round(self.end, 4), "action": self.action,
                "arms": list(self.arms), "track": self.track, "distance": round(float(self.distance), 6),
                "decided_at": round(self.decided_at, 4), "delay": round(self.delay, 4),
                "fluents": None if self.fluents is None else sorted(format_atom(x) for x in self.fluents)}


class OnlineIdentifier:
    """Label segments of a stream by prototypes fixed from a reference (scikit-learn-like).

    Args:
        params: the offline identification parameters (``IdentifyParams.for_inputs(frames=...)``).
        lag_s, lookahead_s, horizon_s, hop_s, memory_s: the online segmenter's
            (:class:`ringseg.online.stream.OnlineSegmenter`).

    Learned (``fit``): ``scales_`` (:class:`ReferenceScales`), ``classes_``, ``prototypes_``
    (a :class:`SegmentFeatures` of one row per class), ``short_`` (classes compared on [f2, f3]),
    ``e_max_``, ``h_max_``, ``z_mean_``, ``z_sd_``. Stream (``start``): ``segmenter_``, ``decided_``
    (how many segments so far).
    """

    def __init__(self, params: IdentifyParams | None = None, lag_s: float = 0.4, lookahead_s: float = 0.3,
                 horizon_s: float = 0.3, hop_s: float = 0.25, memory_s: float = 60.0):
        self.params = params or IdentifyParams()
        self.lag_s, self.lookahead_s, self.horizon_s, self.hop_s, self.memory_s = lag_s, lookahead_s, horizon_s, hop_s, memory_s

    # -- learning -----------------------------------------------------------------------------

    def fit(self, references: Sequence[Trace] | Trace, sources: Sequence[FluentSource | None] | None = None) -> "OnlineIdentifier":
        """Learn the scales and prototypes from reference executions (offline identification of
        them together; prototype mode reads the labels of ``params.reference`` only)."""
        from ringseg.identify.pipeline import identify

        refs = [references] if isinstance(references, Trace) else list(references)
        if not refs:
            raise ParameterError("reference", "no reference execution")
        sources = list(sources) if sources is not None else [None] * len(refs)
        ident = identify(refs, sources, self.params)
        ref = refs[min(self.params.reference, len(refs) - 1)]
        self.arms_ = ref.signature(allow_missing=True).arms
        self.scales_ = ReferenceScales.of(ref.signature(allow_missing=True), self.params.segmentation)
        feats = ident.features
        if self.params.mode == "prototype":
            seeds = ident.ours.seeds or {}
            self.classes_ = list(seeds)
            rows = [seeds[c] for c in self.classes_]
            self.short_ = np.array([c in SHORT_ACTIONS for c in self.classes_])
        else:
            groups = np.asarray(ident.ours.groups)
            self.classes_, rows = [], []
            for g in dict.fromkeys(groups.tolist()):
                members = np.flatnonzero(groups == g)
                d = ident.distances.of_kind(self.params.group_distance)[np.ix_(members, members)]
                rows.append(int(members[np.argmin(d.sum(axis=1))]))
                self.classes_.append(ident.ours.labels[members[0]])
            self.short_ = np.full(len(rows), self.params.group_distance == "boolean")
        self.prototypes_ = SegmentFeatures(*(getattr(feats, k)[rows] for k in
                                             ("f1", "f2", "f3", "duration", "acting", "extent")))
        self.e_max_, self.h_max_ = ident.distances.e_max, ident.distances.h_max
        D = self._distances(feats)
        ok = np.isfinite(D)
        self.z_mean_ = np.where(ok, D, 0).sum(axis=0) / np.maximum(ok.sum(axis=0), 1)
        sd = np.sqrt(np.where(ok, (D - self.z_mean_) ** 2, 0).sum(axis=0) / np.maximum(ok.sum(axis=0), 1))
        self.z_sd_ = np.where(sd > 0, sd, 1.0)
        self.reference_ident_ = ident
        return self

    def _distances(self, feats: SegmentFeatures) -> np.ndarray:
        """(N, classes) each segment's distance to each prototype: [f2, f3] for short classes, the
        mixed distance for the others (the offline ``split_by="seed"``)."""
        p = self.prototypes_
        de = np.linalg.norm(feats.f1[:, None, :] - p.f1[None, :, :], axis=2) / self.e_max_
        dh = (feats.booleans[:, None, :] != p.booleans[None, :, :]).mean(axis=2) / self.h_max_
        return np.where(self.short_[None, :], dh, np.sqrt(de ** 2 + dh ** 2))

    def predict(self, feats: SegmentFeatures) -> tuple[list[str], np.ndarray]:
        """Labels and distances of segments: nearest prototype on z-scored distances (prototype
        mode), on raw distances (unsupervised)."""
        D = self._distances(feats)
        score = (D - self.z_mean_) / self.z_sd_ if self.params.mode == "prototype" else D
        j = np.argmin(score, axis=1)
        return [self.classes_[k] for k in j], D[np.arange(len(j)), j]

    # -- the stream ---------------------------------------------------------------------------

    def start(self, fluents_at: FluentSource | None = None) -> "OnlineIdentifier":
        """Open a stream (``fluents_at``: its fluent source, or None)."""
        if not hasattr(self, "scales_"):
            raise ParameterError("online identifier", "fit it on a reference before start")
        sp = self.params.segmentation
        self.segmenter_ = OnlineSegmenter(self.scales_, sp, self.params.features, fluents_at, self.arms_,
                                          lag_s=self.lag_s, lookahead_s=self.lookahead_s,
                                          horizon_s=self.horizon_s, hop_s=self.hop_s, memory_s=self.memory_s)
        self.segmenter_.set_tracks(sp.tracks, sp.track_speed_mps, sp.track_fraction)
        self.decided_ = 0
        return self

    def push(self, time: np.ndarray, values: np.ndarray) -> list[OnlineSegment]:
        """New samples (``time`` (m,) s, ``values`` (m, 16) signature rows in their own units):
        the segments decided by them, labelled."""
        return self._label(self.segmenter_.push(time, values))

    def close(self) -> list[OnlineSegment]:
        """The stream ended: the segments still open, labelled."""
        return self._label(self.segmenter_.close())

    def _label(self, closed: list[ClosedSegment]) -> list[OnlineSegment]:
        if not closed:
            return []
        feats = SegmentFeatures.concatenate([c.features for c in closed])
        labels, dist = self.predict(feats)
        self.decided_ += len(closed)
        return [OnlineSegment(c.start, c.end, lab, c.arms, c.track, float(d), c.decided_at, c.fluents)
                for c, lab, d in zip(closed, labels, dist)]


def run_trace(identifier: OnlineIdentifier, trace: Trace, fluents_at: FluentSource | None = None,
              chunk: int = 10) -> list[OnlineSegment]:
    """Stream a whole trace through ``identifier`` in chunks of ``chunk`` samples (a recording
    played as fast as possible); every decided segment, in decision order."""
    sig = trace.signature(allow_missing=True)
    identifier.start(fluents_at)
    out: list[OnlineSegment] = []
    for i in range(0, len(sig.time), chunk):
        out.extend(identifier.push(sig.time[i:i + chunk], sig.values[i:i + chunk]))
    out.extend(identifier.close())
    return out
