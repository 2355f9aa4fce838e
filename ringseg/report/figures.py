"""The report's figures, each a PNG data URL (matplotlib, Agg), legends outside the data.

* :func:`strip_figure`: one execution's true actions above the identified ones on one time axis;
* :func:`signature_figure`: the kinematic signature per arm, one panel per kind (position,
  orientation, jaw), with true / found / filtered changepoints in colours no data line uses;
* :func:`confusion_figure`, :func:`perception_figure`.
"""

from __future__ import annotations

import base64
import io
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ringseg.core.colours import ACTION_COLORS, OTHER_COLOR, group_color

#: A segment of a strip row: (start s, end s, action or group name).
Span = tuple[float, float, str]

#: Kinds of signature columns: panel title -> column suffixes, in panel order.
KINDS: dict[str, tuple[str, ...]] = {"position": ("x", "y", "z"), "orientation": ("qx", "qy", "qz", "qw"),
                                     "jaw": ("jaw",)}
#: Data line colours within a panel (none is a changepoint colour).
LINE_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd")
#: Changepoint styles: (legend text, colour, line style, width).
CHANGEPOINTS = {"true": ("true changepoint", "#000000", "-", 1.6),
                "found": ("found changepoint", "#d62728", "-", 1.1),
                "filtered": ("removed by the fluent filter", "#8c8c8c", "--", 1.0)}
#: Height of every title (axes fraction): the axes' top edge, where matplotlib's automatic placement
#: puts it when nothing (ticks, labels) is drawn above the axes, as in every figure here. Given, the
#: placement's measuring of every tick label at each layout pass is skipped.
TITLE_Y = 1.0
#: Resolution of the report's figures (dots per inch).
DPI = 90


@dataclass(frozen=True)
class StripRow:
    """One row of an action strip.

    Attributes:
        name: row title, e.g. ``"true"`` or ``"prototype"``.
        spans: the row's segments.
        kind: ``"truth"`` (true actions), ``"actions"`` (identified actions) or ``"groups"``
            (label-free groups, coloured apart from actions).
        misclassified: per span, True when its true action differs (drawn hatched); () for none.
    """

    name: str
    spans: Sequence[Span]
    kind: str = "actions"
    misclassified: Sequence[bool] = ()


