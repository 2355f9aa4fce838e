"""The report reads at a glance: action strips, the signature per arm and kind, one matching table for a
shared segmentation, a glossary; every embedded image decodes and is not blank; the figures' shortcuts
(one tight-bounds measuring, one tight-layout pass, given title heights, changepoint collections) draw
what matplotlib's defaults draw."""

from __future__ import annotations

import base64
import io
import re

import numpy as np
from PIL import Image

from ringseg.core.colours import ACTION_COLORS, GROUP_COLORS
from ringseg.core.model import ACTIONS, feature_names
from ringseg.report import figures
from ringseg.report.figures import CHANGEPOINTS, LINE_COLORS, StripRow
from ringseg.report.glossary import glossary_entries
from ringseg.report.html import ExecutionFigure, ReportInputs, render_report
from tests.test_report import _evaluation


def _images(page: str) -> dict[str, list[np.ndarray]]:
    """img class -> decoded RGB arrays of the page's inlined PNGs."""
    out: dict[str, list[np.ndarray]] = {}
    for cls, src in re.findall(r"<img class='([^']*)'[^>]*src='data:image/png;base64,([^']*)'", page):
        out.setdefault(cls, []).append(np.asarray(Image.open(io.BytesIO(base64.b64decode(src))).convert("RGB")))
    return out


def _inputs(evaluations: dict) -> ReportInputs:
    t = np.linspace(0, 12, 600)
    sig = np.column_stack([np.sin(t / (k + 1)) for k in range(16)])
    truth = [(0.0, 4.0, "move_ring"), (4.0, 6.0, "grasp"), (6.0, 12.0, "move_peg")]
    strip = [StripRow("true", truth, "truth"),
             StripRow("prototype", [(0.0, 3.8, "move_ring"), (3.8, 6.2, "release"), (6.2, 12.0, "move_peg")],
                      misclassified=[False, True, False]),
             StripRow("unsupervised", [(0.0, 3.8, "group 0"), (3.8, 6.2, "group 1"), (6.2, 12.0, "group 2")], "groups")]
    ex = ExecutionFigure("standard", t, sig, feature_names(), [4.0, 6.0], [3.8, 6.2], [9.0], strip=strip)
    return ReportInputs(title="r", dataset="test-c", evaluations=evaluations, executions=[ex])


def test_strip_signature_and_glossary_images_decode_and_are_not_blank():
    page = render_report(_inputs({"prototype": _evaluation(1.0), "unsupervised": _evaluation(0.5)}))
    images = _images(page)
    assert len(images["strip"]) == 1 and len(images["signature"]) == 1
    for arrays in images.values():
        for a in arrays:
            assert a.shape[0] > 50 and a.shape[1] > 200
            assert a.std() > 10, "an image is blank"
    strip = images["strip"][0].reshape(-1, 3)
    for colour in (ACTION_COLORS["move_ring"], ACTION_COLORS["grasp"], GROUP_COLORS[1]):
        rgb = np.array([int(colour[i:i + 2], 16) for i in (1, 3, 5)])
        assert (np.abs(strip.astype(int) - rgb).max(axis=1) < 8).sum() > 100, colour
    assert "id='glossary'" in page and page.count("<dt>") == len(glossary_entries())
    for term in ("Matching score", "R-precision", "Edit score", "F1@", "Boundary", "f1-only", "Exclusive"):
        assert term in page, term


def test_one_matching_table_when_the_modes_share_the_segmentation():
    shared = render_report(_inputs({"prototype": _evaluation(1.0), "unsupervised": _evaluation(0.5)}))
    assert shared.count('class="matching"') == 1 and "id='segmentation'" in shared
    other = _evaluation(0.5)
    other["segments"] = {"found": 60, "true": 83}
    apart = render_report(_inputs({"prototype": _evaluation(1.0), "unsupervised": other}))
    assert apart.count('class="matching"') == 2 and "id='segmentation'" not in apart


def test_changepoint_colours_are_not_data_line_colours():
    assert not {c for _, c, _, _ in CHANGEPOINTS.values()} & set(LINE_COLORS)
    assert not set(GROUP_COLORS) & set(ACTION_COLORS.values())
    assert list(ACTION_COLORS) == list(ACTIONS)


def _legend_figure(plt, title_y: float | None):
    """A 2 x 3 figure with shared x, titles at ``title_y`` (None: placed by matplotlib), a legend below
    one panel and one above the figure."""
    fig, axes = plt.subplots(2, 3, figsize=(8, 4), squeeze=False, sharex=True)
    for k, ax in enumerate(axes.flat):
        ax.plot(np.arange(50.0), np.sin(np.arange(50.0) / (k + 2)), label="x")
        ax.set_title(f"panel {k}", fontsize=8, loc="left", y=title_y)
    axes[1, 0].legend(loc="upper center", bbox_to_anchor=(0.5, -0.3))
    fig.legend(handles=axes[0, 0].lines, labels=["above"], loc="lower center", bbox_to_anchor=(0.5, 1.0))
    return fig


def test_png_tight_layout_and_title_height_give_the_pixels_of_matplotlibs_defaults():
    plt = figures._plt()
    fig = _legend_figure(plt, None)
    fig.tight_layout()
    tight = io.BytesIO()
    fig.savefig(tight, format="png", dpi=figures.DPI, bbox_inches="tight")
    expected = fig.subplotpars
    plt.close(fig)
    fig = _legend_figure(plt, figures.TITLE_Y)
    figures._tight_layout(fig)
    assert fig.get_layout_engine() is None  # nothing for savefig to lay out again
    for name in ("left", "right", "bottom", "top", "wspace", "hspace"):
        assert abs(getattr(fig.subplotpars, name) - getattr(expected, name)) < 1e-9, name
    png = base64.b64decode(figures._png(fig).split(",", 1)[1])
    assert png == tight.getvalue()


def test_changepoints_are_one_full_height_collection_per_kind_at_their_times():
    plt = figures._plt()
    fig, ax = plt.subplots()
    ax.plot([0.0, 10.0], [5.0, 7.0])
    ylim = ax.get_ylim()
    figures._changepoints(ax, [1.0, 2.5], [3.0], [])
    assert len(ax.lines) == 1 and len(ax.collections) == 2  # no artist for the kind without changepoints
    for coll, times, key in zip(ax.collections, ([1.0, 2.5], [3.0]), ("true", "found")):
        segs = coll.get_segments()
        assert [s[0, 0] for s in segs] == times and all(s[0, 0] == s[1, 0] for s in segs)
        assert all((s[0, 1], s[1, 1]) == (0.0, 1.0) for s in segs)  # the axes' height
        assert coll.get_transform() == ax.get_xaxis_transform()
        rgb = np.array([int(CHANGEPOINTS[key][1][i:i + 2], 16) / 255 for i in (1, 3, 5)])
        assert np.allclose(coll.get_edgecolor()[0][:3], rgb)
    assert ax.get_ylim() == ylim  # the data limits ignore them
    plt.close(fig)


def test_signature_figure_draws_the_found_changepoints():
    ex = _inputs({"prototype": _evaluation(1.0)}).executions[0]
    png = base64.b64decode(figures.signature_figure(ex).split(",", 1)[1])
    a = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    red = np.array([int(CHANGEPOINTS["found"][1][i:i + 2], 16) for i in (1, 3, 5)]) * 0.9 + 255 * 0.1
    columns = np.nonzero((np.abs(a - red).max(axis=2) < 30).sum(axis=0) > 100)[0]
    assert len(columns) >= 2  # two found changepoints, each down both panels of its column
