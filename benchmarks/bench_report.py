"""The report's and the skills section's figures: time to render, per figure kind, on the demo's inputs.

Runs the demo once (``run_demo``, seed 1, a perception-check frame every 20 s, no replay pages) into a
temporary folder and keeps what it hands to the report: the :class:`~ringseg.report.html.ReportInputs`
and the dataset's measured skills. Then renders ``render_report`` and ``skills_section`` ``--repeat``
times each and prints the median wall and CPU seconds, the time per figure kind (calls, total and
mean seconds of the figure functions during the first render of each) and whether every render gave
the same bytes (the report is deterministic). Prints the load average: timings on a busy machine say little.

Run: ``python benchmarks/bench_report.py [--repeat 3] [--profile N]`` (``--profile N``: the N
costliest functions of one ``render_report`` + ``skills_section`` under cProfile).
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import os
import pstats
import statistics
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import ringseg.report.html as report_html
from ringseg.skills import plots as skill_plots
from ringseg.skills.html import skills_section
from ringseg.skills.inputs import dataset_executions
from ringseg.skills.measure import measure_all
from viewer import demo

#: The figure functions timed: (module, attribute name, label).
FIGURES = ((report_html, "strip_figure", "report: action strip"),
           (report_html, "signature_figure", "report: signature"),
           (report_html, "confusion_figure", "report: confusion"),
           (report_html, "perception_figure", "report: perception"),
           (skill_plots, "strip_figure", "skills: metric strip"),
           (skill_plots, "action_figure", "skills: per action"),
           (skill_plots, "timeline_figure", "skills: timelines"))


def demo_inputs(folder: Path) -> tuple[report_html.ReportInputs, list]:
    """The demo's report inputs and its dataset's measured skills (the demo run into ``folder``)."""
    captured: dict[str, report_html.ReportInputs] = {}
    write = demo.write_report

    def keep(path, inputs):
        captured["inputs"] = inputs
        return write(path, inputs)

    demo.write_report = keep
    try:
        demo.run_demo(folder, seed=1, perception_every=20.0, replays=False)
    finally:
        demo.write_report = write
    return captured["inputs"], measure_all(dataset_executions(folder / "test-c"))


@contextlib.contextmanager
def timed_figures(seconds: dict[str, list[float]]) -> Iterator[None]:
    """While inside, each call of a :data:`FIGURES` function appends its wall seconds to ``seconds[label]``."""
    saved = [(module, name, getattr(module, name)) for module, name, _ in FIGURES]

    def wrap(fn: Callable, label: str) -> Callable:
        def call(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                seconds[label].append(time.perf_counter() - t0)
        return call

    for (module, name, label), (_, _, fn) in zip(FIGURES, saved):
        setattr(module, name, wrap(fn, label))
    try:
        yield
    finally:
        for module, name, fn in saved:
            setattr(module, name, fn)


def bench(label: str, render: Callable[[], str], repeat: int, seconds: dict[str, list[float]]) -> None:
    """Render ``repeat`` times (the first with the figures timed); print the median and whether the
    bytes were the same every time."""
    runs, cpu, pages = [], [], []
    for k in range(repeat):
        with timed_figures(seconds) if k == 0 else contextlib.nullcontext():
            t0, c0 = time.perf_counter(), time.process_time()
            pages.append(render())
            runs.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
    same = all(p == pages[0] for p in pages)
    print(f"{label}: median {statistics.median(runs):.2f} s wall, {statistics.median(cpu):.2f} s CPU over {repeat} "
          f"(wall min {min(runs):.2f}, max {max(runs):.2f}); {len(pages[0]) / 1e6:.2f} MB; same bytes every run: {same}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="renders of each (default 3)")
    ap.add_argument("--profile", type=int, default=0, help="print the N costliest functions under cProfile")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        inputs, skills = demo_inputs(Path(tmp) / "demo")
        print(f"demo inputs: {len(inputs.executions)} executions, {len(skills)} measured, "
              f"{time.perf_counter() - t0:.1f} s")
    print("load average: " + " ".join(f"{x:.2f}" for x in os.getloadavg()))
    seconds: dict[str, list[float]] = defaultdict(list)
    bench("render_report", lambda: report_html.render_report(inputs), args.repeat, seconds)
    bench("skills_section", lambda: skills_section(skills), args.repeat, seconds)
    for _, _, label in FIGURES:
        s = seconds.get(label, [])
        if s:
            print(f"  {label:22s} {len(s):3d} figures, {sum(s):6.2f} s, {sum(s) / len(s):.3f} s each")
    if args.profile:
        prof = cProfile.Profile()
        prof.enable()
        report_html.render_report(inputs)
        skills_section(skills)
        prof.disable()
        pstats.Stats(prof).sort_stats("cumulative").print_stats(args.profile)
    print("load average: " + " ".join(f"{x:.2f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main()
