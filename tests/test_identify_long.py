"""A trace longer than the size limits (column-by-column signals, features over runs of segments)
against the whole-array path on the same trace: the same numbers."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ringseg.identify import peaks, pipeline, segmentation, signal
from ringseg.identify.params import IdentifyParams
from ringseg.identify.segmentation import changepoint_features, segment_signature
from ringseg.identify.tracks import arm_signature
from twin.example import example_trace

FEATURES = ("f1", "f2", "f3", "duration", "acting", "extent")


@pytest.fixture(scope="module")
def trace():
    tr, _ = example_trace(seconds=90.0, rate_hz=100.0, seed=3, frames_hz=0)
    return tr


def _long(monkeypatch, samples: int = 2000, block: int = 700) -> None:
    """Every trace above ``samples`` takes the long path; features over runs of ``block`` samples."""
    monkeypatch.setattr(signal, "LONG_SAMPLES", samples)
    monkeypatch.setattr(segmentation, "LONG_SAMPLES", samples)
    monkeypatch.setattr(pipeline, "HELD_SAMPLES", samples)
    monkeypatch.setattr(pipeline, "FEATURE_BLOCK", block)
    monkeypatch.setattr(peaks, "ROW_BLOCK", block)


@pytest.mark.parametrize("slot", [None, 0, 1])
def test_long_segmentation_equals_the_whole_array_one(trace, monkeypatch, slot):
    params = IdentifyParams.for_inputs(kind="recordings", frames="none", mode="unsupervised").segmentation
    sig = trace.signature(allow_missing=True)
    if slot is not None:
        sig = arm_signature(sig, slot)
    whole = segment_signature(sig, None, params)
    _long(monkeypatch)
    long = segment_signature(sig, None, params)
    assert len(whole.changepoints) > 5
    np.testing.assert_array_equal(long.filtered, whole.filtered)
    np.testing.assert_array_equal(long.active, whole.active)
    act = whole.active
    if slot is not None:  # the other arm is held still: its 8 features are idle
        assert not act[8 * (1 - slot):8 * (2 - slot)].any()
    np.testing.assert_array_equal(long.d2[:, act], whole.d2[:, act])
    assert not long.d2[:, ~act].any()  # idle features: no second derivative computed
    for name in ("candidates", "spaced", "changepoints"):
        np.testing.assert_array_equal(getattr(long, name), getattr(whole, name))
    assert changepoint_features(long, params) == changepoint_features(whole, params)
    assert any(changepoint_features(whole, params))  # each cut names what made it


@pytest.mark.parametrize("tracks", ["apart", "joint"])
def test_long_track_features_equal_the_whole_array_ones(trace, monkeypatch, tracks):
    params = IdentifyParams.for_inputs(kind="recordings", frames="none", mode="unsupervised")
    params = replace(params, segmentation=replace(params.segmentation, tracks=tracks))
    whole = pipeline.segment_trace(trace, None, params)
    _long(monkeypatch)
    long = pipeline.segment_trace(trace, None, params)
    assert len(long) == len(whole) == (2 if tracks == "apart" else 1)
    for w, lo in zip(whole, long):
        assert len(w.bounds) > 10 and lo.bounds == w.bounds and lo.track == w.track
        assert w.cuts is None and lo.segmentation.filtered is None and lo.segmentation.d2 is None
        assert lo.cuts == changepoint_features(w.segmentation, params.segmentation) and any(lo.cuts)
        for name in FEATURES:
            np.testing.assert_array_equal(getattr(lo.features, name), getattr(w.features, name), err_msg=name)


@pytest.mark.parametrize("placement", ["peak", "motion"])
def test_peaks_found_a_block_of_rows_at_a_time_are_those_of_one_block(trace, monkeypatch, placement):
    params = replace(IdentifyParams.for_inputs(kind="recordings", frames="none").segmentation, placement=placement,
                     speed_gate=0.0)
    seg = segment_signature(trace.signature(allow_missing=True), None, params)
    velocity = peaks.placement_velocity(seg.time, seg.filtered, params)
    whole = peaks.feature_peaks(seg.d2, params, seg.active, velocity)
    monkeypatch.setattr(peaks, "ROW_BLOCK", 333)  # 9,000 rows in 28 blocks
    blocks = peaks.feature_peaks(seg.d2, params, seg.active, velocity)
    assert sum(len(i) for _, i, _ in whole) > 20
    assert [j for j, _, _ in blocks] == [j for j, _, _ in whole]
    for (_, i1, s1), (_, i2, s2) in zip(blocks, whole):
        np.testing.assert_array_equal(i1, i2)
        np.testing.assert_array_equal(s1, s2)


def test_long_track_with_fluents_equals_the_whole_array_one(trace, monkeypatch):
    """Each arm's track filtered by its own fluents and given its own f2, on either path."""
    from ringseg.fluents.kinematic import KinematicFluents

    params = IdentifyParams.for_inputs(kind="recordings", frames="kinematic", mode="unsupervised")
    params = replace(params, segmentation=replace(params.segmentation, tracks="apart"))
    whole = pipeline.segment_trace(trace, KinematicFluents(trace), params)
    _long(monkeypatch)
    long = pipeline.segment_trace(trace, KinematicFluents(trace), params)
    assert [t.track for t in long] == [t.track for t in whole] == ["PSM1", "PSM2"]
    for w, lo in zip(whole, long):
        assert lo.bounds == w.bounds and lo.fluents == w.fluents and any(w.fluents)
        assert lo.segmentation.removed_by_fluents.tolist() == w.segmentation.removed_by_fluents.tolist()
        for name in FEATURES:
            np.testing.assert_array_equal(getattr(lo.features, name), getattr(w.features, name), err_msg=name)


