"""The HTML report: every table and figure present, inlined, text escaped."""

from __future__ import annotations

import re

import numpy as np

from ringseg.core.model import ACTIONS, feature_names
from ringseg.report.html import ExecutionFigure, ReportInputs, render_report, write_report


def _evaluation(scale: float) -> dict:
    per = {a: {"precision": scale * (i + 1), "recall": scale * (i + 2), "f1": scale * (i + 1.5)} for i, a in enumerate(ACTIONS)}
    per["average"] = {"precision": 10.0, "recall": 11.0, "f1": 10.5 * scale}
    return {
        "frames": "twin",
        "matching_score": {**{a: 80.0 + i for i, a in enumerate(ACTIONS)}, "average": 82.5},
        "classification": {"ours": per, "f1_only": {a: {"precision": 1.0, "recall": 2.0, "f1": 1.5} for a in list(ACTIONS) + ["average"]}},
        "segments": {"found": 70, "true": 83},
        "edit_score": 71.0, "f1_at": {"10": 60.0, "25": 50.0, "50": 40.0},
        "boundary": {"precision": 55.0, "recall": 66.0, "f1": 60.0, "tolerance_s": 0.5},
    }


def test_report_has_every_table_and_figure_and_escapes(tmp_path):
    t = np.linspace(0, 10, 500)
    sig = np.column_stack([np.sin(t + k) for k in range(16)])
    ex = ExecutionFigure("<script>alert(1)</script>", t, sig, feature_names(), [1.0, 5.0], [1.1, 4.9], [3.0],
                         replay_href="standard/replay.html")
    counts = np.arange(36).reshape(6, 6)
    inputs = ReportInputs(
        title="ringseg demo", dataset="test-c",
        evaluations={"prototype": _evaluation(1.0), "unsupervised": _evaluation(0.5)},
        confusion={"prototype": (list(ACTIONS), list(ACTIONS), counts)},
        executions=[ex],
        perception={"ring_center_error_mm": {"median": 1.0, "p95": 2.0, "max": 3.0},
                    "peg_tip_error_mm": {"median": 0.5, "p95": 1.5, "max": 2.5},
                    "detection": {"precision": 1.0, "recall": 0.97}, "fluent_agreement": 0.99, "ms_per_frame": 12.0},
        timings_s={"simulate": 30.0, "identify": 1.0},
    )
    page = render_report(inputs)
    assert "<script>alert(1)</script>" not in page and "&lt;script&gt;" in page
    for cls in ("matching", "cls", "segmental", "perception", "timing"):
        assert f'class="{cls}"' in page
    assert page.count("<img class='signature'") == 1 and page.count("<img class='confusion'") == 1
    assert "<img class='perception'" in page
    srcs = re.findall(r"src='([^']*)'", page)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert "66.95" in page  # the paper's Test C average F1 beside ours
    out = write_report(tmp_path / "report.html", inputs)
    assert out.read_text() == page
