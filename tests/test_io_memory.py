"""Reading a recording holds little more than the arrays it returns (docs/io.md, "Memory").

The peak traced memory (tracemalloc: numpy reports its buffers) of ``read_recording`` is measured
on two lengths of one two-arm 100 Hz trace; the growth of the peak between them, over the growth of
the arrays, is what a long recording costs per sample (fixed costs such as the type store and one
block of raw messages or text cancel out; blocks are made small so that both lengths span many).
It must stay within :data:`MARGINAL_LIMIT`.
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from ringseg.core.model import JOINT_NAMES, ArmTrace, Trace
from ringseg.io import read_recording, write_csv, write_recording

#: Peak bytes per array byte: the arrays themselves (1) plus the topics' stamps (0.2 for a two-arm
#: bag) and one topic's copy while it is split or paired; holding a whole buffer twice (a list of
#: blocks beside its concatenation, an arm's copies beside its topics) goes past it.
MARGINAL_LIMIT = 1.5
#: The two lengths (s) and the block (samples or rows) read at a time: 6 and 18 blocks of the
#: 100 Hz trace (the marginal of each format is within 0.01 of that of 60 s and 180 s in blocks of 1000).
LENGTHS_S = (30.0, 90.0)
BLOCK_ROWS = 500


def _trace(seconds: float) -> Trace:
    """A plausible two-arm 100 Hz trace (smooth joints, unit quaternions), made with numpy."""
    t = np.arange(int(seconds * 100)) / 100.0
    arms = {}
    for k, arm in enumerate(("PSM1", "PSM2")):
        w = 0.05 * (k + 1)
        s = np.sin(2 * np.pi * w * t)[:, None]
        joints = 0.3 * s * np.linspace(0.5, 1.0, 6)
        joints[:, 2] = 0.1 + 0.02 * s[:, 0]
        quat = np.hstack([0.2 * s, 0.1 * s, np.zeros_like(s), np.ones_like(s)])
        quat /= np.linalg.norm(quat, axis=1, keepdims=True)
        pos = 0.05 * np.hstack([s, np.cos(2 * np.pi * w * t)[:, None], s ** 2])
        arms[arm] = ArmTrace(arm, joints=joints, jaw=0.4 + 0.3 * s[:, 0], position=pos, orientation=quat,
                             local_position=pos + 0.01, local_orientation=quat.copy(), joint_names_recorded=JOINT_NAMES)
    return Trace(time=t, arms=arms)


def _array_bytes(trace: Trace) -> int:
    return trace.time.nbytes + sum(getattr(a, f).nbytes for a in trace.arms.values()
                                   for f in ("joints", "jaw", "position", "orientation", "local_position",
                                             "local_orientation"))


def _peak_and_arrays(path) -> tuple[int, int]:
    read_recording(path, labels=False)  # imports and caches first: they are not the reading's memory
    tracemalloc.start()
    try:
        trace = read_recording(path, labels=False)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return peak, _array_bytes(trace)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["run.bag", "run.mcap", "run.csv"])
def test_reading_memory_grows_like_the_arrays(tmp_path, monkeypatch, name):
    from ringseg.io import csvtrace, decode

    monkeypatch.setattr(csvtrace, "CHUNK_ROWS", BLOCK_ROWS)
    monkeypatch.setattr(decode, "BLOCK", BLOCK_ROWS)
    figures = []
    for seconds in LENGTHS_S:
        path = tmp_path / f"{seconds:.0f}{name}"
        trace = _trace(seconds)
        (write_csv if name.endswith(".csv") else write_recording)(trace, path)
        figures.append(_peak_and_arrays(path))
        assert figures[-1][1] == _array_bytes(trace)  # every array came back, at full length
    (p1, a1), (p2, a2) = figures
    marginal = (p2 - p1) / (a2 - a1)
    assert 1.0 <= marginal <= MARGINAL_LIMIT, f"{name}: {marginal:.2f} peak bytes per array byte"
