"""One execution's skill metrics: completion time, per-tool motion, two-tool coordination, per action.

Every metric is a finite number or a named gap (``Skills.gaps``: key -> why it cannot be computed),
never NaN. Metric keys: ``completion_time_s``; ``<tool>.<metric>`` for each tool (an arm with
positions: ``PSM1.path_length_mm`` ...); ``bimanual.both_moving``, ``bimanual.handovers``;
``action.<action>.<metric>`` per action. :mod:`ringseg.skills.catalogue` names and explains them;
``docs/skills.md`` defines them.

The moves of a tool are the segments it acts in: a segment whose ``arm`` is the tool, or ``"both"``
(JIGSAWS gestures, and result.json segments in which both arms act).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ringseg.core.model import Segment, Trace
from ringseg.skills import bimanual, motion
from ringseg.skills.errors import MetricError

BOTH = "both"
#: Per-tool metric names (keys ``<tool>.<name>``), in display order.
TOOL_METRICS: tuple[str, ...] = ("path_length_mm", "mean_speed_mm_s", "peak_speed_mm_s", "economy", "ldlj",
                                 "idle_s", "jaw_cycles")
#: Per-action metric names (keys ``action.<action>.<name>``), in display order.
ACTION_METRICS: tuple[str, ...] = ("count", "duration_mean_s", "duration_sd_s", "path_mm")


@dataclass(frozen=True)
class Execution:
    """An execution to measure.

    Attributes:
        name: shown in the report (a path, a JIGSAWS trial id).
        trace: the kinematics.
        segments: its actions, or None when no source gives them.
        action_source: where ``segments`` come from, said in the output (``"labels"``,
            ``"result.json"``, ``"JIGSAWS transcription"``, ``"none"``).
        group: what the input says of its operator (twin: ``expert`` ...; JIGSAWS: ``N``/``I``/``E``), or None.
        common_frame: the tools' positions are in one frame (tip-to-tip distances mean something).
    """

    name: str
    trace: Trace
    segments: tuple[Segment, ...] | None = None
    action_source: str = "none"
    group: str | None = None
    common_frame: bool = False


@dataclass(frozen=True)
class Skills:
    """The measured metrics of one execution.

    Attributes:
        name, group, action_source: from the :class:`Execution`.
        tools: the tools measured (arms with positions), in trace order.
        metrics: key -> finite value (units in the key; see the module docstring).
        gaps: key -> why that metric has no value.
        segments: the actions used (for the timeline), empty without a source.
        start_s: the trace's first stamp (s).
        actions: the action names reported (its vocabulary).
    """

    name: str
    group: str | None
    action_source: str
    tools: tuple[str, ...]
    metrics: dict[str, float]
    gaps: dict[str, str]
    segments: tuple[Segment, ...] = ()
    start_s: float = 0.0
    actions: tuple[str, ...] = ()

    def gap(self, key: str) -> str:
        """Why ``key`` has no value here (also for keys this execution never had)."""
        if key in self.gaps:
            return self.gaps[key]
        head = key.split(".")[0]
        if key.startswith("action."):
            return f"no action source ({self.action_source})" if self.action_source == "none" else "no such action here"
        if head not in ("completion_time_s", "bimanual") and head not in self.tools:
            return f"no tool {head} in this execution"
        return "not measured"


@dataclass
class _Tool:
    name: str
    positions: np.ndarray  # (n, 3) low-passed, m
    speed: np.ndarray  # (n,) m/s
    velocity: np.ndarray
    jerk: np.ndarray
    closed: np.ndarray | None  # (n,) jaw closed, or None without a jaw


def span(time: np.ndarray, seg: Segment) -> slice | None:
    """The samples of ``time`` (s) inside ``seg`` (inclusive), or None when fewer than 2."""
    i0 = int(np.searchsorted(time, seg.start, side="left"))
    i1 = int(np.searchsorted(time, seg.end, side="right"))
    return slice(i0, i1) if i1 - i0 >= 2 else None


def acting_tools(seg: Segment, tools: Sequence[str]) -> tuple[str, ...]:
    """The tools that act in ``seg``: its arm, or every tool for ``"both"``."""
    if seg.arm == BOTH:
        return tuple(tools)
    return (seg.arm,) if seg.arm in tools else ()


def _tools(trace: Trace, gaps: dict[str, str]) -> dict[str, _Tool]:
    out = {}
    for name, arm in trace.arms.items():
        pose = arm.pose_arrays()
        if pose is None:
            continue
        try:
            p = motion.lowpass(trace.time, pose[0])
        except MetricError as exc:
            for m in TOOL_METRICS:
                gaps[f"{name}.{m}"] = exc.what
            continue
        v = motion.velocity(trace.time, p)
        jerk = np.gradient(np.gradient(v, trace.time, axis=0), trace.time, axis=0)
        closed = motion.jaw_closed(arm.jaw) if arm.jaw is not None else None
        out[name] = _Tool(name, p, np.linalg.norm(v, axis=1), v, jerk, closed)
    return out


def _tool_metrics(time: np.ndarray, tool: _Tool, moves: Sequence[slice], metrics: dict, gaps: dict) -> None:
    k = tool.name
    duration = float(time[-1] - time[0])
    path = motion.path_length(tool.positions)
    metrics[f"{k}.path_length_mm"] = 1000.0 * path
    metrics[f"{k}.mean_speed_mm_s"] = 1000.0 * path / duration
    metrics[f"{k}.peak_speed_mm_s"] = 1000.0 * float(tool.speed.max())
    if tool.closed is None:
        gaps[f"{k}.jaw_cycles"] = "no jaw angle in the recording"
    else:
        metrics[f"{k}.jaw_cycles"] = float(len(motion.closings(tool.closed)))
    # a move in which the tool stays still (a release, the other tool's action) has no path to judge
    moving = [sl for sl in moves if tool.speed[sl].max() >= motion.STILL_MPS]
    if not moving:
        why = (f"the tool never reaches {1000 * motion.STILL_MPS:g} mm/s in its moves" if moves
               else "no segments in which this tool acts")
        gaps[f"{k}.economy"] = gaps[f"{k}.ldlj"] = why
        return
    paths = [motion.path_length(tool.positions[sl]) for sl in moving]
    chords = [float(np.linalg.norm(tool.positions[sl][-1] - tool.positions[sl][0])) for sl in moving]
    try:
        metrics[f"{k}.economy"] = motion.economy_of_motion(np.array(paths), np.array(chords))
    except MetricError as exc:
        gaps[f"{k}.economy"] = exc.what
    ldlj = []
    for sl in moving:
        try:
            ldlj.append(motion.log_dimensionless_jerk(time[sl], tool.velocity[sl], tool.jerk[sl]))
        except MetricError:
            continue  # fewer than 5 samples, or no jerk at all
    if ldlj:
        metrics[f"{k}.ldlj"] = float(np.mean(ldlj))
    else:
        gaps[f"{k}.ldlj"] = "no move long enough (5 samples) with jerk to measure"


def _bimanual(time: np.ndarray, pair: list[_Tool], common_frame: bool, metrics: dict, gaps: dict) -> None:
    keys = ("bimanual.both_moving", "bimanual.handovers") + tuple(f"{t.name}.idle_s" for t in pair)
    if len(pair) != 2:
        for key in keys:
            gaps[key] = "needs two tools"
        return
    speeds = np.stack([t.speed for t in pair], axis=1)
    moving = speeds >= motion.STILL_MPS
    for slot, t in enumerate(pair):
        metrics[f"{t.name}.idle_s"] = bimanual.idle_time(time, moving[:, slot], moving[:, 1 - slot])
    if moving.any():
        metrics["bimanual.both_moving"] = bimanual.both_moving(time, speeds, motion.STILL_MPS)
    else:
        gaps["bimanual.both_moving"] = "neither tool moves"
    if pair[0].closed is None or pair[1].closed is None:
        gaps["bimanual.handovers"] = "needs both jaw angles"
    elif not common_frame:
        gaps["bimanual.handovers"] = "the tools' positions are not known to share one frame"
    else:
        found = bimanual.handovers((pair[0].closed, pair[1].closed), (pair[0].positions, pair[1].positions))
        metrics["bimanual.handovers"] = float(len(found))


def _action_metrics(time: np.ndarray, segments: Sequence[Segment], tools: dict[str, _Tool],
                    vocabulary: Sequence[str], metrics: dict, gaps: dict) -> None:
    for action in vocabulary:
        segs = [s for s in segments if s.action == action]
        key = f"action.{action}."
        metrics[key + "count"] = float(len(segs))
        if not segs:
            for m in ACTION_METRICS[1:]:
                gaps[key + m] = "no such action here"
            continue
        durations = np.array([s.duration for s in segs])
        metrics[key + "duration_mean_s"] = float(durations.mean())
        if len(segs) > 1:
            metrics[key + "duration_sd_s"] = float(durations.std(ddof=1))
        else:
            gaps[key + "duration_sd_s"] = "one occurrence: no spread"
        paths = []
        for s in segs:
            sl = span(time, s)
            acting = [tools[t] for t in acting_tools(s, list(tools)) if t in tools]
            if sl is not None and acting:
                paths.append(sum(motion.path_length(t.positions[sl]) for t in acting))
        if paths:
            metrics[key + "path_mm"] = 1000.0 * float(np.mean(paths))
        else:
            gaps[key + "path_mm"] = "no tool positions inside its segments"


def measure(ex: Execution, vocabulary: Sequence[str] | None = None) -> Skills:
    """Every metric of ``ex``; ``vocabulary``: the action names to report (default: those in its
    segments), so that executions compared together share keys (an absent action counts 0)."""
    trace = ex.trace
    time = np.asarray(trace.time, dtype=float)
    metrics: dict[str, float] = {}
    gaps: dict[str, str] = {}
    segments = tuple(ex.segments or ())
    names = tuple(vocabulary) if vocabulary is not None else tuple(sorted({s.action for s in segments}))
    if len(time) < 2 or not time[-1] > time[0]:
        why = f"{len(time)} sample(s): no duration"
        gaps = {"completion_time_s": why, **{f"{a}.{m}": why for a in trace.arms for m in TOOL_METRICS}}
        return Skills(ex.name, ex.group, ex.action_source, tuple(trace.arms), {}, gaps, segments,
                      float(time[0]) if len(time) else 0.0, names)
    metrics["completion_time_s"] = float(time[-1] - time[0])
    tools = _tools(trace, gaps)
    for tool in tools.values():
        moves = [sl for s in segments if tool.name in acting_tools(s, list(tools)) and (sl := span(time, s)) is not None]
        _tool_metrics(time, tool, moves, metrics, gaps)
    slots = [a for a in trace.default_slots() if a in tools]
    _bimanual(time, [tools[a] for a in slots] if len(slots) == 2 else list(tools.values()), ex.common_frame,
              metrics, gaps)
    if ex.segments is None:
        gaps["actions"] = "no labels, transcription or --result for this execution"
    else:
        _action_metrics(time, segments, tools, names, metrics, gaps)
    bad = [k for k, v in metrics.items() if not np.isfinite(v)]
    for k in bad:
        gaps[k] = "not finite"
        del metrics[k]
    return Skills(ex.name, ex.group, ex.action_source, tuple(tools), metrics, gaps, segments,
                  float(time[0]), names)


def measure_all(executions: Sequence[Execution], on_each=None, map_=None) -> list[Skills]:
    """:func:`measure` every execution with one shared action vocabulary (every action name in
    their segments, sorted), so that they compare key for key. ``on_each(i)`` is called after each;
    or ``map_(fn, executions, names) -> results`` measures them (:func:`ringseg.batch.mapper`)."""
    vocabulary = sorted({s.action for e in executions for s in (e.segments or ())})
    if map_ is not None:
        return map_(functools.partial(measure, vocabulary=vocabulary), executions, [e.name for e in executions])
    out = []
    for i, e in enumerate(executions):
        out.append(measure(e, vocabulary))
        if on_each is not None:
            on_each(i)
    return out
