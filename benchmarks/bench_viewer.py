"""Viewer benchmark: page size and time-to-ready in headless Chromium for a 10-minute two-arm recording.

    python benchmarks/bench_viewer.py [--minutes 10] [--rate 100] [--replay]

Makes a two-arm trace (joints at ``--rate`` Hz inside the PSM limits, jaws, ~1 segment every 2 s per
arm, true labels with some disagreement), computes the jaw pivots with the twin's FK (or, with
``--replay``, runs the twin's full PyBullet replay), writes the page and loads it 3 times in headless
Chromium. Baseline in the same process: the same animation in meshcat's own clip format (one dict per
key frame), serialised with msgpack. Acceptance: page <= 10 MB and ready (navigation start to the first
frame drawn, the page's own clock) <= 1 s median, with the arms' meshes, trails and time axis in.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from viewer.from_twin import build_input  # noqa: E402
from ringseg.core.model import ACTIONS, ArmTrace, Segment, Trace  # noqa: E402
from ringseg.io.scene import default_scene  # noqa: E402
from twin.kinematics import fk  # noqa: E402
from viewer import browser  # noqa: E402
from viewer.live import animation_command  # noqa: E402
from viewer.page import pack_command, render  # noqa: E402


def synthetic_trace(minutes: float, rate: float, seed: int = 0) -> tuple[Trace, tuple[Segment, ...]]:
    """A smooth two-arm trace and identified segments (true labels attached to the trace)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, minutes * 60.0, 1.0 / rate)
    arms = {}
    for k, arm in enumerate(("PSM1", "PSM2")):
        w = rng.uniform(0.05, 0.3, 6)
        q = np.column_stack([0.3 * np.sin(w[0] * t + k), 0.25 * np.sin(w[1] * t), 0.12 + 0.03 * np.sin(w[2] * t),
                             1.0 * np.sin(w[3] * t), 0.5 * np.sin(w[4] * t), 0.4 * np.sin(w[5] * t)])
        arms[arm] = ArmTrace(name=arm, joints=q, jaw=0.5 + 0.4 * np.sin(0.7 * t + k))
    truth, ident = [], []
    for arm in arms:
        edges = np.cumsum(rng.uniform(0.5, 3.5, int(minutes * 60)))
        edges = np.r_[0.0, edges[edges < t[-1]], t[-1]]
        for a, b in zip(edges[:-1], edges[1:]):
            act = ACTIONS[rng.integers(len(ACTIONS))]
            truth.append(Segment(float(a), float(b), arm, act))
            wrong = rng.random() < 0.15
            ident.append(Segment(float(a), float(b), arm, ACTIONS[rng.integers(len(ACTIONS))] if wrong else act))
    return Trace(time=t, arms=arms, segments=tuple(truth)), tuple(ident)


def replay_by_fk(trace: Trace, scene) -> SimpleNamespace:
    """Jaw pivots by FK and rings resting where the scene starts them (no physics)."""
    n = len(trace.time)
    rings = {c: np.tile(np.r_[scene.initial_ring_center(c), 0, 0, 0, 1.0], (n, 1)) for c in scene.layout}
    piv = {a: scene.board_from_rcm[a] @ fk(trace.arms[a].joints) for a in trace.arms}
    return SimpleNamespace(time=trace.time, rings=rings, jaw_pivot=piv)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--rate", type=float, default=100.0, help="recording rate (Hz)")
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--replay", action="store_true", help="use twin.replay (PyBullet) instead of FK")
    ap.add_argument("--loads", type=int, default=3)
    args = ap.parse_args(argv)

    scene = default_scene()
    trace, ident = synthetic_trace(args.minutes, args.rate)
    t0 = time.perf_counter()
    if args.replay:
        from twin.replay import replay
        rep, how = replay(trace, scene), "twin.replay (PyBullet)"
    else:
        rep, how = replay_by_fk(trace, scene), "twin.kinematics.fk (no physics)"
    t_replay = time.perf_counter() - t0
    t0 = time.perf_counter()
    inp = build_input("bench.bag", trace, scene, rep, ident, args.fps)
    page = render(inp)
    t_build = time.perf_counter() - t0
    size_mb = len(page.encode()) / 1e6

    t0 = time.perf_counter()
    baseline = len(pack_command(animation_command(inp, fps=args.fps))) / 1e6
    t_base = time.perf_counter() - t0

    print(f"recording: {args.minutes:g} min, {len(trace.time)} samples at {args.rate:g} Hz, 2 arms, "
          f"{len(ident)} identified + {len(trace.segments)} true segments; poses by {how} in {t_replay:.1f} s")
    print(f"page: {size_mb:.2f} MB (limit 10), built in {t_build:.2f} s, animation at {args.fps:g} fps")
    print(f"baseline, meshcat clip format at the same fps (msgpack, not base64): {baseline:.2f} MB "
          f"(built in {t_base:.1f} s); ratio page/baseline = {size_mb / baseline:.2f}")
    missing = browser.available()
    if missing:
        print(f"headless Chromium not available ({missing}): no ready time measured")
        return 1
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "bench.html"
        path.write_text(page, encoding="utf-8")
        ready, wall = [], []
        with browser.chromium(1200, 900) as driver:
            for k in range(args.loads):
                driver.get("about:blank")  # a fresh document each time (a new #hash alone would not reload)
                browser.console_errors(driver)
                w0 = time.perf_counter()
                driver.get(path.as_uri() + f"#t={args.minutes * 30:.1f}")
                s = browser.wait_ready(driver, timeout_s=60)
                wall.append(time.perf_counter() - w0)
                ready.append(s["ready_ms"] / 1000)
                errors = browser.console_errors(driver)
                if errors:
                    print("console errors:", json.dumps(errors)[:500])
                    return 1
    print(f"ready in headless Chromium (navigation start -> first frame drawn, {args.loads} loads): "
          f"median {statistics.median(ready):.2f} s (limit 1), max {max(ready):.2f} s; "
          f"wall time of the load as the driver sees it, median {statistics.median(wall):.2f} s")
    ok = size_mb <= 10 and statistics.median(ready) <= 1.0
    print("acceptance:", "PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
