"""What ``ringseg info`` says about a trace: a JSON-able dict and its text form."""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

from ringseg.core.model import Trace

FORMAT_NAMES = {"ros1": "ROS 1 bag", "ros2-sqlite3": "ROS 2 bag (sqlite3)", "ros2-mcap": "ROS 2 bag (mcap)",
                "mcap": "MCAP file (ROS 2)", "csv": "CSV trace", "jigsaws": "JIGSAWS trial",
                "table": "kinematics table", "memory": "in memory"}


def _mean_rate(n: int, duration: float) -> float:
    return round((n - 1) / duration, 3) if n > 1 and duration > 0 else 0.0


def describe(trace: Trace) -> dict[str, Any]:
    """A JSON-able description: arms, topics, rates, gaps, cameras, labels, what identification lacks.

    ``arms`` maps each arm to ``{"samples", "duration_s", "rate_hz", "joint_names", "has_jaw", "has_cartesian"}``
    (``has_cartesian``: a tool pose in the base or the RCM frame); rates are mean rates in Hz.
    """
    src = trace.source
    n, dur = len(trace.time), trace.duration
    used_by = {t: role for role, t in src.used_topics.items()}
    used_by.update({s.topic: f"camera ({s.kind})" for s in trace.cameras})
    arms = {name: {"samples": n, "duration_s": round(dur, 6), "rate_hz": _mean_rate(n, dur),
                   "joint_names": list(a.joint_names_recorded), "has_jaw": a.has_jaw,
                   "has_cartesian": a.pose_arrays() is not None}
            for name, a in trace.arms.items()}
    topics = [{"topic": t, "type": ty, "count": c, "rate_hz": src.rates_hz.get(t), "used_as": used_by.get(t)}
              for t, (ty, c) in sorted(src.topics.items())]
    cameras = [{"topic": s.topic, "type": s.msgtype, "kind": s.kind, "encoding": s.encoding, "count": len(s.times),
                "rate_hz": src.rates_hz.get(s.topic), "first_s": round(float(s.times[0]), 6),
                "last_s": round(float(s.times[-1]), 6)} for s in trace.cameras]
    labels = None
    if trace.segments is not None:
        labels = {"count": len(trace.segments), "actions": dict(Counter(s.action for s in trace.segments)),
                  "arms": sorted({s.arm for s in trace.segments}),
                  "span_s": [round(min((s.start for s in trace.segments), default=0.0), 6),
                             round(max((s.end for s in trace.segments), default=0.0), 6)]}
    return {
        "path": src.path, "format": src.format, "dvrk_version": src.dvrk_version,
        "samples": n, "start_s": round(float(trace.time[0]), 6) if n else 0.0, "duration_s": round(dur, 6),
        "rate_hz": _mean_rate(n, dur), "arms": arms, "topics": topics, "used_topics": dict(src.used_topics),
        "pairing": {"tolerance_s": src.pairing_tolerance_s, "max_offset_s": round(src.pairing_max_offset_s, 9)},
        "gaps": [{"topic": t, "start_s": round(s, 6), "length_s": round(g, 6)} for t, s, g in src.gaps],
        "cameras": cameras, "labels": labels,
        "labels_error": None if src.labels_error is None else ": ".join(src.labels_error), "missing": list(src.missing), "warnings": list(src.warnings),
        "ready_for_identification": not src.missing and len(trace.arms) >= 2,
    }