def _plt():
    """matplotlib.pyplot on the Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _png(fig) -> str:
    """The figure as a PNG data URL, cropped to what it draws plus ``savefig.pad_inches`` (what
    ``bbox_inches="tight"`` gives; the bounds measured once, at :data:`DPI`, without the extra
    layout pass of a drawing with rendering off; for a figure without a layout engine, as every figure
    here). The figure is closed."""
    import matplotlib

    dpi = fig.dpi
    fig.set_dpi(DPI)
    try:
        bbox = fig.get_tightbbox(fig.canvas.get_renderer())
    finally:
        fig.set_dpi(dpi)
    pad = matplotlib.rcParams["savefig.pad_inches"]
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, bbox_inches=bbox.padded(pad, pad))
    _plt().close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _tight_layout(fig) -> None:
    """``fig.tight_layout()`` with one measuring of the axes instead of two: the target rectangle is
    the whole figure, where matplotlib's second pass (fitting into a given rectangle) re-measures
    every axes to find the same subplot parameters; and no layout engine is left on the figure for
    ``savefig`` to lay out again."""
    from matplotlib.layout_engine import TightLayoutEngine

    TightLayoutEngine(rect=None).execute(fig)


def _strip_row(ax, y: float, row: StripRow) -> None:
    """Draw one row's spans at height ``y`` (hatched where misclassified): a rectangle per span, 0.8
    high, added without updating the data limits (the strip sets its limits itself)."""
    from matplotlib.patches import Rectangle

    wrong = list(row.misclassified) or [False] * len(row.spans)
    for (s, e, lab), bad in zip(row.spans, wrong):
        color = group_color(lab) if row.kind == "groups" else ACTION_COLORS.get(lab, OTHER_COLOR)
        ax.add_artist(Rectangle((s, y - 0.4), e - s, 0.8, facecolor=color, edgecolor="black" if bad else "white",
                                linewidth=1.2 if bad else 0.4, hatch="///" if bad else None))


def _strip_legends(ax, rows: Sequence[StripRow]):
    """Legends right of the strip: the actions present (and the misclassified mark), then the groups."""
    from matplotlib.patches import Patch

    actions = {lab for r in rows if r.kind != "groups" for _, _, lab in r.spans}
    handles = [Patch(color=ACTION_COLORS[a], label=a) for a in ACTION_COLORS if a in actions]
    handles += [Patch(color=OTHER_COLOR, label=a) for a in sorted(actions - set(ACTION_COLORS))]
    if any(any(r.misclassified) for r in rows):
        handles.append(Patch(facecolor="white", edgecolor="black", hatch="///", label="misclassified"))
    first = ax.legend(handles=handles, title="actions", fontsize=7, title_fontsize=7, frameon=False,
                      loc="upper left", bbox_to_anchor=(1.01, 1.05))
    groups = sorted({lab for r in rows if r.kind == "groups" for _, _, lab in r.spans},
                    key=lambda g: (len(g), g))
    if groups:
        ax.add_artist(first)
        ax.legend(handles=[Patch(color=group_color(g), label=g) for g in groups], title="groups (no labels)",
                  fontsize=7, title_fontsize=7, frameon=False, loc="upper left", bbox_to_anchor=(1.16, 1.05))


def strip_figure(rows: Sequence[StripRow], t0: float, t1: float, title: str = "") -> str:
    """PNG data URL: one horizontal band per row (top first) over [t0, t1] seconds."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(11, 0.45 * len(rows) + 0.9))
    for i, row in enumerate(rows):
        _strip_row(ax, len(rows) - 1 - i, row)
    ax.set_yticks(range(len(rows)), [r.name for r in reversed(rows)], fontsize=8)
    ax.set_ylim(-0.6, len(rows) - 0.4)
    ax.set_xlim(t0, t1)
    ax.set_xlabel("time (s)", fontsize=8)
    ax.tick_params(axis="x", labelsize=7)
    for side in ("top", "right", "left"):
        ax.spines[side].set_visible(False)
    if title:
        ax.set_title(title, fontsize=9, loc="left", y=TITLE_Y)
    _strip_legends(ax, rows)
    return _png(fig)


def _arm_kind_columns(feature_names: Sequence[str]) -> dict[str, dict[str, list[int]]]:
    """arm -> kind -> column indices, from names like ``PSM1_qx`` (arms in column order)."""
    out: dict[str, dict[str, list[int]]] = {}
    for j, name in enumerate(feature_names):
        arm, _, suffix = name.rpartition("_")
        kind = next((k for k, sfx in KINDS.items() if suffix in sfx), None)
        if kind is not None:
            out.setdefault(arm or "arm", {k: [] for k in KINDS})[kind].append(j)
    if not out:
        raise ValueError(f"no signature columns named ARM_x ... ARM_jaw in {list(feature_names)[:4]}...")
    return out


def _changepoints(ax, true: Sequence[float], found: Sequence[float], filtered: Sequence[float]) -> None:
    """Vertical lines of the three changepoint kinds (styles in :data:`CHANGEPOINTS`), each kind one
    collection of full-height lines (x in seconds, y over the axes' height, like ``axvline``)."""
    from matplotlib.collections import LineCollection

    for key, times in (("true", true), ("found", found), ("filtered", filtered)):
        if len(times) == 0:
            continue
        _, color, ls, lw = CHANGEPOINTS[key]
        segments = [((t, 0.0), (t, 1.0)) for t in times]
        ax.add_collection(LineCollection(segments, colors=color, linestyles=ls, linewidths=lw,
                                         alpha=0.75 if key == "true" else 0.9, zorder=0.5,
                                         transform=ax.get_xaxis_transform()), autolim=False)


