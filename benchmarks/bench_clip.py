"""Clip benchmark: milliseconds per frame to render, label and encode a clip of the twin, per view.

    python benchmarks/bench_clip.py [--seconds 4] [--views camera overview psm1 psm2]

A smooth two-arm trace at 100 Hz in the default scene (joints inside the PSM limits, jaws opening and
closing) is replayed once by the twin; then for each view a ``--seconds`` clip at 30 fps is rendered
(mesh PSMs; the camera view the primitive ones), labelled and written as mp4v. Acceptance: at least real
time, <= 33 ms a frame. Prints the machine's load average beside the figures (the cores are shared).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ringseg.core.model import ArmTrace, Trace  # noqa: E402
from ringseg.io.scene import default_scene  # noqa: E402
from twin.clip import ClipRenderer, burn_labels, frame_times, write_video  # noqa: E402
from twin.clip_views import VIEWS  # noqa: E402
from twin.replay import replay  # noqa: E402
from viewer.timeline import ACTION_COLORS  # noqa: E402

LIMIT_MS = 1000.0 / 30


def two_arm_trace(seconds: float, rate: float = 100.0) -> Trace:
    """A smooth two-arm trace of ``seconds`` s at ``rate`` Hz."""
    t = np.arange(0.0, seconds, 1.0 / rate)
    arms = {}
    for k, arm in enumerate(("PSM1", "PSM2")):
        q = np.column_stack([0.3 * np.sin(0.4 * t + k), 0.25 * np.sin(0.3 * t + k), 0.12 + 0.03 * np.sin(t),
                             np.sin(0.5 * t), 0.5 * np.sin(0.7 * t), 0.4 * np.sin(0.6 * t)])
        arms[arm] = ArmTrace(name=arm, joints=q, jaw=0.5 + 0.4 * np.sin(0.7 * t + k))
    return Trace(time=t, arms=arms)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=4.0)
    p.add_argument("--views", nargs="+", default=list(VIEWS), choices=VIEWS)
    args = p.parse_args(argv)
    scene = default_scene()
    trace = two_arm_trace(args.seconds + 1.0)
    t0 = time.perf_counter()
    replayed = replay(trace, scene, progress=False)
    print(f"replay of {len(trace.time)} samples: {time.perf_counter() - t0:.2f} s; load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    times = frame_times(0.5, 0.5 + args.seconds)
    worst = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for view in args.views:
            with ClipRenderer(trace, scene, replayed, view) as r:
                r.render(0.5)  # the first frame makes the board's layer (fixed views)
                t0, c0 = time.perf_counter(), time.process_time()
                rendered = [r.render(float(t)) for t in times]
                render_ms = (time.perf_counter() - t0) / len(times) * 1000
                t1 = time.perf_counter()
                write_video(Path(tmp) / f"{view}.mp4",
                            (burn_labels(img, float(t), [("PSM1", "grasp")], ACTION_COLORS) for img, t in zip(rendered, times)))
                encode_ms = (time.perf_counter() - t1) / len(times) * 1000
                cpu_ms = (time.process_time() - c0) / len(times) * 1000
            total = render_ms + encode_ms
            worst = max(worst, total)
            h, w = rendered[0].shape[:2]
            print(f"{view:9s} {w}x{h}: {render_ms:6.1f} ms/frame rendering + {encode_ms:5.1f} ms labels and mp4v = "
                  f"{total:6.1f} ms/frame wall ({'real time' if total <= LIMIT_MS else 'slower than real time'}), "
                  f"{cpu_ms:6.1f} ms/frame of CPU")
    print(f"worst view {worst:.1f} ms/frame wall (limit {LIMIT_MS:.1f}); load average now {os.getloadavg()[0]:.1f}: "
          f"with the cores shared, the CPU time a frame takes is the figure to compare with the limit")
    return 0


if __name__ == "__main__":
    sys.exit(main())