def _table(rows: list[list[str]], indent: str = "  ") -> list[str]:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return [indent + "  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]


def format_description(d: dict[str, Any]) -> str:
    """The text form of :func:`describe`'s dict, for a terminal."""
    lines = [f"{Path(d['path']).name}  ({FORMAT_NAMES.get(d['format'], d['format'])}"
             + (f", dVRK {d['dvrk_version']}" if d["dvrk_version"] else "") + ")",
             f"  {d['path']}",
             f"  {d['samples']} samples over {d['duration_s']:.2f} s at {d['rate_hz']:.1f} Hz"
             + (f"; topics paired by nearest stamp within {d['pairing']['tolerance_s']} s "
                f"(largest offset {d['pairing']['max_offset_s'] * 1e3:.2f} ms)" if d["used_topics"] else ""),
             "", "arms"]
    for name, a in d["arms"].items():
        have = [f"joints ({', '.join(a['joint_names'])})" if a["joint_names"] else "no joints",
                "jaw" if a["has_jaw"] else "no jaw", "pose" if a["has_cartesian"] else "no pose"]
        lines.append(f"  {name}  {a['samples']} samples, {a['rate_hz']:.1f} Hz: " + ", ".join(have))
    if d["topics"]:
        lines += ["", "topics"]
        rows = [["topic", "type", "count", "Hz", "used as"]]
        rows += [[t["topic"], t["type"], str(t["count"]), f"{t['rate_hz']:.1f}" if t["rate_hz"] else "",
                  t["used_as"] or ""] for t in d["topics"]]
        lines += _table(rows)
    elif d["used_topics"]:
        lines += ["", "columns"] + [f"  {k}: {v}" for k, v in d["used_topics"].items()]
    lines += ["", "cameras" + ("" if d["cameras"] else ": none")]
    if d["cameras"]:
        rows = [[c["topic"], c["kind"], c["encoding"], f"{c['count']} msgs",
                 f"{c['rate_hz']:.1f} Hz" if c["rate_hz"] else "", f"{c['first_s']:.2f}-{c['last_s']:.2f} s"]
                for c in d["cameras"]]
        lines += _table(rows)
    gaps = d["gaps"]
    lines.append("")
    lines.append(f"gaps longer than {d['pairing']['tolerance_s']} s: " + ("none" if not gaps else str(len(gaps))))
    lines += [f"  {g['topic']}: {g['length_s']:.3f} s at {g['start_s']:.3f} s" for g in gaps[:10]]
    if len(gaps) > 10:
        lines.append(f"  ... and {len(gaps) - 10} more (see --json)")
    lab = d["labels"]
    if lab is None and d.get("labels_error"):
        lines.append(f"labels: unreadable, read without them ({d['labels_error']})")
    elif lab is None:
        lines.append("labels: none (no .labels.json beside the recording)")
    else:
        acts = ", ".join(f"{a} {c}" for a, c in lab["actions"].items())
        lines.append(f"labels: {lab['count']} segments ({acts}) over {lab['span_s'][0]:.2f}-{lab['span_s'][1]:.2f} s")
    if d["missing"]:
        lines.append("identification: missing " + "; ".join(d["missing"]))
    else:
        lines.append("identification: ready (both arms with pose and jaw: the 16-feature signature is complete)")
    for w in d["warnings"]:
        lines.append(f"warning: {w}")
    if (sc := d.get("scene_check")) is not None:
        if sc["warning"]:
            lines.append(sc["warning"])
        elif sc["arms"]:
            lines.append(f"scene {sc['scene']}: the tools stay on the board and in the workspace "
                         f"(margin {sc['margin_mm']:.0f} mm)")
    if d.get("note"):
        lines += ["", f"note: {d['note']}"]
    return "\n".join(lines) + "\n"


def describe_trials(folder: str | Path, traces: list[Trace]) -> dict[str, Any]:
    """A JSON-able description of a task folder of trials (JIGSAWS): per trial its samples, duration,
    rate and labels, and the gestures over all trials."""
    trials = [{"trial": Path(t.source.path).stem, "path": t.source.path, "samples": len(t.time),
               "duration_s": round(t.duration, 3), "rate_hz": _mean_rate(len(t.time), t.duration),
               "labels": None if t.segments is None else len(t.segments)} for t in traces]
    gestures = Counter(s.action for t in traces for s in (t.segments or ()))
    return {"path": str(folder), "format": "JIGSAWS task folder", "trials": trials,
            "arms": sorted({a for t in traces for a in t.arms}), "gestures": dict(sorted(gestures.items())),
            "duration_s": round(sum(t.duration for t in traces), 3)}


def format_trials(d: dict[str, Any]) -> str:
    """The text form of :func:`describe_trials`."""
    lines = [f"{Path(d['path']).name}  ({d['format']})", f"  {d['path']}",
             f"  {len(d['trials'])} trials, {d['duration_s']:.1f} s in all; arms {', '.join(d['arms'])}", "", "trials"]
    lines += _table([[t["trial"], f"{t['samples']} samples", f"{t['duration_s']:.2f} s", f"{t['rate_hz']} Hz",
                      "no labels" if t["labels"] is None else f"{t['labels']} labels"] for t in d["trials"]])
    lines += ["", "gestures: " + (", ".join(f"{g} x{n}" for g, n in d["gestures"].items()) or "none")]
    return "\n".join(lines) + "\n"
