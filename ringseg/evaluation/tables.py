"""The paper's published numbers (Meli and Fiorini 2021, Tables II-VII) and the tables ``ringseg
evaluate`` prints beside them. Percentages; action ids as in :data:`ringseg.core.model.ACTIONS`."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ringseg.core.model import ACTIONS

PAPER_TESTS = ("test-a", "test-b", "test-c")

#: Matching score per action and on average (Tables II, IV, VI).
PAPER_MATCHING: dict[str, dict[str, float]] = {
    "test-a": {"move_ring": 85.65, "move_peg": 90.69, "move_center": 82.43, "grasp": 77.05,
               "extract": 82.73, "release": 90.18, "average": 84.79},
    "test-b": {"move_ring": 94.78, "move_peg": 90.47, "move_center": 97.53, "grasp": 76.02,
               "extract": 71.80, "release": 93.18, "average": 87.30},
    "test-c": {"move_ring": 95.36, "move_peg": 92.83, "move_center": 96.35, "grasp": 78.40,
               "extract": 83.08, "release": 85.45, "average": 88.58},
}

#: Despinoy et al.'s average matching score, as the paper quotes it for every test.
PAPER_MATCHING_DESPINOY = 81.90


def _prf(p: float, r: float, f: float) -> dict[str, float]:
    return {"precision": p, "recall": r, "f1": f}


#: Pr, Rec, F1 per action and on average, ours and f1 only (Tables III, V, VII).
PAPER_CLASSIFICATION: dict[str, dict[str, dict[str, dict[str, float]]]] = {
    "test-a": {
        "ours": {"move_ring": _prf(100.00, 83.33, 90.91), "move_peg": _prf(55.56, 55.56, 55.56),
                 "move_center": _prf(58.33, 58.33, 58.33), "grasp": _prf(41.23, 40.00, 40.61),
                 "extract": _prf(66.67, 66.67, 66.67), "release": _prf(40.00, 40.00, 40.00),
                 "average": _prf(60.30, 57.32, 58.68)},
        "f1_only": {"move_ring": _prf(22.22, 22.22, 22.22), "move_peg": _prf(19.44, 19.44, 19.44),
                    "move_center": _prf(25.00, 25.00, 25.00), "grasp": _prf(17.78, 22.22, 19.66),
                    "extract": _prf(30.56, 30.56, 30.56), "release": _prf(26.67, 26.67, 26.67),
                    "average": _prf(23.61, 24.35, 23.93)},
    },
    "test-b": {
        "ours": {"move_ring": _prf(75.00, 75.00, 75.00), "move_peg": _prf(100.00, 100.00, 100.00),
                 "move_center": _prf(40.82, 55.56, 47.06), "grasp": _prf(40.00, 50.00, 44.44),
                 "extract": _prf(51.02, 69.44, 58.82), "release": _prf(40.00, 40.00, 40.00),
                 "average": _prf(57.81, 65.00, 60.89)},
        "f1_only": {"move_ring": _prf(75.00, 75.00, 75.00), "move_peg": _prf(100.00, 100.00, 100.00),
                    "move_center": _prf(45.00, 50.00, 47.37), "grasp": _prf(17.78, 22.22, 19.66),
                    "extract": _prf(47.37, 50.00, 48.65), "release": _prf(26.67, 26.67, 26.67),
                    "average": _prf(51.97, 53.98, 52.89)},
    },
    "test-c": {
        "ours": {"move_ring": _prf(81.82, 90.00, 85.72), "move_peg": _prf(80.00, 80.00, 80.00),
                 "move_center": _prf(40.00, 40.00, 40.00), "grasp": _prf(60.00, 75.00, 66.66),
                 "extract": _prf(100.00, 62.50, 76.92), "release": _prf(52.38, 52.38, 52.38),
                 "average": _prf(69.03, 66.65, 66.95)},
        "f1_only": {"move_ring": _prf(90.00, 90.00, 90.00), "move_peg": _prf(80.00, 80.00, 80.00),
                    "move_center": _prf(22.22, 40.00, 28.57), "grasp": _prf(56.25, 75.00, 64.29),
                    "extract": _prf(12.50, 12.50, 12.50), "release": _prf(52.38, 52.38, 52.38),
                    "average": _prf(52.23, 58.31, 54.62)},
    },
}

#: Time per trace for segmentation + classification (s): the paper's average and maximum.
PAPER_TIME_S = {"average": 0.45, "max": 0.58}


def _fmt(v: Any, width: int = 8) -> str:
    if v is None:
        return "-".rjust(width)
    return f"{v:{width}.2f}"


def _rows(classes: list[str]) -> list[str]:
    return [c for c in ACTIONS if c in classes] + [c for c in classes if c not in ACTIONS] + ["average"]


def matching_table(result: Mapping[str, Any], paper: str | None = "test-c") -> str:
    """The matching-score table (ours per action and average, beside the paper's ``paper`` test)."""
    ms = result.get("matching_score")
    if not ms:
        return "Matching score: not available (segments without times)\n"
    ref = PAPER_MATCHING.get(paper or "", {})
    lines = [f"Matching score (%)   {'ours':>8} {('paper ' + paper) if ref else '':>14}"]
    for c in _rows([k for k in ms if k != "average"]):
        extra = _fmt(ref.get(c), 14) if ref else ""
        lines.append(f"{c:<20} {_fmt(ms.get(c))} {extra}")
    if ref:
        lines.append(f"{'Despinoy et al.':<20} {'':>8} {_fmt(PAPER_MATCHING_DESPINOY, 14)}")
    seg = result.get("segments", {})
    lines.append(f"segments found / true: {seg.get('found')} / {seg.get('true')}")
    return "\n".join(lines) + "\n"


def classification_table(result: Mapping[str, Any], paper: str | None = "test-c") -> str:
    """Pr, Rec, F1 per action: ours and f1 only, beside the paper's F1 of both for ``paper``."""
    cl = result["classification"]
    ours, base = cl["ours"], cl["f1_only"]
    ref = PAPER_CLASSIFICATION.get(paper or "")
    head = (f"{'Classification (%)':<20} {'Pr':>7} {'Rec':>7} {'F1':>7} | {'f1 Pr':>7} {'f1 Rec':>7} {'f1 F1':>7}")
    if ref:
        head += f" | {'paper F1':>9} {'paper f1-only F1':>17}"
    lines = [head]
    for c in _rows([k for k in ours if k != "average"]):
        o, b = ours.get(c, {}), base.get(c, {})
        line = (f"{c:<20} {_fmt(o.get('precision'), 7)} {_fmt(o.get('recall'), 7)} {_fmt(o.get('f1'), 7)} | "
                f"{_fmt(b.get('precision'), 7)} {_fmt(b.get('recall'), 7)} {_fmt(b.get('f1'), 7)}")
        if ref:
            line += f" | {_fmt(ref['ours'].get(c, {}).get('f1'), 9)} {_fmt(ref['f1_only'].get(c, {}).get('f1'), 17)}"
        lines.append(line)
    return "\n".join(lines) + "\n"


def paper_classification_table(paper: str | None) -> str:
    """The paper's own Pr, Rec, F1 per action for ``paper`` (ours and f1 only), for reading beside ours."""
    ref = PAPER_CLASSIFICATION.get(paper or "")
    if not ref:
        return ""
    lines = [f"{'Paper ' + paper + ' (%)':<20} {'Pr':>7} {'Rec':>7} {'F1':>7} | {'f1 Pr':>7} {'f1 Rec':>7} {'f1 F1':>7}"]
    for c in _rows([k for k in ref["ours"] if k != "average"]):
        o, b = ref["ours"][c], ref["f1_only"][c]
        lines.append(f"{c:<20} {_fmt(o['precision'], 7)} {_fmt(o['recall'], 7)} {_fmt(o['f1'], 7)} | "
                     f"{_fmt(b['precision'], 7)} {_fmt(b['recall'], 7)} {_fmt(b['f1'], 7)}")
    return "\n".join(lines) + "\n"


def segmental_table(result: Mapping[str, Any]) -> str:
    """Edit score, F1@{10,25,50}, boundary P/R and timing, one line each."""
    lines = []
    if result.get("edit_score") is not None:
        lines.append(f"edit score: {result['edit_score']:.2f}")
    if result.get("f1_at"):
        lines.append("F1@{10,25,50}: " + ", ".join(f"{v:.2f}" for v in result["f1_at"].values()))
    b = result.get("boundary")
    if b:
        lines.append(f"boundaries within {b['tolerance_s']} s: precision {b['precision']:.2f}, "
                     f"recall {b['recall']:.2f}, F1 {b['f1']:.2f}")
    t = result.get("timing_ms")
    if t:
        lines.append(f"identification: {t['identify_median']:.1f} ms median per trace "
                     f"(paper: {1000 * PAPER_TIME_S['average']:.0f} ms average)")
    return "\n".join(lines) + ("\n" if lines else "")


def print_tables(result: Mapping[str, Any], paper: str | None = "test-c") -> str:
    """All tables as one text block."""
    parts = [matching_table(result, paper), classification_table(result, paper)]
    if PAPER_CLASSIFICATION.get(paper or ""):
        parts.append(paper_classification_table(paper))
    return "\n".join(parts + [segmental_table(result)])


def _legend_below(ax) -> None:
    """The axes' legend in one row under its tick labels, outside the bars."""
    ax.legend(fontsize=8, frameon=False, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.3))


