"""`ringseg skills` end to end on twin recordings: skills.json, skills.html (in headless Chromium),
--reference, --result, and the one-line errors."""

from __future__ import annotations

import html
import json
import math
import re
from pathlib import Path

import pytest
from conftest import need_chromium, twin_dataset

from ringseg.cli import main
from ringseg.report.html import ReportInputs, render_report
from ringseg.skills.compare import compare
from ringseg.skills.html import skills_section
from ringseg.skills.inputs import recording_execution
from ringseg.skills.measure import measure_all
from viewer import browser

OPERATORS = ("expert", "intermediate", "novice")


@pytest.fixture(scope="module")
def recordings(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("twin")
    paths = {}
    for op in OPERATORS:
        paths[op] = out / f"{op}.bag"
        assert main(["simulate", "--scenario", "standard", "--operator", op, "--seed", "0", "--out", str(paths[op])]) == 0
    return paths


@pytest.fixture(scope="module")
def against_reference(recordings, tmp_path_factory):
    out = tmp_path_factory.mktemp("skills")
    assert main(["skills", str(recordings["novice"]), "--reference", str(recordings["expert"]),
                 str(recordings["intermediate"]), "--out", str(out)]) == 0
    return out


def _finite(obj) -> bool:
    if isinstance(obj, float):
        return math.isfinite(obj)
    if isinstance(obj, dict):
        return all(_finite(v) for v in obj.values())
    if isinstance(obj, list):
        return all(_finite(v) for v in obj)
    return True


@pytest.mark.slow
def test_skills_json_against_a_reference(against_reference):
    out = json.loads((against_reference / "skills.json").read_text())
    assert out["reference"]["kind"] == "given"
    assert [r["name"] for r in out["reference"]["executions"]] == ["expert", "intermediate"]
    (ex,) = out["executions"]
    assert ex["name"] == "novice" and ex["action_source"] == "labels"
    m = ex["metrics"]
    assert m["bimanual.handovers"] == 4  # the four rings pass from one tool to the other at the centre
    assert m["PSM1.jaw_cycles"] + m["PSM2.jaw_cycles"] == m["action.grasp.count"] == 8
    ref = out["reference"]["executions"]
    assert m["completion_time_s"] > max(r["metrics"]["completion_time_s"] for r in ref)
    assert len(ex["deviations"]) == 3
    # the deviations are the three largest |z|
    top = sorted(ex["z"], key=lambda k: -abs(ex["z"][k]))[:3]
    assert [f"z = {ex['z'][k]:+.1f})" in w for k, w in zip(top, ex["deviations"])] == [True] * 3
    assert ex["z_gaps"]["bimanual.handovers"].startswith("no spread in the reference")
    assert _finite(out)
    assert out["parameters"]["lowpass"]["cutoff_hz"] == 5.0


def test_without_reference_executions_are_compared_with_each_other(recordings, tmp_path):
    assert main(["skills", *map(str, recordings.values()), "--out", str(tmp_path)]) == 0
    out = json.loads((tmp_path / "skills.json").read_text())
    assert out["reference"] == {"kind": "each other (leave-one-out)"}
    times = {e["name"]: e["metrics"]["completion_time_s"] for e in out["executions"]}
    novice = next(e for e in out["executions"] if e["name"] == "novice")
    others = [times["expert"], times["intermediate"]]
    assert novice["reference_mean"]["completion_time_s"] == pytest.approx(sum(others) / 2, rel=1e-5)


def test_actions_from_a_result_file(recordings, tmp_path):
    result = {"segments": [
        {"recording": str(recordings["novice"]), "start": 0.0, "end": 30.0, "arms": ["PSM1"], "action": "A"},
        {"recording": str(recordings["novice"]), "start": 30.0, "end": 60.0, "arms": ["PSM1", "PSM2"], "action": "B"},
        {"recording": str(recordings["novice"]), "start": 60.0, "end": 90.0, "arms": ["PSM2"], "action": "A"}]}
    (tmp_path / "result.json").write_text(json.dumps(result))
    assert main(["skills", *map(str, recordings.values()), "--result", str(tmp_path / "result.json"),
                 "--out", str(tmp_path / "o")]) == 0
    out = {e["name"]: e for e in json.loads((tmp_path / "o" / "skills.json").read_text())["executions"]}
    assert out["novice"]["action_source"] == "result.json" and out["expert"]["action_source"] == "labels"
    assert out["novice"]["metrics"]["action.A.count"] == 2 and out["novice"]["metrics"]["action.B.count"] == 1
    assert out["novice"]["metrics"]["action.A.duration_mean_s"] == pytest.approx(30.0)
    assert out["expert"]["metrics"]["action.A.count"] == 0
    assert [s["arm"] for s in out["novice"]["segments"]] == ["PSM1", "both", "PSM2"]


@pytest.mark.parametrize("args, where", [
    (["--validate"], "error: --validate: needs a JIGSAWS task folder"),
    (["--result", "{result}"], "error: --result: none of its 1 recordings"),
    (["--reference", "{missing}"], "not found"),
])
def test_errors_are_one_line_and_write_nothing(recordings, tmp_path, capsys, args, where):
    (tmp_path / "r.json").write_text(json.dumps({"segments": [{"recording": "/elsewhere.bag", "start": 0, "end": 1,
                                                               "arms": [], "action": "A"}]}))
    args = [a.format(result=tmp_path / "r.json", missing=tmp_path / "missing.bag") for a in args]
    assert main(["skills", str(recordings["expert"]), *args, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and where in err
    assert not (tmp_path / "o").exists()


def test_bad_result_file(recordings, tmp_path, capsys):
    (tmp_path / "r.json").write_text(json.dumps({"segments": [{"recording": "x", "start": 2, "end": 1, "action": "A"}]}))
    assert main(["skills", str(recordings["expert"]), "--result", str(tmp_path / "r.json"), "--out", str(tmp_path / "out")]) == 2
    assert "segments[0].end: expected end > start" in capsys.readouterr().err


def test_the_report_section(recordings):
    skills = measure_all([recording_execution(p) for p in recordings.values()])
    section = skills_section(skills)
    assert section.startswith("<section class='skills'") and section.count("<img") == section.count("data:image/png")
    text = re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]+", "", section)
    assert not re.search(r"\bnan\b", text, re.IGNORECASE)
    page = render_report(ReportInputs(title="t", dataset="test-c", evaluations={"prototype": {
        "classification": {"ours": {}, "f1_only": {}}, "matching_score": {}}}, skills_html=section))
    assert section in page
    assert html.escape(compare(skills).deviations[2][0]) in section  # the novice's strongest deviation is shown


@pytest.mark.xdist_group("skills-dataset")  # no module fixture: free to run beside the others
def test_a_dataset_folder_as_the_demo_reads_it(tmp_path_factory):
    from ringseg.skills.inputs import dataset_executions

    executions = dataset_executions(twin_dataset(tmp_path_factory, "test-c", seed=0))
    assert [e.group for e in executions] == ["intermediate"] * 4 and all(e.common_frame for e in executions)
    skills = measure_all(executions)
    section = skills_section(skills)  # what the demo's report shows: the four executions with each other
    assert section.count("<details") == 4
    standard = next(s for s in skills if s.name.endswith("standard"))
    assert standard.metrics["bimanual.handovers"] == 4.0
    simultaneous = next(s for s in skills if s.name.endswith("simultaneous"))
    others = [s.metrics["bimanual.both_moving"] for s in skills if s is not simultaneous]
    assert simultaneous.metrics["bimanual.both_moving"] > max(others)  # both arms work at once


@pytest.mark.browser
def test_skills_html_opens_offline_with_every_plot(against_reference):
    need_chromium()
    page = (against_reference / "skills.html").resolve()
    n_img = page.read_text().count("<img")
    with browser.chromium() as d:
        url = page.as_uri()
        d.get(url)
        loaded = d.execute_script("return [...document.images].filter(i => i.complete && i.naturalWidth > 0).length")
        assert n_img > 20 and loaded == n_img
        requests = [u for u in browser.requests_made(d, url) if not u.startswith(("data:", "file:"))]
        assert requests == []
        assert browser.console_errors(d) == []
