"""The kinds of jaw event a labelled reference confirms as action boundaries, and the recordings
they then cut (``jaw_events="confirmed"``), on synthetic traces with a known answer."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from ringseg.batch import Recording, read_trace
from ringseg.cli.tasks import _confirmed
from ringseg.core.errors import ParameterError
from ringseg.core.model import ArmTrace, Segment, Trace
from ringseg.fluents.kinematic import lowpass
from ringseg.identify.adaptive import event_kind, jaw_transitions
from ringseg.identify.confirmed_events import (
    MIN_EVENTS,
    confirm_events,
    dropped_note,
    event_hits,
    unconfirmed_kinds,
)
from ringseg.identify.params import IdentifyParams
from ringseg.identify.pipeline import identify
from ringseg.identify.reference import reference_params
from ringseg.identify.segmentation import SegmentationParams
from ringseg.io.result import result_json

RATE = 100.0


def grasps_trace(grasps: list[tuple[float, float]], duration: float = 24.0,
                 boundaries: str = "openings") -> Trace:
    """A still trace whose PSM2 jaw closes (0.8 -> 0.1 rad over 0.5 s) at each (close, open) pair and
    PSM1's stays open; labelled with one segment between consecutive ``boundaries`` ("openings":
    PSM2's jaw events that open; "closings"; "none": one segment over the trace), all actions of PSM2."""
    t = np.arange(0.0, duration, 1.0 / RATE)
    jaw = np.full(len(t), 0.8)
    for close, reopen in grasps:
        jaw = np.minimum(jaw, np.interp(t, [close, close + 0.5, reopen, reopen + 0.5], [0.8, 0.1, 0.1, 0.8]))
    arms = {a: ArmTrace(a, jaw=j, position=np.zeros((len(t), 3)))
            for a, j in (("PSM1", np.full(len(t), 0.8)), ("PSM2", jaw))}
    times, closing = jaw_transitions(t, lowpass(t, jaw, 1.5), 1.0)
    cuts = [] if boundaries == "none" else list(times[closing == (boundaries == "closings")])
    edges = [0.0, *cuts, float(t[-1])]
    segments = tuple(Segment(a, b, "PSM2", f"A{i % 2}") for i, (a, b) in enumerate(zip(edges[:-1], edges[1:])))
    return Trace(time=t, arms=arms, segments=segments)


GRASPS = [(3.0, 6.0), (9.0, 12.0), (15.0, 18.0)]


def kinematic_params(**changes) -> IdentifyParams:
    return IdentifyParams.for_inputs(kind="recordings", frames="kinematic", **changes)


def test_jaw_transitions_say_which_events_close():
    tr = grasps_trace(GRASPS)
    times, closing = jaw_transitions(tr.time, lowpass(tr.time, tr.arms["PSM2"].jaw, 1.5), 1.0)
    assert len(times) == 6 and closing.tolist() == [True, False] * 3
    # each closing comes after its grasp starts and before it opens again
    assert all(c < x < o for x, (c, o) in zip(times[::2], GRASPS))
    assert event_kind("PSM2", True) == "PSM2 closes" and event_kind("PSM1", False) == "PSM1 opens"


def test_a_reference_labelled_at_its_openings_confirms_them_and_not_its_closings():
    tr = grasps_trace(GRASPS, boundaries="openings")
    hits = event_hits(tr, SegmentationParams())
    assert hits == {"PSM2 closes": (3, 0), "PSM2 opens": (3, 3)}  # PSM1's jaw never moves: no event
    assert unconfirmed_kinds(hits) == ("PSM2 closes",)
    swapped = event_hits(grasps_trace(GRASPS, boundaries="closings"), SegmentationParams())
    assert unconfirmed_kinds(swapped) == ("PSM2 opens",)


def test_one_event_alone_or_one_confirmation_keeps_a_kind():
    assert MIN_EVENTS == 2
    assert unconfirmed_kinds({"PSM1 closes": (1, 0), "PSM1 opens": (5, 1), "PSM2 closes": (2, 0)}) == ("PSM2 closes",)
    assert unconfirmed_kinds({}) == ()


