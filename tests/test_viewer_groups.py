"""An unsupervised result's page in headless Chromium: its label-free groups in colours of their own in
the bands, the legend and the gallery, and no error vocabulary where nothing can be judged."""

from __future__ import annotations

import dataclasses
import re

import pytest
from conftest import need_chromium

from viewer import browser

pytestmark = pytest.mark.browser

need_chromium(module=True)

K = 4  # groups in the result


def _result_rows() -> list[dict]:
    """Twelve 0.25 s segments over both arms in K groups, named for evaluation except the last group."""
    names = ["move_ring", "grasp", "release", f"group{K - 1}"]
    return [{"recording": "small.bag", "start": 0.25 * k, "end": 0.25 * (k + 1), "arms": [("PSM1", "PSM2")[k % 2]],
             "action": names[k % K], "group": k % K, "distance": 0.2} for k in range(12)]


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    from tests.test_viewer_page import two_arm_input
    from viewer.page import write_page
    from viewer.result import parse_result

    notes: dict = {}
    ident = parse_result({"mode": "unsupervised", "segments": _result_rows()}, "result.json", "small.bag", notes=notes)
    inp = dataclasses.replace(two_arm_input(), identified=ident, notes=notes)  # its true labels stay
    path = tmp_path_factory.mktemp("groups") / "groups.html"
    write_page(path, inp)
    with browser.chromium(900, 700) as d:
        d.get(path.as_uri() + "#t=1.1")
        state = browser.wait_ready(d)
        yield {"driver": d, "state": state, "errors": browser.console_errors(d)}


COLOURS_JS = """
const bg = (sel) => [...document.querySelectorAll(sel)].map((e) => getComputedStyle(e).backgroundColor);
const part = document.querySelector(".legend-part[data-title='label-free groups']");
return {bands: bg(".band.identified .seg"), legend: part ? bg(".legend-part[data-title='label-free groups'] i") : [],
        gallery: [...document.querySelectorAll("#gallery details")].filter((e) => /^group /.test(e.dataset.action))
          .map((e) => getComputedStyle(e.querySelector("summary i")).backgroundColor),
        text: document.body.innerText};
"""


def test_groups_have_k_distinct_colours_and_no_error_vocabulary(page):
    from ringseg.core.colours import ACTION_COLORS

    d, s = page["driver"], page["state"]
    assert page["errors"] == []
    assert s["labels"] == {"PSM1": "group 0", "PSM2": "none"}  # 1.0-1.25 s: segment 4, group 0, on PSM1
    got = d.execute_script(COLOURS_JS)
    action_rgb = {"rgb({}, {}, {})".format(*(int(c[i:i + 2], 16) for i in (1, 3, 5))) for c in ACTION_COLORS.values()}
    for where in ("bands", "legend", "gallery"):
        assert len(set(got[where])) == K, (where, got[where])
        assert not set(got[where]) & action_rgb, where
    assert set(got["bands"]) == set(got["legend"]) == set(got["gallery"])
    assert re.search(r"misclassif|missed|error|wrong|correct", got["text"], re.IGNORECASE) is None, got["text"]
    summary = d.find_element("css selector", "#timeline .summary").text
    assert summary.startswith(f"12 identified segments in {K} label-free groups")
    title = d.find_element("css selector", ".band.identified .seg").get_attribute("title")
    assert "group 0" in title and "named move_ring for evaluation" in title