def test_a_long_signature_is_low_passed_in_its_own_array(trace, monkeypatch):
    params = IdentifyParams.for_inputs(kind="recordings", frames="none", mode="unsupervised").segmentation
    sig = arm_signature(trace.signature(allow_missing=True), 0)
    raw = sig.values.copy()
    short = segment_signature(sig, None, params, overwrite=True)
    np.testing.assert_array_equal(sig.values, raw)  # a short trace: the values are left as they are
    _long(monkeypatch)
    kept = segment_signature(sig, None, params)
    np.testing.assert_array_equal(sig.values, raw)
    over = segment_signature(sig, None, params, overwrite=True)
    assert over.filtered is sig.values  # no second (n, 16) array
    np.testing.assert_array_equal(over.filtered, kept.filtered)
    np.testing.assert_array_equal(kept.filtered, short.filtered)
    np.testing.assert_array_equal(over.active, kept.active)
    np.testing.assert_array_equal(over.changepoints, kept.changepoints)


@pytest.mark.parametrize("slot", [None, 0, 1])
def test_a_long_tracks_rows_are_those_of_its_signature(trace, slot):
    from ringseg.identify.longtrack import track_rows, track_signature

    whole = track_signature(trace, slot).values
    for lo, hi in ((0, 1), (0, 500), (1234, 4321), (len(whole) - 7, len(whole))):
        np.testing.assert_array_equal(track_rows(trace, slot, lo, hi), whole[lo:hi])
    if slot is not None:  # the other arm held at the trace's first row, whatever the rows asked
        other = slice(8 * (1 - slot), 8 * (2 - slot))
        np.testing.assert_array_equal(track_rows(trace, slot, 4000, 4010)[:, other],
                                      np.broadcast_to(whole[0, other], (10, 8)))


@pytest.mark.parametrize("steps", ["equal", "jittered"])
def test_the_velocity_at_some_samples_is_np_gradients(steps):
    rng = np.random.default_rng(5)
    time = np.arange(3000) / 64 if steps == "equal" else np.cumsum(rng.uniform(0.009, 0.011, 3000))
    assert signal.equal_steps(time) == (steps == "equal")
    f = np.cumsum(rng.normal(size=3000))
    samples = np.r_[1, rng.integers(1, 2999, 200), 2998]
    np.testing.assert_array_equal(signal.gradient_at(f, time, samples, signal.equal_steps(time)),
                                  np.gradient(f, time)[samples])
