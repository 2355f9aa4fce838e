"""Identification parameters: everything identification depends on, with their defaults, the named
presets, and the one policy that fits them to the inputs (:meth:`IdentifyParams.for_inputs`)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

from ringseg.core.errors import ParameterError
from ringseg.identify.classify import GRAMMARS, GROUP_DISTANCES
from ringseg.identify.features import FeatureParams
from ringseg.identify.segmentation import SegmentationParams, check_choice
from ringseg.identify.sequence_prior import SEQUENCE_PRIORS

MODES = ("prototype", "unsupervised")
SEED_CHOICES = ("medoid", "first")
#: Label-free short/long splits by name (a number is a duration threshold in s).
SPLITS = ("auto", "seed", "extent", "otsu", "none")
#: Which kinds of jaw event cut a recording with ``anchors="jaw-only"``: ``"confirmed"``, those the
#: reference execution's boundaries confirm (:mod:`ringseg.identify.confirmed_events`), or ``"all"``.
JAW_EVENTS = ("confirmed", "all")
#: What the inputs are: a dataset folder (manifest.json), JIGSAWS, the authors' pre-cut segments, recordings.
INPUT_KINDS = ("dataset", "jigsaws", "authors", "recordings")
#: Where fluents come from (``--frames``); ``"none"``: kinematics only, no fluents; ``"kinematic"``:
#: atoms from the trace's own jaw and tool motion (:mod:`ringseg.fluents.kinematic`).
FRAME_SOURCES = ("recorded", "twin", "truth", "kinematic", "none")

#: Named presets: the fields each sets, by name (see :meth:`IdentifyParams.for_inputs`).
#: ``"paper"`` is the paper's literal reading: a changepoint at its |d2| peak, a cluster of peaks
#: closer than the spacing keeps its strongest, each action's seed its first occurrence (and no
#: speed gate, which needs motion placement; no jaw anchors and no sequence prior).
PRESETS: dict[str, dict[str, Any]] = {
    "default": {},
    "paper": {"placement": "peak", "spacing": "strongest", "seeds": "first", "anchors": "none", "sequence": "off"},
}

#: What prototype mode says about its use of labels (in result.json and evaluate's output).
PROTOTYPE_NOTE = ("prototype mode uses the labels of the reference execution only, to pick one seed segment "
                  "per action: the medoid of that action's segments there (seeds='medoid', the default) or "
                  "its first occurrence (seeds='first'); an action the reference lacks takes its first "
                  "occurrence in the dataset; with sequence='viterbi' (the default without a camera) the order of "
                  "the reference's labels is a prior on each timeline's sequence of actions; without a camera "
                  "(jaw_events='confirmed') a kind of jaw event the reference shows at least twice and never at one of "
                  "its boundaries cuts no recording; no other label is used")
UNSUPERVISED_NOTE = "unsupervised mode uses no labels; groups are named by the best one-to-one matching to the true actions"


@dataclass(frozen=True)
class IdentifyParams:
    """Everything identification depends on.

    Attributes:
        mode: ``"prototype"`` or ``"unsupervised"``.
        segmentation: Algorithm 1's parameters.
        features: f1/f3 parameters.
        split: which distance a segment is classified on, decided without labels: ``"auto"``
            (default): ``"seed"`` for segments found by Algorithm 1, ``"otsu"`` for the authors'
            pre-cut segments; ``"seed"`` (prototype mode): every segment is compared with every seed,
            on [f2, f3] for short actions' seeds and on the mixed distance for the others; a
            segment split: ``"extent"`` (two groups by Otsu's rule on the log of how far the tool
            travels, durations where positions are unknown), ``"otsu"`` (the same on durations), a
            duration threshold in s, or ``"none"``. Unsupervised mode reports a segment split and
            uses ``"extent"`` for ``"auto"``/``"seed"``. Segments in which no arm moves are short in
            every split but ``"none"``.
        reference: index of the reference execution (prototype mode's seeds).
        seeds: which of the reference execution's segments of an action is its seed (prototype
            mode): ``"medoid"`` (default): the one with the smallest sum of distances to the
            others (on the distance its class is compared on); ``"first"``: the first occurrence
            (the authors' reading). Both read the labels of the reference execution only.
        n_clusters_long, n_clusters_short: unsupervised mode groups all segments into their sum
            (ring transfer: 3 + 3), see :class:`ringseg.identify.classify.UnsupervisedClassifier`.
        group_distance: ``"boolean"`` ([f2, f3], default) or ``"mixed"``, unsupervised mode's distance.
        grammar: ``"search"`` (default): unsupervised mode relabels the six [f2, f3] groups with the
            ring-transfer grammar as a prior on their sequence, hard EM from all 720 namings of the
            groups, the most likely decoding kept (:mod:`ringseg.identify.grammar`); ``"off"``: the
            groups as k-medoids gives them.
        sequence: ``"viterbi"``: prototype mode decodes each timeline's labels with the reference
            execution's action sequence as a prior (:mod:`ringseg.identify.sequence_prior`; the
            reference's labels, the ones its seeds read), set by :meth:`for_inputs` where no camera
            gives fluents; ``"off"`` (default): each segment's nearest seed.
        jaw_events: :data:`JAW_EVENTS`; ``"confirmed"`` (default): in prototype mode with
            ``anchors="jaw-only"``, a kind of jaw event (an arm's closings, or its openings) that
            the reference execution shows at least twice and never within ``min_spacing_s / 2`` of
            one of its labelled boundaries cuts no recording (:mod:`ringseg.identify.confirmed_events`;
            set in ``segmentation.dropped_events`` when identification starts); ``"all"``: every
            lasting event cuts.
        k: the retrieved-list length (None: the occurrences of the most frequent true action,
            known at evaluation time).
    """

    mode: str = "prototype"
    segmentation: SegmentationParams = field(default_factory=SegmentationParams)
    features: FeatureParams = field(default_factory=FeatureParams)
    split: str | float = "auto"
    reference: int = 0
    seeds: str = "medoid"
    n_clusters_long: int = 3
    n_clusters_short: int = 3
    group_distance: str = "boolean"
    grammar: str = "search"
    sequence: str = "off"
    jaw_events: str = "confirmed"
    k: int | None = None

    @classmethod
    def for_inputs(cls, *, kind: str = "recordings", frames: str = "none", n_classes: int | None = None,
                   preset: str = "default", **changes: Any) -> IdentifyParams:
        """The parameters for inputs of ``kind`` (one of :data:`INPUT_KINDS`) with fluents from
        ``frames`` (one of :data:`FRAME_SOURCES`), from ``preset`` (one of :data:`PRESETS`), with
        ``changes``: any field of this class, of :class:`SegmentationParams` or of
        :class:`FeatureParams` by its name (``alpha=0.3``, ``tracks="joint"``, ``mode=...``); a
        change of None is no change. Checked before it is returned.

        What the inputs decide, unless changed: the split is ``"auto"`` with fluents (the authors'
        pre-cut segments carry theirs) and ``"none"`` without (a short segment would be compared on
        f3 alone); unsupervised mode groups on [f2, f3] with fluents, on the mixed distance without;
        JIGSAWS gestures belong to both hands, so its tracks are ``"joint"`` (a per-arm track would
        have no action of its own); ``n_classes`` (a vocabulary other than ring transfer's six
        actions) makes that many unsupervised groups. Without a camera (``frames`` ``"kinematic"``
        or ``"none"``) the jaw's lasting closings and openings are the changepoints' candidates
        (``anchors="jaw-only"``): the jaw's is the one semantic state the kinematics give, and the
        fluent rule keeps a changepoint only where the semantic state changes. There, too, prototype
        mode decodes with the reference's action sequence (``sequence="viterbi"``): its segments
        carry no scene state, and the reference's order is the one knowledge of it; with a camera
        (or the authors' annotated fluents) f2 names the state each action acts in, and a sequence
        prior could only override it where an execution departs from the reference's order.
        The speed gate is on (its default) only with ``placement="motion"``.
        """
        check_choice("kind", kind, INPUT_KINDS)
        check_choice("frames", frames, FRAME_SOURCES)
        check_choice("preset", preset, tuple(PRESETS))
        fluents = frames != "none" or kind == "authors"
        flat: dict[str, Any] = {"split": "auto" if fluents else "none",
                                "group_distance": "boolean" if fluents else "mixed"}
        if kind == "jigsaws":
            flat["tracks"] = "joint"
        if frames in ("kinematic", "none"):
            flat["anchors"] = "jaw-only"
            if kind != "authors":
                flat["sequence"] = "viterbi"
        if n_classes is not None:
            flat.update(n_clusters_long=n_classes, n_clusters_short=0)
        flat.update(PRESETS[preset])
        flat.update({k: v for k, v in changes.items() if v is not None})
        base = cls()
        if "speed_gate" not in flat:
            motion = flat.get("placement", base.segmentation.placement) == "motion"
            flat["speed_gate"] = base.segmentation.speed_gate if motion else 0.0
        parts = {"segmentation": _names(SegmentationParams), "features": _names(FeatureParams)}
        top = _names(cls) - set(parts)
        for name in flat:
            if name not in top and not any(name in p for p in parts.values()):
                raise ParameterError(name, "not an identification parameter (nested ones are given by "
                                     "their own names, e.g. alpha=0.2, f3_tolerance=0.05)")
        nested = {part: replace(getattr(base, part), **{k: v for k, v in flat.items() if k in names})
                  for part, names in parts.items()}
        params = replace(base, **nested, **{k: v for k, v in flat.items() if k in top})
        params.check()
        return params

    def check(self) -> None:
        """Raise :class:`ParameterError` for a value outside its valid range (before any work)."""
        check_choice("mode", self.mode, MODES)
        self.segmentation.check()
        self.features.check()
        if isinstance(self.split, str):
            check_choice("split", self.split, SPLITS)
        elif not self.split > 0:
            raise ParameterError("split", f"expected {', '.join(SPLITS)} or a duration > 0 s, got {self.split}")
        check_choice("seeds", self.seeds, SEED_CHOICES)
        check_choice("group_distance", self.group_distance, GROUP_DISTANCES)
        check_choice("grammar", self.grammar, GRAMMARS)
        check_choice("sequence", self.sequence, SEQUENCE_PRIORS)
        check_choice("jaw_events", self.jaw_events, JAW_EVENTS)
        if self.reference < 0:
            raise ParameterError("reference", f"expected an execution index >= 0, got {self.reference}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _names(cls: type) -> set[str]:
    return {f.name for f in fields(cls)}