def test_the_segmentation_drops_the_unconfirmed_kind_in_every_recording():
    ref = grasps_trace(GRASPS, boundaries="openings")
    other = grasps_trace([(2.0, 7.0), (10.0, 13.0), (16.0, 20.0)], boundaries="none")
    every = identify([ref, other], [None, None], kinematic_params(jaw_events="all"))
    confirmed = identify([ref, other], [None, None], kinematic_params())
    assert confirmed.params.segmentation.dropped_events == ("PSM2 closes",)
    for all_events, kept, trace in zip(every.traces, confirmed.traces, (ref, other)):
        times, closing = jaw_transitions(trace.time, lowpass(trace.time, trace.arms["PSM2"].jaw, 1.5), 1.0)
        assert len(all_events.segmentation.changepoints) == 6
        # only the openings cut, where they cut with every event
        np.testing.assert_allclose(kept.segmentation.changepoints, times[~closing], atol=1.5 / RATE)
        assert set(kept.segmentation.changepoints) <= set(all_events.segmentation.changepoints)
    assert "PSM2 closes" in dropped_note(confirmed.params) and dropped_note(every.params) is None
    saved = json.loads(json.dumps(result_json(confirmed, "kinematic", [])))  # what result.json holds
    assert saved["parameters"]["segmentation"]["dropped_events"] == ["PSM2 closes"]


def test_nothing_is_dropped_without_labels_or_outside_prototype_mode():
    ref = grasps_trace(GRASPS)
    assert confirm_events(kinematic_params(), ref).segmentation.dropped_events == ("PSM2 closes",)
    assert confirm_events(kinematic_params(mode="unsupervised"), ref).segmentation.dropped_events == ()
    assert confirm_events(kinematic_params(), replace(ref, segments=None)).segmentation.dropped_events == ()
    assert confirm_events(kinematic_params(), None).segmentation.dropped_events == ()
    camera = IdentifyParams.for_inputs(kind="recordings", frames="twin")  # |d2| candidates: no jaw anchors
    assert confirm_events(camera, ref).segmentation.dropped_events == ()
    # a reference of seeds only: its labelled segments are not the actions' boundaries
    assert reference_params(kinematic_params(), seeds_only=True).jaw_events == "all"


def test_unsupervised_identification_cuts_at_every_event():
    ref = grasps_trace(GRASPS)
    ident = identify([ref], [None], kinematic_params(mode="unsupervised", n_classes=2))
    assert ident.params.segmentation.dropped_events == ()
    assert len(ident.traces[0].segmentation.changepoints) == 6


def test_the_batch_path_confirms_on_the_same_reference_as_one_process():
    ref, other = grasps_trace(GRASPS), grasps_trace([(2.0, 7.0)], boundaries="none")
    recs = [Recording("ref", "ref", trace=ref), Recording("other", "other", trace=other)]
    assert read_trace(recs[0]) is ref
    assert _confirmed(kinematic_params(), None, recs).segmentation.dropped_events == ("PSM2 closes",)
    assert _confirmed(kinematic_params(reference=1), None, recs).segmentation.dropped_events == ()  # unlabelled: all
    assert _confirmed(kinematic_params(jaw_events="all"), None, recs).segmentation.dropped_events == ()


def test_bad_values_are_refused_before_any_work():
    with pytest.raises(ParameterError, match="jaw_events"):
        kinematic_params(jaw_events="some")
    with pytest.raises(ParameterError, match="dropped_events"):
        SegmentationParams(dropped_events=("PSM2 grips",)).check()


def test_jigsaws_knot_tying_default_command_meets_its_targets(tmp_path, capsys):
    """``ringseg evaluate ../shared/data/jigsaws/Knot_Tying --frames kinematic``: the segment count
    within 0.7-1.3x of the gestures', edit and F1@10 >= 50, F1@25 >= 40, boundary P and R >= 50 %."""
    from conftest import shared_path

    from ringseg.cli import main

    folder = shared_path("jigsaws", "Knot_Tying")
    out = tmp_path / "kt.json"
    assert main(["evaluate", str(folder), "--frames", "kinematic", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "jaw events that cut nothing: PSM2 closes" in printed
    r = json.loads(out.read_text())
    found, true = r["segments"]["found"], r["segments"]["true"]
    assert 0.7 * true <= found <= 1.3 * true
    assert r["edit_score"] >= 50 and r["f1_at"]["10"] >= 50 and r["f1_at"]["25"] >= 40
    assert r["boundary"]["precision"] >= 50 and r["boundary"]["recall"] >= 50
