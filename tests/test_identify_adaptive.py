"""Changepoints anchored at the recording's jaw events, on synthetic traces with a known number of
segments."""

from __future__ import annotations

import numpy as np

from ringseg.core.model import Signature
from ringseg.fluents.kinematic import lowpass
from ringseg.identify.adaptive import jaw_transitions
from ringseg.identify.params import IdentifyParams
from ringseg.identify.segmentation import SegmentationParams, segment_signature

RATE = 100.0


def minimum_jerk(t: np.ndarray, t0: float, t1: float, a: float, b: float) -> np.ndarray:
    s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    return a + (b - a) * (10 * s**3 - 15 * s**4 + 6 * s**5)


def moves_signature(amplitudes: list[float], move_s: float = 2.0, pause_s: float = 2.0,
                    noise: float = 2e-5, seed: int = 0) -> Signature:
    """PSM1 x: one minimum-jerk move of each amplitude (m), ``move_s`` long, after ``pause_s`` still;
    the other features constant, all with white noise (m)."""
    duration = len(amplitudes) * (move_s + pause_s) + pause_s
    t = np.arange(0.0, duration, 1.0 / RATE)
    v = np.zeros((len(t), 16))
    x, start = 0.05, pause_s
    for a in amplitudes:
        v[:, 0] += minimum_jerk(t, start, start + move_s, 0.0, a)
        start += move_s + pause_s
    v[:, 0] += x
    v[:, 1:3] = [-0.02, 0.08]
    v[:, 8:11] = [-0.05, 0.03, 0.08]
    v[:, 3:7] = v[:, 11:15] = [0.0, 0.0, 0.0, 1.0]
    v[:, 7] = v[:, 15] = 0.6
    v += np.random.default_rng(seed).normal(0.0, noise, v.shape)
    return Signature(t, v, ("PSM1", "PSM2"))


def jaw_signature(times: list[tuple[float, float]]) -> Signature:
    """A still trace, 12 s, whose PSM2 jaw closes (1 -> 0 rad over 0.5 s) at each (close, open) pair."""
    sig = moves_signature([], pause_s=12.0)
    jaw = np.ones(len(sig.time))
    for close, reopen in times:
        jaw = np.minimum(jaw, np.interp(sig.time, [close, close + 0.5, reopen, reopen + 0.5], [1, 0, 0, 1]))
    v = sig.values.copy()
    v[:, 15] = jaw
    return Signature(sig.time, v, sig.arms)


def jaw_events(time: np.ndarray, jaws: list[np.ndarray], min_dwell_s: float = 0.0) -> np.ndarray:
    """Sorted times (s) where any of ``jaws`` (low-passed, rad) closes or opens."""
    return np.sort(np.concatenate([jaw_transitions(time, jaw, min_dwell_s)[0] for jaw in jaws]))


def events_of(sig: Signature) -> np.ndarray:
    return jaw_events(sig.time, [lowpass(sig.time, sig.values[:, j], 1.5) for j in (7, 15)])


def test_jaw_events_are_each_closing_and_opening():
    sig = jaw_signature([(3.0, 6.0)])
    ev = events_of(sig)
    # the hysteresis thresholds at the thirds of the range: closing crosses 1/3 at 3.33 s, opening 2/3 at 6.33 s
    assert len(ev) == 2 and abs(ev[0] - 3.33) < 0.05 and abs(ev[1] - 6.33) < 0.05


def test_jaw_events_alone_cut_a_still_trace_into_their_count_plus_one():
    sig = jaw_signature([(2.0, 4.0), (6.5, 9.0)])
    seg = segment_signature(sig, params=SegmentationParams(anchors="jaw-only"))
    assert len(seg.bounds()) == 5
    assert np.allclose(seg.changepoints, events_of(sig))


def test_only_recordings_without_a_camera_are_anchored():
    assert IdentifyParams.for_inputs(frames="kinematic").segmentation.anchors == "jaw-only"
    assert IdentifyParams.for_inputs(kind="jigsaws", frames="none").segmentation.anchors == "jaw-only"
    for frames in ("twin", "truth", "recorded"):
        assert IdentifyParams.for_inputs(frames=frames).segmentation.anchors == "none"
    assert IdentifyParams.for_inputs(frames="none", preset="paper").segmentation.anchors == "none"


def test_jaw_only_anchors_drop_the_motion_candidates_where_a_jaw_moves():
    sig = jaw_signature([(3.0, 6.0)])
    v = sig.values.copy()
    v[:, 0] += minimum_jerk(sig.time, 7.5, 9.5, 0.0, 0.05)  # a large move 1.2 s after the opening
    moved = Signature(sig.time, v, sig.arms)
    both = segment_signature(moved, params=SegmentationParams())
    alone = segment_signature(moved, params=SegmentationParams(anchors="jaw-only"))
    assert len(both.bounds()) > 3
    assert len(alone.bounds()) == 3 and np.allclose(alone.changepoints, events_of(moved))


def test_jaw_only_anchors_keep_algorithm1_without_a_jaw_event():
    sig = moves_signature([0.05, 0.04, 0.06])
    plain = segment_signature(sig, params=SegmentationParams())
    alone = segment_signature(sig, params=SegmentationParams(anchors="jaw-only"))
    assert len(plain.changepoints) >= 3
    assert np.array_equal(alone.changepoints, plain.changepoints)


def test_a_jaw_blip_shorter_than_the_dwell_gives_no_event():
    sig = jaw_signature([(2.0, 2.6), (5.0, 9.0)])  # closed 0.6 s, then a 4 s grasp
    lowpassed = [lowpass(sig.time, sig.values[:, j], 1.5) for j in (7, 15)]
    every = jaw_events(sig.time, lowpassed)
    lasting = jaw_events(sig.time, lowpassed, min_dwell_s=1.0)
    assert len(every) == 4 and np.allclose(lasting, every[2:])
    seg = segment_signature(sig, params=SegmentationParams(anchors="jaw-only"))
    assert np.allclose(seg.changepoints, every[2:]) and len(seg.bounds()) == 3
