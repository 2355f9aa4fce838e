"""The self-contained HTML report of an evaluation (``ringseg demo`` writes ``report.html``).

Everything is inlined (figures as base64 PNG, CSS in the page): the file opens anywhere with no
network. Text that comes from recordings or results is HTML-escaped.
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ringseg.core.atomic import write_text
from ringseg.core.colours import ACTION_COLORS
from ringseg.core.model import ACTIONS
from ringseg.evaluation.tables import PAPER_CLASSIFICATION, PAPER_MATCHING
from ringseg.report.figures import (  # noqa: F401 (_plt, _png: skills figures)
    StripRow,
    _plt,
    _png,
    confusion_figure,
    perception_figure,
    signature_figure,
    strip_figure,
)
from ringseg.report.glossary import glossary_section

#: The actions' colours (one table for every view: :mod:`ringseg.core.colours`).
ACTION_COLOURS = ACTION_COLORS


@dataclass(frozen=True)
class ExecutionFigure:
    """What the report draws for one execution (like the paper's Figure 4).

    Attributes:
        name: execution name (escaped when shown).
        time: (n,) seconds.
        signature: (n, k) filtered, normalised kinematic signature (16 columns; 8 for one arm's track).
        feature_names: a name per column (16; 8 for one arm's track).
        true_changepoints: seconds, from the labels.
        found_changepoints: seconds, kept by the fluent filter.
        filtered_changepoints: seconds, candidates dropped by the fluent filter.
        replay_href: relative link to the execution's replay page, or "".
        strip: the action strip's rows (true actions first, then each mode's), or () for none.
    """

    name: str
    time: np.ndarray
    signature: np.ndarray
    feature_names: Sequence[str]
    true_changepoints: Sequence[float]
    found_changepoints: Sequence[float]
    filtered_changepoints: Sequence[float]
    replay_href: str = ""
    strip: Sequence[StripRow] = ()


@dataclass(frozen=True)
class ReportInputs:
    """Everything :func:`write_report` needs.

    Attributes:
        title: page title.
        dataset: dataset name, e.g. ``"test-c"`` (selects the paper's figures to compare with).
        evaluations: mode -> the ``ringseg evaluate`` JSON object of that mode (``prototype``,
            ``unsupervised``).
        confusion: mode -> (true action ids, predicted ids, (len(true), len(pred)) counts).
        executions: per-execution figures.
        perception: the ``perception.json`` object, or None.
        timings_s: stage -> seconds.
        notes: free lines shown under the summary (escaped).
        skills_html: the skills section (``ringseg.skills.html.skills_section``), or "" for none.
    """

    title: str
    dataset: str
    evaluations: Mapping[str, Mapping[str, Any]]
    confusion: Mapping[str, tuple[Sequence[str], Sequence[str], np.ndarray]] = field(default_factory=dict)
    executions: Sequence[ExecutionFigure] = ()
    perception: Mapping[str, Any] | None = None
    timings_s: Mapping[str, float] = field(default_factory=dict)
    notes: Sequence[str] = ()
    skills_html: str = ""


def _fmt(v: Any) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.2f}"
    return html.escape(str(v))


def _block(table: str, title: str, caption: str = "") -> str:
    cap = f"<p class='cap'>{html.escape(caption)}</p>" if caption else ""
    return f"<div class='block'><h4>{html.escape(title)}</h4>{table}{cap}</div>"


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]], cls: str = "") -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_fmt(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f'<table class="{cls}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def matching_table(evaluation: Mapping[str, Any], dataset: str) -> str:
    """HTML table of the matching score per action and on average, beside the paper's average."""
    ms = evaluation["matching_score"]
    paper = PAPER_MATCHING.get(dataset, {})
    rows = [[a, ms.get(a), paper.get(a)] for a in list(ACTIONS) + ["average"]]
    seg = evaluation.get("segments", {})
    caption = f"segments found {seg.get('found', '?')} / true {seg.get('true', '?')}"
    return _block(_table(["action", "ours (%)", f"paper, {dataset} (%)"], rows, "matching"), "Matching score", caption)


def classification_table(evaluation: Mapping[str, Any], dataset: str) -> str:
    """HTML table of Pr/Rec/F1 per action, ours beside the f1-only baseline and the paper's averages."""
    cls = evaluation["classification"]
    paper = PAPER_CLASSIFICATION.get(dataset, {"ours": {}, "f1_only": {}})
    rows = []
    for a in list(ACTIONS) + ["average"]:
        ours, base = cls["ours"].get(a, {}), cls["f1_only"].get(a, {})
        p_ours, p_base = paper["ours"].get(a, {}), paper["f1_only"].get(a, {})
        rows.append([a, ours.get("precision"), ours.get("recall"), ours.get("f1"), p_ours.get("f1"),
                     base.get("precision"), base.get("recall"), base.get("f1"), p_base.get("f1")])
    header = ["action", "Pr", "Rec", "F1", "paper F1", "Pr (f1 only)", "Rec (f1 only)", "F1 (f1 only)", "paper F1 (f1 only)"]
    return _block(_table(header, rows, "cls"), "Classification: ours beside the f1-only baseline (Despinoy et al.)",
                  f"percentages; paper: its {dataset} table; precision with the paper's rule (R-precision)")


def segmental_table(evaluation: Mapping[str, Any]) -> str:
    """HTML table of edit score, F1@k and boundary precision/recall."""
    f1k = evaluation.get("f1_at", {})
    b = evaluation.get("boundary", {})
    rows = [["edit score", evaluation.get("edit_score")]]
    rows += [[f"F1@{k}", f1k.get(k)] for k in ("10", "25", "50")]
    rows += [[f"boundary {k} (±{b.get('tolerance_s', '?')} s)", b.get(k)] for k in ("precision", "recall", "f1")]
    return _block(_table(["measure", "value (%)"], rows, "segmental"), "Segmental metrics")


CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:2em auto;padding:0 1.2em;max-width:1200px;color:#222}
h1{font-size:1.6em} h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.5em 0} th,td{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#f3f3f3} td:first-child,th:first-child{text-align:left}
.cap{color:#555;font-size:.85em;margin-top:.2em;max-width:36em} .cap.wide{max-width:60em} h4{margin:.3em 0} .block{margin-bottom:1em} .row{display:flex;flex-direction:row;gap:2em;flex-wrap:wrap;align-items:flex-start} .row>*{flex:0 0 auto}
img{max-width:100%} img.confusion{width:420px} img.strip{display:block;margin-bottom:1em}
.glossary dt{font-weight:600;margin-top:.5em} .glossary dd{margin:.1em 0 0 1.5em;max-width:60em;color:#333} .summary{background:#f6f8fa;padding:.8em 1em;border-radius:6px}
"""


def shared_segmentation(evaluations: Mapping[str, Mapping[str, Any]]) -> bool:
    """True when every mode has the same matching scores and segment counts (one segmentation)."""
    evs = list(evaluations.values())
    key = [(ev.get("matching_score"), ev.get("segments")) for ev in evs]
    return len(evs) > 1 and all(k == key[0] for k in key)


def _summary(inputs: ReportInputs, main: Mapping[str, Any]) -> str:
    """The summary box: average F1 and matching score beside the paper's, and the notes."""
    paper_f1 = PAPER_CLASSIFICATION.get(inputs.dataset, {}).get("ours", {}).get("average", {}).get("f1")
    paper_ms = PAPER_MATCHING.get(inputs.dataset, {}).get("average")
    avg_f1 = main["classification"]["ours"].get("average", {}).get("f1")
    avg_ms = main["matching_score"].get("average")
    return ("<div class='summary' id='summary'>"
            f"<p>Dataset <b>{html.escape(inputs.dataset)}</b>: average F1 <b>{_fmt(avg_f1)}</b> % "
            f"(paper {_fmt(paper_f1)}), average matching score "
            f"<b>{_fmt(avg_ms)}</b> % (paper {_fmt(paper_ms)}). Every metric is explained in the "
            "<a href='#glossary'>glossary</a>.</p>"
            + "".join(f"<p>{html.escape(n)}</p>" for n in inputs.notes) + "</div>")


def _mode_sections(inputs: ReportInputs) -> list[str]:
    """Per mode: its tables and confusion matrix; the matching table once when the modes share the
    segmentation."""
    shared = shared_segmentation(inputs.evaluations)
    parts = []
    if shared:
        modes = " and ".join(inputs.evaluations)
        parts.append(f"<h2 id='segmentation'>Segmentation (the same for the {html.escape(modes)} modes)</h2>"
                     "<div class='row'>" + matching_table(next(iter(inputs.evaluations.values())), inputs.dataset)
                     + "</div>")
    for mode, ev in inputs.evaluations.items():
        parts.append(f"<h2 id='tables-{html.escape(mode)}'>Identification, {html.escape(mode)} mode "
                     f"(frames: {html.escape(str(ev.get('frames', '?')))})</h2>")
        confusion_img = ""
        if mode in inputs.confusion:
            t, p, c = inputs.confusion[mode]
            confusion_img = (f"<img class='confusion' alt='confusion matrix, {html.escape(mode)}' "
                             f"src='{confusion_figure(t, p, c, f'confusion matrix ({mode})')}'>")
        parts.append("<div class='row'>" + ("" if shared else matching_table(ev, inputs.dataset))
                     + segmental_table(ev) + confusion_img + "</div>")
        parts.append("<div class='row'>" + classification_table(ev, inputs.dataset) + "</div>")
    return parts


def _execution(ex: ExecutionFigure) -> str:
    """One execution: its action strip (when given) above its grouped signature figure."""
    name = html.escape(ex.name)
    link = f" — <a href='{html.escape(ex.replay_href, quote=True)}'>replay</a>" if ex.replay_href else ""
    strip = ""
    if ex.strip:
        strip = (f"<img class='strip' alt='true and identified actions of {name}' "
                 f"src='{strip_figure(ex.strip, float(ex.time[0]), float(ex.time[-1]))}'>")
    return (f"<div class='execution'><h3>{name}{link}</h3>{strip}"
            f"<img class='signature' alt='signature of {name}' src='{signature_figure(ex)}'></div>")


def _perception(pr: Mapping[str, Any]) -> str:
    """The perception section: error table, detection table and the error figure."""
    rows = [[k.replace("_error_mm", ""), pr[k]["median"], pr[k]["p95"], pr[k]["max"]]
            for k in ("ring_center_error_mm", "peg_tip_error_mm") if k in pr]
    det = pr.get("detection", {})
    return ("<h2 id='perception'>Perception against the twin's truth</h2><div class='row'>"
            + _table(["object", "median (mm)", "p95 (mm)", "max (mm)"], rows, "perception")
            + _table(["measure", "value"], [["detection precision", det.get("precision")],
                                            ["detection recall", det.get("recall")],
                                            ["fluent agreement", pr.get("fluent_agreement")],
                                            ["ms per frame", pr.get("ms_per_frame")]], "perception2")
            + f"<img class='perception' alt='perception errors' src='{perception_figure(pr)}'></div>")


def render_report(inputs: ReportInputs) -> str:
    """The report as one HTML string (figures inlined)."""
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(inputs.title)}</title>"
             f"<style>{CSS}</style></head><body>", f"<h1>{html.escape(inputs.title)}</h1>"]
    main = inputs.evaluations.get("prototype") or next(iter(inputs.evaluations.values()))
    parts.append(_summary(inputs, main))
    parts.extend(_mode_sections(inputs))
    if inputs.executions:
        parts.append("<h2 id='executions'>Executions: actions, kinematic signature and changepoints</h2>"
                     "<p class='cap wide'>Each execution: true actions above the identified ones (hatched: the "
                     "true action differs; unsupervised groups in colours of their own), then the filtered, "
                     "normalised signature per arm and kind with the changepoints.</p>")
        parts.extend(_execution(ex) for ex in inputs.executions)
    if inputs.perception:
        parts.append(_perception(inputs.perception))
    parts.append(inputs.skills_html)
    if inputs.timings_s:
        total = sum(inputs.timings_s.values())
        rows = [[k, v, 100.0 * v / total if total else 0.0] for k, v in inputs.timings_s.items()] + [["total", total, 100.0]]
        parts.append("<h2 id='timing'>Time per stage</h2>" + _table(["stage", "seconds", "%"], rows, "timing"))
    parts.append(glossary_section(main))
    parts.append("</body></html>")
    return "\n".join(parts)


def write_report(path: str | Path, inputs: ReportInputs) -> Path:
    """Write the report atomically; returns the path."""
    return write_text(path, render_report(inputs))