def signature_figure(ex) -> str:
    """PNG data URL of an :class:`~ringseg.report.html.ExecutionFigure`'s signature: a row per arm, a
    panel per kind (position, orientation, jaw), changepoints in every panel, legends outside."""
    from matplotlib.lines import Line2D

    plt = _plt()
    groups = _arm_kind_columns(ex.feature_names)
    fig, axes = plt.subplots(len(groups), len(KINDS), figsize=(12, 1.9 * len(groups) + 0.9), squeeze=False,
                             sharex=True, gridspec_kw={"width_ratios": (1.1, 1.1, 0.8)})
    for r, (arm, kinds) in enumerate(groups.items()):
        for c, (kind, cols) in enumerate(kinds.items()):
            ax = axes[r, c]
            for j, color in zip(cols, LINE_COLORS):
                if np.isfinite(ex.signature[:, j]).any():
                    ax.plot(ex.time, ex.signature[:, j], lw=0.9, color=color,
                            label=ex.feature_names[j].rpartition("_")[2])
            _changepoints(ax, ex.true_changepoints, ex.found_changepoints, ex.filtered_changepoints)
            ax.set_xlim(ex.time[0], ex.time[-1])
            ax.tick_params(labelsize=7)
            ax.set_title(f"{arm} {kind}", fontsize=8, loc="left", y=TITLE_Y)
            if c == 0:
                ax.set_ylabel("normalised", fontsize=7)
            if r == len(groups) - 1:
                ax.set_xlabel("time (s)", fontsize=7)
                ax.legend(fontsize=7, ncol=4, frameon=False, loc="upper center", bbox_to_anchor=(0.5, -0.32))
    handles = [Line2D([], [], color=color, ls=ls, lw=lw + 0.4, label=text) for text, color, ls, lw in CHANGEPOINTS.values()]
    fig.legend(handles=handles, ncol=3, fontsize=8, frameon=False, loc="lower center", bbox_to_anchor=(0.5, 1.0))
    _tight_layout(fig)
    return _png(fig)


def confusion_figure(true_ids: Sequence[str], pred_ids: Sequence[str], counts: np.ndarray, title: str) -> str:
    """PNG data URL of a confusion matrix (rows true, columns predicted)."""
    plt = _plt()
    counts = np.asarray(counts)
    fig, ax = plt.subplots(figsize=(5.2, 4.4))
    ax.imshow(counts, cmap="Blues")
    ax.set_xticks(range(len(pred_ids)), pred_ids, rotation=45, ha="right")
    ax.set_yticks(range(len(true_ids)), true_ids)
    for (i, j), v in np.ndenumerate(counts):
        ax.text(j, i, str(int(v)), ha="center", va="center",
                color="white" if v > counts.max() / 2 else "black", fontsize=8)
    ax.set_xlabel("identified")
    ax.set_ylabel("true")
    ax.set_title(title, fontsize=9, y=TITLE_Y)
    return _png(fig)


def perception_figure(perception) -> str:
    """PNG data URL: median / p95 / max position errors per object kind (legend right of the bars)."""
    plt = _plt()
    kinds = [k for k in ("ring_center_error_mm", "peg_tip_error_mm") if k in perception]
    fig, ax = plt.subplots(figsize=(5, 3))
    width = 0.25
    for i, stat in enumerate(("median", "p95", "max")):
        ax.bar(np.arange(len(kinds)) + (i - 1) * width, [perception[k][stat] for k in kinds], width, label=stat)
    ax.set_xticks(range(len(kinds)), [k.replace("_error_mm", "").replace("_", " ") for k in kinds])
    ax.set_ylabel("error (mm)")
    ax.legend(fontsize=8, frameon=False, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return _png(fig)
