"""`ringseg demo` end to end on the embedded default (Test C in the twin), and its report in Chromium.

The demo runs once for the module; the checks share its output. Its perception check takes a frame
every 20 s instead of the default 4 s: every output and table is there, from three frames instead of
fourteen.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import need_chromium

from ringseg.cli import main
from ringseg.core.model import ACTIONS

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("demo") / "out"
    assert main(["demo", "--out", str(out), "--seed", "1", "--perception-every", "20"]) == 0
    return out


def test_demo_writes_every_output(demo_dir, capsys):
    for name in ("report.html", "result.json", "result_unsupervised.json", "evaluation.json",
                 "evaluation_unsupervised.json", "perception/perception.json", "test-c/manifest.json"):
        assert (demo_dir / name).is_file(), name
    ev = json.loads((demo_dir / "evaluation.json").read_text())
    manifest = json.loads((demo_dir / "test-c" / "manifest.json").read_text())
    assert [r["scenario"] for r in manifest["recordings"]] == ["standard", "fallen", "occupied", "simultaneous"]
    assert ev["segments"]["true"] == sum(r["actions"] for r in manifest["recordings"])
    assert set(ev["matching_score"]) == set(ACTIONS) | {"average"}
    assert 0.0 < ev["classification"]["ours"]["average"]["f1"] <= 100.0
    result = json.loads((demo_dir / "result.json").read_text())
    assert result["mode"] == "prototype" and result["frames"] == "twin"
    assert {s["action"] for s in result["segments"]} <= set(ACTIONS)
    replays = sorted((demo_dir / "replays").glob("*.html"))
    assert [p.stem for p in replays] == [Path(r["path"]).stem for r in manifest["recordings"]]
    page = (demo_dir / "report.html").read_text()
    for r in replays:
        assert f"href='replays/{r.name}'" in page


def test_demo_refuses_to_overwrite_without_asking(demo_dir, capsys):
    before = (demo_dir / "report.html").read_bytes()
    assert main(["demo", "--out", str(demo_dir)]) == 2
    assert "not empty; choose a new folder or pass --overwrite" in capsys.readouterr().err
    assert (demo_dir / "report.html").read_bytes() == before


def test_report_opens_offline_with_every_table_and_figure(demo_dir):
    from viewer import browser

    need_chromium()
    url = (demo_dir / "report.html").resolve().as_uri()
    with browser.chromium(1200, 900) as d:
        d.get(url)
        requests = [u for u in browser.requests_made(d, document=url) if not u.startswith(("data:", "file:"))]
        assert requests == []
        assert browser.console_errors(d) == []
        for sel in ("table.matching", "table.cls", "table.segmental", "table.perception", "table.timing",
                    "#tables-prototype", "#tables-unsupervised", "#executions", "#perception", "#timing", "#skills"):
            assert d.find_elements("css selector", sel), sel
        images = d.execute_script(
            "return Array.from(document.images).map(i => [i.className, i.complete && i.naturalWidth > 0]);")
        kinds = {c for c, ok in images if ok}
        assert {"signature", "confusion", "perception"} <= kinds
        tracks = json.loads((demo_dir / "result.json").read_text())["segments"]
        per_arm = {r["recording"] for r in tracks if r.get("track")}
        assert per_arm, "the simultaneous execution is segmented per arm"
        # one signature per execution, two for one segmented per arm
        assert sum(1 for c, ok in images if c == "signature" and ok) == 4 + len(per_arm)
        assert all(ok for _, ok in images)