def plot_results(result: Mapping[str, Any], path: str, paper: str | None = "test-c") -> str:
    """A PNG (matplotlib, Agg) with F1 per action (ours, f1 only, the paper's) and, when times are
    known, the matching score per action beside the paper's. Written atomically; returns ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from ringseg.core.atomic import write_with

    ours, base = result["classification"]["ours"], result["classification"]["f1_only"]
    classes = _rows([k for k in ours if k != "average"])
    ref = PAPER_CLASSIFICATION.get(paper or "")
    ms = result.get("matching_score")
    fig, axes = plt.subplots(1, 2 if ms else 1, figsize=(12 if ms else 7, 4.6), squeeze=False)
    x = np.arange(len(classes))
    bars = [("ours", [ours.get(c, {}).get("f1", 0) for c in classes]),
            ("f1 only", [base.get(c, {}).get("f1", 0) for c in classes])]
    if ref:
        bars += [(f"paper {paper}", [ref["ours"].get(c, {}).get("f1", 0) for c in classes]),
                 ("paper f1 only", [ref["f1_only"].get(c, {}).get("f1", 0) for c in classes])]
    w = 0.8 / len(bars)
    ax = axes[0, 0]
    for i, (name, vals) in enumerate(bars):
        ax.bar(x + (i - (len(bars) - 1) / 2) * w, vals, w, label=name)
    ax.set_xticks(x, classes, rotation=30, ha="right")
    ax.set_ylabel("F1 (%)")
    ax.set_ylim(0, 100)
    ax.set_title("classification (paper's precision rule)")
    _legend_below(ax)
    if ms:
        ax = axes[0, 1]
        mrows = _rows([k for k in ms if k != "average"])
        xm = np.arange(len(mrows))
        pm = PAPER_MATCHING.get(paper or "")
        ax.bar(xm - 0.2 if pm else xm, [ms.get(c, 0) for c in mrows], 0.4, label="ours")
        if pm:
            ax.bar(xm + 0.2, [pm.get(c, 0) for c in mrows], 0.4, label=f"paper {paper}")
        seg = result.get("segments", {})
        ax.set_title(f"matching score (segments found {seg.get('found')} / true {seg.get('true')})")
        ax.set_xticks(xm, mrows, rotation=30, ha="right")
        ax.set_ylim(0, 100)
        ax.set_ylabel("matching (%)")
        _legend_below(ax)
    fig.tight_layout()
    write_with(path, lambda tmp: fig.savefig(tmp, dpi=110, bbox_inches="tight"))
    plt.close(fig)
    return path
