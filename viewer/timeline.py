"""Timeline bands, labels at a time, misclassified/missed marks, the action gallery and ring statuses.

Pure Python over :class:`ringseg.core.model.Segment`; the page draws what this module returns.

Rules (see docs/viewer.md):

* an identified segment is ``misclassified`` when the true action that overlaps it longest on the
  same arm differs from its action, ``unmatched`` when no true segment of that arm overlaps it;
* a true segment is ``missed`` when no identified segment of the same arm and action overlaps it;
* everything else is ``ok``. Without true labels every identified segment is ``ok``.
* Label-free groups (an unsupervised result: ``group N``) have no action name to compare with the
  true ones: when the identified segments are groups nothing is judged (every status is ``ok``).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from ringseg.core.colours import ACTION_COLORS, OTHER_COLOR, group_color
from ringseg.core.model import ACTIONS, Segment, peg_color

#: The label an arm shows when no segment covers the time.
NO_LABEL = "none"
_GROUP = re.compile(r"^group (\d+)$")


def group_label(group: int) -> str:
    """The label of label-free group number ``group`` (``"group 3"``)."""
    return f"group {int(group)}"


def is_group(action: str) -> bool:
    """Whether ``action`` is a label-free group's label (:func:`group_label`)."""
    return _GROUP.match(action) is not None


def _class_order(names: Iterable[str], groups_first: bool = False) -> list[str]:
    """``ACTIONS`` (in their order), then other ids sorted, then label-free groups by number (with
    ``groups_first``, the groups before the rest)."""
    names = set(names)
    groups = sorted((a for a in names if is_group(a)), key=lambda a: int(a.split()[1]))
    named = [a for a in ACTIONS if a in names] + sorted(names - set(ACTIONS) - set(groups))
    return groups + named if groups_first else named + groups


def class_color(action: str) -> str:
    """The colour of an action class or a label-free group (:mod:`ringseg.core.colours`)."""
    return group_color(action) if is_group(action) else ACTION_COLORS.get(action, OTHER_COLOR)


def ring_status_text(color: str, status: str) -> str:
    """A ring's twin status as a phrase: ``peg:grey2`` -> ``red ring on grey peg 2``, ``peg:red`` -> ``red
    ring on red peg``, ``held:PSM1`` -> ``red ring held by PSM1``, ``falling``, ``base`` -> on the board."""
    kind, _, what = status.partition(":")
    ring = f"{color} ring"
    if kind == "peg" and what:
        number = what[len(peg_color(what)):]
        return f"{ring} on {peg_color(what)} peg" + (f" {number}" if number else "")
    if kind == "held" and what:
        return f"{ring} held by {what}"
    return {"falling": f"{ring} falling", "base": f"{ring} on the board"}.get(status, f"{ring}: {status}")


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
    ``judged``: whether identified segments were compared with true ones (both given, and the identified
    ones are actions, not label-free groups). ``legend``: ``[{"title", "keys": [class, ...]}]``, the
    classes the bands use (all six actions and any other class drawn, when there are no groups; none
    without segments).
    Segment dicts carry start, end (s), action, object, color and status, and ``note`` where ``notes``
    (``(arm, start, end) -> text``, identified segments) has one.
    """
    groups = _class_order({s.action for s in identified or () if is_group(s.action)})
    judged = identified is not None and truth is not None and not groups
    ident_truth, truth_ident = (truth, identified) if judged else (None, None)
    bands: list[dict[str, Any]] = []
    for arm in arms:
        if identified is not None:
            bands.append({"arm": arm, "kind": "identified",
                          "segments": _band(identified, arm, lambda s: identified_status(s, ident_truth), notes)})
        if truth is not None:
            bands.append({"arm": arm, "kind": "true",
                          "segments": _band(truth, arm, lambda s: true_status(s, truth_ident))})
    counts: dict[str, int] = {}
    for b in bands:
        for seg in b["segments"]:
            key = f"{b['kind']}:{seg['status']}"
            counts[key] = counts.get(key, 0) + 1
    used = {s.action for s in (identified or ())} | {s.action for s in (truth or ())}
    colors = {a: class_color(a) for a in _class_order(set(ACTIONS) | used)}
    actions = _class_order(used - set(groups)) if groups else (list(colors) if used else [])
    legend = ([{"title": "label-free groups", "keys": groups}] if groups else []) + (
        [{"title": "true actions" if groups else "actions", "keys": actions}] if actions else [])
    return {"arms": list(arms), "bands": bands, "colors": colors, "no_label": NO_LABEL, "counts": counts,
            "judged": judged, "groups": groups, "legend": legend}


def build_gallery(identified: Sequence[Segment] | None, truth: Sequence[Segment] | None) -> list[dict[str, Any]]:
    """Per class (label-free groups by number, then ``ACTIONS`` order, then any other id), its instances
    sorted by start (statuses as in :func:`build_timeline`: not judged for groups).

    Each entry: ``{"action", "instances": [{"kind", "arm", "start", "end", "status"}]}``.
    """
    by_action: dict[str, list[dict[str, Any]]] = {}
    judged = not any(is_group(s.action) for s in identified or ())
    ident_truth, truth_ident = (truth, identified) if judged else (None, None)
    for kind, segs, status in (("identified", identified, lambda s: identified_status(s, ident_truth)),
                               ("true", truth, lambda s: true_status(s, truth_ident))):
        for s in segs or ():
            by_action.setdefault(s.action, []).append(
                {"kind": kind, "arm": s.arm, "start": s.start, "end": s.end, "status": status(s)})
    order = _class_order(by_action, groups_first=True)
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
