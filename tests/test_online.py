"""Online identification: the fixed-lag filters against their offline counterparts, a segment
decided at the right time on a synthetic stream, bounded buffers, bad samples mid-stream."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import sosfiltfilt

from ringseg.core.model import Signature
from ringseg.identify.segmentation import SegmentationParams, segment_signature
from ringseg.identify.signal import lowpass_sos
from ringseg.online.filters import FixedLagLowpass, Window
from ringseg.online.records import ReferenceScales, StreamError
from ringseg.online.stream import OnlineSegmenter

FS = 100.0


def _stream(filt, x: np.ndarray, chunk: int = 17) -> list[np.ndarray]:
    return [filt.push(x[i:i + chunk]) for i in range(0, len(x), chunk)]


@pytest.mark.parametrize("shape", ["step", "ramp"])
def test_fixed_lag_lowpass_matches_zero_phase_filter_after_its_lag(shape):
    t = np.arange(2000) / FS
    x = (t >= 8.0).astype(float) if shape == "step" else np.clip((t - 8.0) / 4.0, 0.0, 1.0)
    x = np.column_stack([x, 2 * x])
    ref = sosfiltfilt(lowpass_sos(2, 1.5, FS), x, axis=0)
    errs = {}
    for lag_s in (0.3, 0.5, 0.7):
        lag = int(lag_s * FS)
        f = FixedLagLowpass(1.5, 2, FS, capacity=400)
        settled = np.full_like(x, np.nan)
        for i in range(0, len(x), 17):
            f.push(x[i:i + 17])
            y = f.smoothed(400)
            assert len(y) == min(400, f.end_)
            lo, hi, off = max(f.end_ - lag - len(x[i:i + 17]), 0), f.end_ - lag, f.end_ - len(y)
            if hi > lo:  # the samples that became lag old with this push
                settled[lo:hi] = y[lo - off:hi - off]
        err = np.nanmax(np.abs(settled - ref)[300:-300])
        errs[lag_s] = err
    # the error comes from the finite backward pass: it falls with the lag
    assert errs[0.3] > errs[0.5] > errs[0.7]
    assert errs[0.5] < (0.035 if shape == "step" else 0.003)  # exp(-6.7 x 0.5) = 3.5 %
    assert errs[0.7] < (0.01 if shape == "step" else 0.001)


def test_window_keeps_the_newest_rows_in_bounded_memory():
    w = Window(100, 2)
    size = w.nbytes()
    for i in range(0, 10_000, 13):
        rows = np.arange(i, i + 13, dtype=float)[:, None].repeat(2, axis=1)
        w.append(rows)
    assert w.nbytes() == size
    v = w.view()
    assert 100 <= len(v) <= 200
    assert v[-1, 0] == 10_000 + 13 - (10_000 % 13 or 13) - 1 or v[-1, 0] == w.end_ - 1
    assert v[0, 0] == w.start_ and v[-1, 0] == w.end_ - 1


def _moves(duration: float = 20.0) -> Signature:
    """Arm 1's x moves 5 cm by a smooth (minimum-jerk) motion over 3-5 s and back over 11-13 s."""
    t = np.arange(0.0, duration, 1.0 / FS)
    values = np.zeros((len(t), 16))
    values[:, [6, 14]] = 1.0  # quaternions w = 1
    values[:, 0] = 0.1

    def mj(a, b):
        s = np.clip((t - a) / (b - a), 0, 1)
        return 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5

    values[:, 0] += 0.05 * (mj(3.0, 5.0) - mj(11.0, 13.0))
    rng = np.random.default_rng(0)
    values[:, [1, 2, 9, 10]] = 0.05 + 1e-5 * rng.standard_normal((len(t), 4))
    return Signature(t, values, ("PSM1", "PSM2"), ())


def test_a_segment_is_decided_at_the_stated_lag_and_agrees_with_offline():
    sig = _moves()
    params = SegmentationParams(tracks="joint")
    offline = segment_signature(sig, None, params).changepoints
    seg = OnlineSegmenter(ReferenceScales.of(sig, params), params)
    decided = []
    for i in range(0, len(sig.time), 10):
        for s in seg.push(sig.time[i:i + 10], sig.values[i:i + 10]):
            decided.append(s)
    decided += seg.close()
    ends = [s.end for s in decided[:-1]]
    assert len(ends) == len(offline) >= 2
    assert np.allclose(ends, offline, atol=0.05)
    bound = seg.lag_s + 0.1 + seg.lookahead_s + seg.horizon_s + seg.hop_s + 0.02
    for s in decided[:-1]:
        assert 0.9 * (seg.lag_s + seg.lookahead_s + seg.horizon_s) <= s.decided_at - s.end <= bound
    assert decided[-1].end == pytest.approx(sig.time[-1])
    starts = [s.start for s in decided]
    assert starts[0] == 0.0 and starts[1:] == ends


def test_bad_samples_mid_stream_are_named_with_their_time():
    sig = _moves(6.0)
    params = SegmentationParams(tracks="joint")
    seg = OnlineSegmenter(ReferenceScales.of(sig, params), params)
    seg.push(sig.time[:100], sig.values[:100])
    with pytest.raises(StreamError, match=r"backwards.*0\.500 s"):
        seg.push(sig.time[50:60], sig.values[50:60])
    with pytest.raises(StreamError, match=r"gap of 2\.00 s before 2\.990 s"):
        seg.push(sig.time[299:310], sig.values[299:310])
    # the stream goes on after a refused chunk
    assert seg.push(sig.time[100:200], sig.values[100:200]) == []


def test_play_releases_chunks_at_the_rate_and_json_lines_are_whole(tmp_path):
    import json
    from types import SimpleNamespace

    from ringseg.online.follow import JsonLines, play

    sig = _moves(3.0)
    trace = SimpleNamespace(signature=lambda allow_missing=True: sig)
    now = [0.0]
    waits = []

    def sleep(s):
        waits.append(s)
        now[0] += s

    chunks = list(play(trace, rate=2.0, chunk_s=0.5, clock=lambda: now[0], sleep=sleep))
    assert sum(len(t) for t, _ in chunks) == len(sig.time)
    assert now[0] == pytest.approx((sig.time[-1] - sig.time[0]) / 2.0)  # 3 s of stream in 1.5 s
    assert len(list(play(trace, rate=0.0, chunk_s=0.5, sleep=lambda s: pytest.fail("slept")))) == len(chunks)
    out = JsonLines(tmp_path / "s.jsonl")
    for i in range(50):
        out.write({"i": i, "action": "grasp"})
        text = (tmp_path / "s.jsonl").read_text()
        assert text.endswith("\n") and len(text.splitlines()) == i + 1  # flushed whole, line by line
    out.close()
    assert [json.loads(x)["i"] for x in (tmp_path / "s.jsonl").read_text().splitlines()] == list(range(50))
