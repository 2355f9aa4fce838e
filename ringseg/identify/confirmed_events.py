"""Which kinds of jaw event cut a recording: those the reference execution's boundaries confirm.

With ``anchors="jaw-only"`` (no camera) every lasting closing and opening of a jaw is a changepoint.
Not every kind of event starts or ends an action: in a knot, one hand closes on the suture to hold it
while the other works, and the action goes on. Prototype mode reads the labels of one reference
execution (its seeds, its action sequence); the same labels say, for each kind of event (an arm's
closings, its openings), how often its events in the reference fall on an action's start or end.

The rule (:func:`unconfirmed_kinds`): a kind of which the reference has at least
:data:`MIN_EVENTS` events and none within half the shortest action (``min_spacing_s / 2``) of a
boundary is dropped, in every recording identified with that reference (the reference itself
too). One event alone is no evidence; a kind the reference confirms once is kept. Nothing else of the
labels is read, and without a labelled reference (unsupervised mode, a reference of seeds only) every
event cuts.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from ringseg.core.model import Trace
from ringseg.identify.adaptive import jaw_scales, signature_jaw_events
from ringseg.identify.signal import preprocess

if TYPE_CHECKING:
    from ringseg.identify.params import IdentifyParams
    from ringseg.identify.segmentation import SegmentationParams

#: The fewest events of a kind, none at a boundary, that drop the kind (one event is no evidence).
MIN_EVENTS: int = 2


def event_hits(trace: Trace, params: SegmentationParams) -> dict[str, tuple[int, int]]:
    """Kind (``"<arm> closes|opens"``) -> (events, events within ``params.min_spacing_s / 2`` of a
    labelled boundary) of ``trace``'s lasting jaw events, found as ``anchors="jaw-only"`` finds them
    (the low-passed jaw in rad, blips under ``min_spacing_s`` dropped). A boundary is a start or an
    end of one of ``trace.segments`` strictly inside the trace (s)."""
    sig = trace.signature(allow_missing=True)
    time = np.asarray(sig.time, dtype=float)
    filtered = preprocess(time, sig.values, params)
    edges = np.array(sorted({x for s in trace.segments or () for x in (s.start, s.end)
                             if time[0] < x < time[-1]}), dtype=float)
    out: dict[str, tuple[int, int]] = {}
    for _, times, kinds in signature_jaw_events(time, filtered, jaw_scales(sig.values), sig.arms, params.min_spacing_s):
        for t, kind in zip(times, kinds):
            hit = bool(len(edges)) and float(np.min(np.abs(edges - t))) <= params.min_spacing_s / 2
            n, h = out.get(kind, (0, 0))
            out[kind] = (n + 1, h + int(hit))
    return out


def unconfirmed_kinds(hits: dict[str, tuple[int, int]]) -> tuple[str, ...]:
    """The kinds of ``hits`` (kind -> (events, hits), :func:`event_hits`) with at least
    :data:`MIN_EVENTS` events and no hit, sorted."""
    return tuple(sorted(k for k, (n, h) in hits.items() if n >= MIN_EVENTS and h == 0))


def confirm_events(params: IdentifyParams, reference: Trace | None) -> IdentifyParams:
    """``params`` with ``segmentation.dropped_events`` the kinds ``reference`` (the reference
    execution's trace, labelled) does not confirm (:func:`unconfirmed_kinds`), where the rule
    applies (:func:`confirms`, and a reference with labels); otherwise ``params`` with no kind
    dropped."""
    sp = params.segmentation
    applies = confirms(params) and reference is not None and bool(reference.segments)
    dropped = unconfirmed_kinds(event_hits(reference, sp)) if applies else ()  # type: ignore[arg-type]
    return replace(params, segmentation=replace(sp, dropped_events=dropped))


def confirms(params: IdentifyParams) -> bool:
    """Whether :func:`confirm_events` reads the reference with ``params``: prototype mode,
    ``jaw_events="confirmed"`` and ``anchors="jaw-only"``."""
    return (params.mode == "prototype" and params.jaw_events == "confirmed"
            and params.segmentation.anchors == "jaw-only")


def dropped_note(params: IdentifyParams) -> str | None:
    """The line ``identify``/``evaluate`` print when :func:`confirm_events` dropped kinds, else None."""
    kinds = params.segmentation.dropped_events
    if not kinds:
        return None
    return (f"jaw events that cut nothing: {', '.join(kinds)} (the reference execution has at least "
            f"{MIN_EVENTS} of each kind, none within {params.segmentation.min_spacing_s / 2:g} s of one of its boundaries; "
            "jaw_events='all' cuts at every one)")
