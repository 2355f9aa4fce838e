"""Reading the identified segments of one recording from a ``result.json`` (``ringseg identify``'s output).

Format: ``{"mode", "frames", "parameters", "segments": [{"recording", "start", "end", "arms", "action",
"distance", "fluents"}]}`` with times in seconds and ``arms`` a list of arm names. A segment acting with
two arms becomes one :class:`Segment` per arm; a segment with no acting arm (``"arms": []``) still has the
execution's action and is given to every arm of the recording.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ringseg.core.errors import InputFileError
from ringseg.core.model import Segment
from ringseg.io.jsonfile import read_json
from viewer.timeline import group_label


def _same_file(name: str, recording: str | Path) -> bool:
    if name == str(recording):
        return True
    try:
        return Path(name).exists() and Path(name).resolve() == Path(recording).resolve()
    except OSError:
        return False


def matching_names(names: Sequence[str], recording: str | Path, where: str) -> set[str]:
    """The result's recording names that mean ``recording``: the same path (as given or resolved), else
    the same file name when exactly one name has it (two would be ambiguous: :class:`InputFileError`)."""
    same = {n for n in names if _same_file(n, recording)}
    if same:
        return same
    by_name = {n for n in names if Path(n).name == Path(recording).name}
    if len(by_name) > 1:
        raise InputFileError(where, f"several recordings are called {Path(recording).name!r} "
                             f"({', '.join(sorted(by_name))}): pass the recording by the path the result uses")
    return by_name


_GROUP_NAME = re.compile(r"^group(\d+)$")


def result_group(s: dict[str, Any]) -> int | None:
    """The label-free group of a result segment: its ``"group"`` (an int >= 0), else the number of an
    action named ``group<N>`` (a group left unnamed), else None (a named action)."""
    g = s.get("group")
    if isinstance(g, int) and not isinstance(g, bool) and g >= 0:
        return g
    m = _GROUP_NAME.match(str(s.get("action", "")))
    return int(m.group(1)) if m else None


def segment_note(s: dict[str, Any]) -> str:
    """A one-line note of a result segment's ``distance``, ``fluents`` and ``cut`` (the features and
    fluent changes that made its start) for the timeline's tooltips; for a group's segment, the action
    name the group was given for evaluation first."""
    parts = []
    if result_group(s) is not None and not _GROUP_NAME.match(str(s.get("action", ""))):
        parts.append(f"named {s['action']} for evaluation")
    if isinstance(s.get("distance"), (int, float)) and not isinstance(s.get("distance"), bool):
        parts.append(f"distance {float(s['distance']):.3g}")
    if isinstance(s.get("fluents"), list):
        parts.append("fluents: " + (", ".join(str(f) for f in s["fluents"]) or "none"))
    cut = s.get("cut")
    if isinstance(cut, dict) and isinstance(cut.get("features"), list):
        text = "cut by " + (", ".join(str(f) for f in cut["features"]) or "no feature")
        changes = [f"+{a}" for a in cut.get("fluents_gained") or ()] + [f"-{a}" for a in cut.get("fluents_lost") or ()]
        parts.append(text + (f" ({', '.join(changes)})" if changes else ""))
    return "; ".join(parts)


def parse_result(obj: Any, where: str, recording: str | Path,
                 all_arms: Sequence[str] = ("PSM1", "PSM2"), notes: dict | None = None) -> tuple[Segment, ...]:
    """The segments of ``recording`` in a decoded result object, validated field by field.

    ``all_arms``: the arms a segment with an empty ``arms`` list is given to. ``notes``, when given, is
    filled with ``(arm, start, end) -> note`` (:func:`segment_note`).
    """
    if not isinstance(obj, dict) or not isinstance(obj.get("segments"), list):
        raise InputFileError(where, 'expected a JSON object with a "segments" list')
    rows: list[dict[str, Any]] = []
    for i, s in enumerate(obj["segments"]):
        key = f"{where}: segments[{i}]"
        if not isinstance(s, dict):
            raise InputFileError(key, f"expected an object, got {type(s).__name__}")
        rec = s.get("recording")
        if not isinstance(rec, str):
            raise InputFileError(f"{key}.recording", f"expected a recording name, got {rec!r}")
        for k in ("start", "end"):
            v = s.get(k)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputFileError(f"{key}.{k}", f"expected a finite number of seconds, got {v!r}")
        if not s["start"] <= s["end"]:
            raise InputFileError(f"{key}.end", f"expected end >= start, got {s['start']} .. {s['end']}")
        arms = s.get("arms")
        if not isinstance(arms, list) or not all(isinstance(a, str) for a in arms):
            raise InputFileError(f"{key}.arms", f"expected a list of arm names, got {arms!r}")
        action = s.get("action")
        if not isinstance(action, str) or not action:
            raise InputFileError(f"{key}.action", f"expected an action id, got {action!r}")
        g = s.get("group")
        if g is not None and (isinstance(g, bool) or not isinstance(g, int) or g < 0):
            raise InputFileError(f"{key}.group", f"expected a group number >= 0, got {g!r}")
        rows.append(s)
    names = sorted({s["recording"] for s in rows})
    chosen = matching_names(names, recording, where)
    out: list[Segment] = []
    for s in rows:
        if s["recording"] in chosen:
            g = result_group(s)
            action = s["action"] if g is None else group_label(g)
            for a in s["arms"] or all_arms:
                out.append(Segment(float(s["start"]), float(s["end"]), a, action))
                if notes is not None:
                    notes[(a, float(s["start"]), float(s["end"]))] = segment_note(s)
    if not out and names:
        raise InputFileError(where, f"no segment of recording {str(recording)!r} "
                             f"(recordings in the result: {', '.join(names)})")
    return tuple(sorted(out, key=lambda g: (g.start, g.arm)))


def read_result(path: str | Path, recording: str | Path,
                all_arms: Sequence[str] = ("PSM1", "PSM2"), notes: dict | None = None) -> tuple[Segment, ...]:
    """Identified segments of ``recording`` from the result file ``path`` (:class:`InputFileError` if bad)."""
    obj = read_json(path, InputFileError, "result file")
    return parse_result(obj, str(path), recording, all_arms, notes)
