"""The demo (``ringseg demo``): the main job on the embedded default, from the twin to the report.

The twin performs the paper's Test C (standard, fallen, occupied, simultaneous), its camera is
rendered where the pipeline needs fluents, perception reads the frames, identification runs in
prototype mode and unsupervised beside it, and everything is evaluated against the true labels.
Writes ``DIR/report.html``, ``DIR/replays/<execution>.html``, ``DIR/result.json``
(``result_unsupervised.json``), ``DIR/evaluation.json`` (``evaluation_unsupervised.json``),
``DIR/perception/`` and the dataset in ``DIR/test-c/``.

It lives in ``viewer``, the one package that may use ``ringseg``, ``twin`` and the replay pages.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ringseg.core.atomic import write_json
from ringseg.core.errors import ParameterError, RingsegError
from ringseg.core.model import arm_columns, feature_names
from ringseg.core.output import check_output_folder, staged_folder
from ringseg.core.progress import progress, stage
from ringseg.evaluation.evaluate import confusion, evaluate, order_keys
from ringseg.identify.params import IdentifyParams
from ringseg.identify.pipeline import (
    Identification,
    TraceSegments,
    identify_segments,
    overlap_labels,
    segment_trace,
)
from ringseg.io import write_recording
from ringseg.io.inputs import load_inputs
from ringseg.io.result import result_json
from ringseg.perception.check import summary_text
from ringseg.report.figures import StripRow
from ringseg.report.html import ExecutionFigure, ReportInputs, write_report
from ringseg.skills.html import skills_section
from ringseg.skills.inputs import dataset_executions
from ringseg.skills.measure import measure_all
from twin.dataset import make_dataset
from twin.fluent_source import twin_sources
from twin.perception_check import check_recording
from viewer.from_twin import replay_page

#: What the demo writes into DIR; the only names it replaces with ``overwrite`` (moved in when complete).
OUTPUTS = ("test-c", "perception", "replays", "report.html", "result.json", "result_unsupervised.json",
           "evaluation.json", "evaluation_unsupervised.json")


@dataclass
class DemoRun:
    """What a demo run says: ``lines`` (its results, for stdout) and ``errors`` (steps that failed and
    were left out of the report, one line each)."""

    lines: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)

    def say(self, text: str) -> None:
        """Add ``text`` (one or more lines, a final newline dropped)."""
        self.lines.extend(text.rstrip("\n").split("\n"))


def _strip_rows(i: int, idents: dict[str, Identification]) -> list[StripRow]:
    """Track ``i``'s action strip: its true actions, then each mode's identified segments, misclassified
    when the true action overlapping them most differs (unsupervised: its label-free groups, not the
    names given to them for evaluation)."""
    first = next(iter(idents.values()))
    seg = first.traces[i]
    start = sum(len(t.bounds) for t in first.traces[:i])
    rows = [StripRow("true", [(a, b, lab) for a, b, lab, *_ in seg.truth], "truth")] if seg.truth else []
    for mode, ident in idents.items():
        idx = range(start, start + len(seg.bounds))
        if ident.ours.groups is not None:
            spans = [(a, b, f"group {ident.ours.groups[j]}") for (a, b), j in zip(seg.bounds, idx)]
            rows.append(StripRow(f"{mode} (groups)", spans, "groups"))
        else:
            spans = [(a, b, ident.ours.labels[j]) for (a, b), j in zip(seg.bounds, idx)]
            wrong = [t is not None and t != lab for (_, _, lab), t in zip(spans, overlap_labels(seg.bounds, seg.truth))]
            rows.append(StripRow(mode, spans, misclassified=wrong))
    return rows


def _figure(seg: TraceSegments, href: str, strip: list[StripRow]) -> ExecutionFigure:
    """The report's figure of one segmented execution (one arm's columns for a per-arm track)."""
    s = seg.segmentation
    true_cps = sorted({round(g[0], 6) for g in (seg.truth or ())})
    title = Path(seg.name).stem + (f" ({seg.track} track)" if seg.track else "")
    cols = arm_columns(seg.arms.index(seg.track)) if seg.track else slice(None)
    return ExecutionFigure(title, s.time, s.filtered[:, cols], feature_names(seg.arms)[cols], true_cps,
                           list(s.changepoints), list(s.removed_by_fluents), href, strip)


def _perception_check(recording: str, out: Path, shown: Path, every: float, run: DemoRun) -> dict | None:
    """The perception check of ``recording`` into ``out`` (noisy depth, a frame every ``every`` s),
    named ``shown`` in the lines; its summary, or None (and an error line) when it fails."""
    try:
        main, details = check_recording(recording, out, every=every, noise=True)
    except RingsegError as exc:
        run.errors.append(f"error: {exc}")
        return None
    run.say(summary_text(details["recording"], "twin", True, 0.5, main, details))
    run.say(f"  written {shown / 'perception.json'}")
    return main


def _replay_pages(names: Sequence[str], out: Path, shown: Path, run: DemoRun) -> dict[str, str]:
    """Recording name -> the path (relative to ``out``, named ``shown`` in the lines) of its replay
    page, for each page written."""
    hrefs = {}
    for name in progress(list(names), "replay pages"):
        page = out / "replays" / (Path(name).stem + ".html")
        try:
            replay_page(name, page, result=str(out / "result.json"))
        except RingsegError as exc:
            run.errors.append(f"error: {exc}")
            continue
        run.say(str(shown / page.relative_to(out)))
        hrefs[name] = str(page.relative_to(out))
    return hrefs


def run_demo(out: str | Path, *, seed: int = 1, overwrite: bool = False, perception_every: float = 4.0,
             replays: bool = True) -> DemoRun:
    """Run the demo into folder ``out`` (``seed`` of the simulated executions; a perception-check frame
    every ``perception_every`` s of the standard execution; ``replays``: write the replay pages).

    ``out`` must be new or empty; ``overwrite`` replaces the demo's own outputs (:data:`OUTPUTS`) in a
    folder that has them, nothing else. Everything is made in a staged folder
    (:func:`ringseg.core.output.staged_folder`) and moved in when complete: an error or an interrupt
    leaves ``out`` as it was. Returns what the run says.
    """
    if perception_every <= 0:
        raise ParameterError("--perception-every", f"expected a positive number of seconds, got {perception_every}")
    out = check_output_folder(out, overwrite=overwrite)
    with staged_folder(out, overwrite=overwrite, last=("report.html",)) as work:
        return _demo_into(work, out, seed, perception_every, replays)


def _final_name(name: str, work: Path, out: Path) -> str:
    """The name of recording ``name`` (made in the staged folder ``work``) once ``work`` is ``out``."""
    return str(out / Path(name).relative_to(work))


def _demo_into(work: Path, out: Path, seed: int, perception_every: float, replays: bool) -> DemoRun:
    """The demo written into ``work``, a staged folder that becomes ``out`` (the name its lines and the
    recordings' names in its results use)."""
    run = DemoRun()
    timings: dict[str, float] = {}
    t_all = time.perf_counter()

    stage("1/6 the twin performs Test C (standard, fallen, occupied, simultaneous)")
    t0 = time.perf_counter()
    manifest = make_dataset("test-c", seed, work / "test-c", write_recording)
    timings["simulate executions (twin)"] = time.perf_counter() - t0

    stage("2/6 segmentation with fluents from twin-rendered frames")
    inputs = load_inputs([manifest.parent])
    params = IdentifyParams.for_inputs(kind="dataset", frames="twin")
    segmented = []
    for trace, src, name in progress(list(zip(inputs.traces, twin_sources(inputs, render=True), inputs.names)),
                                     "segment"):
        segmented.extend(segment_trace(trace, src, params, _final_name(name, work, out)))
    timings["render + perceive frames (fluents)"] = sum(s.fluent_seconds for s in segmented)
    timings["segmentation + features"] = sum(s.seconds for s in segmented)

    stage("3/6 classification: prototype and unsupervised")
    t0 = time.perf_counter()
    idents = {"prototype": identify_segments(segmented, params),
              "unsupervised": identify_segments(segmented, dataclasses.replace(params, mode="unsupervised"))}
    timings["classification (both modes)"] = time.perf_counter() - t0

    stage("4/6 evaluation against the true labels")
    t0 = time.perf_counter()
    evaluations, confusions = {}, {}
    for mode, ident in idents.items():
        ev = order_keys(evaluate(ident))
        ev["frames"] = "twin"
        suffix = "" if mode == "prototype" else "_unsupervised"
        write_json(work / f"evaluation{suffix}.json", ev)
        write_json(work / f"result{suffix}.json", result_json(ident, "twin"))
        evaluations[mode] = ev
        confusions[mode] = confusion(ident.truth, ident.ours.labels, ident.classes)
    timings["evaluation"] = time.perf_counter() - t0

    stage("5/6 perception checked against the twin's truth")
    t0 = time.perf_counter()
    perception = _perception_check(inputs.names[0], work / "perception", out / "perception", perception_every, run)
    timings["perception check"] = time.perf_counter() - t0

    stage("6/6 replay pages and the report")
    t0 = time.perf_counter()
    hrefs = {_final_name(name, work, out): href
             for name, href in (_replay_pages(inputs.names, work, out, run) if replays else {}).items()}
    timings["replay pages"] = time.perf_counter() - t0

    figures = [_figure(seg, hrefs.get(seg.name, ""), _strip_rows(i, idents)) for i, seg in enumerate(segmented)]
    ev = evaluations["prototype"]
    notes = [result_json(idents["prototype"], "twin")["labels_used"].capitalize() + " (the authors' reading of the paper's k-NN).",
             "Unsupervised mode uses no labels; its groups are named only for evaluation, by the best one-to-one "
             "matching to the true actions.",
             f"Seed {seed}; dataset in {out / 'test-c'}."]
    t0 = time.perf_counter()
    skills_html = skills_section(measure_all(dataset_executions(manifest.parent)))  # the executions with each other
    timings["skills"] = time.perf_counter() - t0
    write_report(work / "report.html", ReportInputs(
        title="ringseg demo: Test C in the digital twin", dataset="test-c", evaluations=evaluations,
        confusion=confusions, executions=figures, perception=perception, timings_s=timings, notes=notes,
        skills_html=skills_html))

    total = time.perf_counter() - t_all
    f1 = ev["classification"]["ours"]["average"]["f1"]
    base = ev["classification"]["f1_only"]["average"]["f1"]
    ms = ev["matching_score"]["average"]
    uf1 = evaluations["unsupervised"]["classification"]["ours"]["average"]["f1"]
    run.say(f"ringseg demo: Test C, {len(inputs.traces)} executions, {ev['segments']['found']} segments found "
            f"({ev['segments']['true']} true), {total:.0f} s")
    run.say(f"  prototype mode: average F1 {f1:.2f} % (f1-only baseline {base:.2f} %, paper 66.95 %), "
            f"matching score {ms:.2f} % (paper 88.58 %)")
    run.say(f"  unsupervised mode: average F1 {uf1:.2f} %")
    if perception is not None:
        r = perception["ring_center_error_mm"]
        run.say(f"  perception: ring centre error median {r['median']} mm, fluent agreement {perception['fluent_agreement']}")
    run.say(f"  report: {out / 'report.html'}")
    if hrefs:
        run.say(f"  replays: {out / 'replays'}/")
    return run
