"""Figures of the skills page, as PNG data URLs: a strip plot per metric, per-action summaries and
the executions' action timelines."""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from ringseg.report.figures import TITLE_Y
from ringseg.report.html import ACTION_COLOURS, _plt, _png
from ringseg.skills.catalogue import label_with_unit
from ringseg.skills.measure import Skills

#: Colours of the executions (matplotlib's tab10), in order.
EXECUTION_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                     "#bcbd22", "#17becf")
_BOX = {"widths": 0.5, "showfliers": False, "medianprops": {"color": "black"}}
#: Group markers (twin operators, JIGSAWS skill levels), others cycle through the rest.
_GROUP_MARKERS = {"expert": "^", "E": "^", "intermediate": "s", "I": "s", "novice": "o", "N": "o"}


def execution_colour(i: int) -> str:
    """The colour of execution ``i``."""
    return EXECUTION_COLOURS[i % len(EXECUTION_COLOURS)]


def _jitter(n: int) -> np.ndarray:
    """Deterministic horizontal offsets in [-0.15, 0.15] for n points."""
    return np.linspace(-0.15, 0.15, n) if n > 1 else np.zeros(n)


def strip_figure(key: str, executions: Sequence[Skills], reference: Sequence[Skills], leave_one_out: bool) -> str:
    """PNG data URL: one metric, the reference group as a box with its points (grey) beside the
    executions (coloured, marker by group). With ``leave_one_out`` the executions are the group."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(3.4, 2.6))
    ref = np.array([r.metrics[key] for r in reference if key in r.metrics])
    if len(ref) and not leave_one_out:
        ax.boxplot([ref], positions=[0], **_BOX)
        ax.scatter(_jitter(len(ref)), ref, s=12, color="#999999", zorder=3, label="reference")
    x_ex = 0 if leave_one_out else 1
    vals = [(i, e.metrics[key], e) for i, e in enumerate(executions) if key in e.metrics]
    if leave_one_out and len(vals) > 1:
        ax.boxplot([[v for _, v, _ in vals]], positions=[0], **_BOX)
    points = [(x_ex + dx, v, execution_colour(i), _GROUP_MARKERS.get(e.group or "", "D"))
              for (i, v, e), dx in zip(vals, _jitter(len(vals)))]
    for marker, run in itertools.groupby(points, key=lambda p: p[3]):  # one scatter per run of one marker
        x, y, colours, _ = zip(*run)
        ax.scatter(x, y, s=28, color=list(colours), marker=marker, zorder=4, edgecolor="black", linewidth=0.4)
    ax.set_xticks([0] if leave_one_out else [0, 1], ["executions"] if leave_one_out else ["reference", "executions"])
    ax.set_xlim(-0.6, 0.6 if leave_one_out else 1.6)
    ax.set_title(label_with_unit(key), fontsize=8, y=TITLE_Y)
    ax.tick_params(labelsize=7)
    return _png(fig)


def action_figure(metric: str, title: str, executions: Sequence[Skills], reference: Sequence[Skills],
                  actions: Sequence[str], leave_one_out: bool) -> str:
    """PNG data URL: one per-action metric (``count``, ``duration_mean_s`` ...) for every action on
    the x axis: the reference's box (grey, unless ``leave_one_out``) and each execution's value."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(max(4.0, 0.55 * len(actions) + 1.5), 2.8))
    group = executions if leave_one_out else reference
    keys = [f"action.{a}.{metric}" for a in actions]
    refs = {j: [r.metrics[key] for r in group if key in r.metrics] for j, key in enumerate(keys)}
    boxes = {j: ref for j, ref in refs.items() if len(ref) > 1}
    if boxes:  # every box in one call
        ax.boxplot(list(boxes.values()), positions=list(boxes), **_BOX)
    for j, key in enumerate(keys):
        vals = [(i, e.metrics[key]) for i, e in enumerate(executions) if key in e.metrics]
        if vals:
            ax.scatter(j + _jitter(len(vals)), [v for _, v in vals], s=16, color=[execution_colour(i) for i, _ in vals],
                       zorder=4, edgecolor="black", linewidth=0.3)
    ax.set_xticks(range(len(actions)), list(actions), rotation=45, ha="right", fontsize=7)
    ax.set_xlim(-0.7, len(actions) - 0.3)
    ax.set_title(title + ("" if leave_one_out else " (boxes: reference)"), fontsize=8, y=TITLE_Y)
    ax.tick_params(labelsize=7)
    return _png(fig)


def action_colours(actions: Sequence[str]) -> dict[str, str]:
    """Colour per action: the report's for ring-transfer actions, matplotlib's tab20 for the others."""
    plt = _plt()
    cmap = plt.get_cmap("tab20")
    others = [a for a in actions if a not in ACTION_COLOURS]
    out = {a: ACTION_COLOURS[a] for a in actions if a in ACTION_COLOURS}
    for k, a in enumerate(others):
        r, g, b, _ = cmap(k % 20)
        out[a] = f"#{int(255 * r):02x}{int(255 * g):02x}{int(255 * b):02x}"
    return out


def timeline_figure(executions: Sequence[Skills], actions: Sequence[str]) -> str:
    """PNG data URL: a row per execution (two for executions whose actions are per arm), each action
    a bar coloured by its name, time from the execution's start."""
    plt = _plt()
    colours = action_colours(actions)
    rows = []
    for e in executions:
        arms = sorted({s.arm for s in e.segments})
        for arm in (arms if len(arms) > 1 else arms[:1] or [""]):
            rows.append((e, arm, f"{e.name}" + (f" {arm}" if len(arms) > 1 else "")))
    fig, ax = plt.subplots(figsize=(11, 0.8 + 0.28 * len(rows)))
    for k, (e, arm, _) in enumerate(rows):
        segs = [s for s in e.segments if s.arm == arm] if arm else list(e.segments)
        ax.broken_barh([(s.start - e.start_s, s.duration) for s in segs], (k - 0.4, 0.8),
                       facecolors=[colours.get(s.action, "#cccccc") for s in segs], edgecolor="white", linewidth=0.3)
    ax.set_yticks(range(len(rows)), [r[2] for r in rows], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("time from the execution's start (s)")
    handles = [plt.Rectangle((0, 0), 1, 1, color=colours[a]) for a in actions]
    if handles:
        ax.legend(handles, list(actions), ncol=min(8, len(actions)), fontsize=7, loc="lower center",
                  bbox_to_anchor=(0.5, 1.0), frameon=False)
    return _png(fig)
