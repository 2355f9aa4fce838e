"""Timeline bands, labels at a time, misclassified/missed marks and the action gallery.

Pure Python over :class:`ringseg.core.model.Segment`; the page draws what this module returns.

Rules (see docs/viewer.md):

* an identified segment is ``misclassified`` when the true action that overlaps it longest on the
  same arm differs from its action, ``unmatched`` when no true segment of that arm overlaps it;
* a true segment is ``missed`` when no identified segment of the same arm and action overlaps it;
* everything else is ``ok``. Without true labels every identified segment is ``ok``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from ringseg.core.colours import ACTION_COLORS, OTHER_COLOR
from ringseg.core.model import ACTIONS, Segment

#: The label an arm shows when no segment covers the time.
NO_LABEL = "none"


def _overlap(a: Segment, b: Segment) -> float:
    return max(0.0, min(a.end, b.end) - max(a.start, b.start))


def identified_status(seg: Segment, truth: Sequence[Segment] | None) -> str:
    """``ok``, ``misclassified`` or ``unmatched`` for one identified segment (see module doc)."""
    if truth is None:
        return "ok"
    best, best_ov = None, 0.0
    for t in truth:
        if t.arm == seg.arm:
            ov = _overlap(seg, t)
            if ov > best_ov:
                best, best_ov = t, ov
    if best is None:
        return "unmatched"
    return "ok" if best.action == seg.action else "misclassified"


def true_status(seg: Segment, identified: Sequence[Segment] | None) -> str:
    """``ok`` or ``missed`` for one true segment (``ok`` when nothing was identified at all)."""
    if identified is None:
        return "ok"
    hit = any(s.arm == seg.arm and s.action == seg.action and _overlap(s, seg) > 0 for s in identified)
    return "ok" if hit else "missed"


def label_at(segments: Iterable[Segment] | None, arm: str, t: float) -> str:
    """The action of ``arm`` at time ``t`` (s): the latest-starting segment covering t, else ``NO_LABEL``."""
    best: Segment | None = None
    for s in segments or ():
        if s.arm == arm and s.start <= t <= s.end and (best is None or s.start >= best.start):
            best = s
    return best.action if best is not None else NO_LABEL


def _band(segments: Sequence[Segment], arm: str, status, notes: Mapping | None = None) -> list[dict[str, Any]]:
    out = []
    for s in sorted((s for s in segments if s.arm == arm), key=lambda s: s.start):
        d = {"start": s.start, "end": s.end, "action": s.action, "object": s.object, "color": s.color,
             "status": status(s)}
        note = (notes or {}).get((s.arm, s.start, s.end))
        if note:
            d["note"] = note
        out.append(d)
    return out


def build_timeline(arms: Sequence[str], identified: Sequence[Segment] | None,
                   truth: Sequence[Segment] | None, notes: Mapping | None = None) -> dict[str, Any]:
    """Bands for the page: ``{"arms": [...], "bands": [{"arm", "kind", "segments": [...]}], "colors"}``.

    ``kind`` is ``identified`` or ``true``; a band is present only when its segments are given.
    ``counts``: ``"<kind>:<status>" -> number of segments`` (e.g. ``"identified:misclassified"``).
    Segment dicts carry start, end (s), action, object, color and status, and ``note`` where ``notes``
    (``(arm, start, end) -> text``, identified segments) has one.
    """
    bands: list[dict[str, Any]] = []
    for arm in arms:
        if identified is not None:
            bands.append({"arm": arm, "kind": "identified",
                          "segments": _band(identified, arm, lambda s: identified_status(s, truth), notes)})
        if truth is not None:
            bands.append({"arm": arm, "kind": "true",
                          "segments": _band(truth, arm, lambda s: true_status(s, identified))})
    counts: dict[str, int] = {}
    for b in bands:
        for seg in b["segments"]:
            key = f"{b['kind']}:{seg['status']}"
            counts[key] = counts.get(key, 0) + 1
    used = {s.action for s in (identified or ())} | {s.action for s in (truth or ())}
    colors = {a: ACTION_COLORS.get(a, OTHER_COLOR) for a in list(ACTIONS) + sorted(used - set(ACTIONS))}
    return {"arms": list(arms), "bands": bands, "colors": colors, "no_label": NO_LABEL, "counts": counts}


def build_gallery(identified: Sequence[Segment] | None, truth: Sequence[Segment] | None) -> list[dict[str, Any]]:
    """Per action class (``ACTIONS`` order, then any other id), its instances sorted by start.

    Each entry: ``{"action", "instances": [{"kind", "arm", "start", "end", "status"}]}``.
    """
    by_action: dict[str, list[dict[str, Any]]] = {}
    for kind, segs, status in (("identified", identified, lambda s: identified_status(s, truth)),
                               ("true", truth, lambda s: true_status(s, identified))):
        for s in segs or ():
            by_action.setdefault(s.action, []).append(
                {"kind": kind, "arm": s.arm, "start": s.start, "end": s.end, "status": status(s)})
    order = [a for a in ACTIONS if a in by_action] + sorted(set(by_action) - set(ACTIONS))
    return [{"action": a, "instances": sorted(by_action[a], key=lambda d: (d["start"], d["kind"], d["arm"]))}
            for a in order]


def arms_in(segments_lists: Iterable[Sequence[Segment] | None], present: Iterable[str] = ()) -> list[str]:
    """Arm names to draw bands for: the arms given plus any named by a segment, sorted."""
    names = set(present)
    for segs in segments_lists:
        names.update(s.arm for s in segs or ())
    return sorted(names)


def labels_at(segments: Sequence[Segment] | None, arms: Sequence[str], t: float) -> Mapping[str, str]:
    """``{arm: action at t}`` for each arm (``NO_LABEL`` where no segment covers t)."""
    return {arm: label_at(segments, arm, t) for arm in arms}
