"""The report in headless Chromium: the strip, the grouped signature, the shared matching table and the
glossary are on the page, every image loads, nothing is fetched."""

from __future__ import annotations

from conftest import need_chromium

from ringseg.report.html import write_report
from tests.test_report import _evaluation
from tests.test_report_figures import _inputs


def test_report_shows_strip_signature_and_glossary_in_chromium(tmp_path):
    from viewer import browser

    need_chromium()
    page = write_report(tmp_path / "report.html",
                        _inputs({"prototype": _evaluation(1.0), "unsupervised": _evaluation(0.5)}))
    url = page.resolve().as_uri()
    with browser.chromium(1200, 900) as d:
        d.get(url)
        assert [u for u in browser.requests_made(d, document=url) if not u.startswith(("data:", "file:"))] == []
        assert browser.console_errors(d) == []
        for sel in ("img.strip", "img.signature", "#glossary", "dl.glossary dt", "#segmentation",
                    "table.matching", "#tables-prototype", "#tables-unsupervised"):
            assert d.find_elements("css selector", sel), sel
        assert len(d.find_elements("css selector", "table.matching")) == 1
        sizes = d.execute_script("return Array.from(document.images).map(i => [i.className, i.naturalWidth]);")
        assert {c for c, _ in sizes} >= {"strip", "signature"} and all(w > 0 for _, w in sizes)
