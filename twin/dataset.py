"""The paper's datasets, performed in the twin: Test A, Test B and Test C, with ``manifest.json``.

- ``test-a``: 9 executions in standard conditions, 3 by each operator profile (expert, intermediate,
  novice);
- ``test-b``: one standard execution (the paper's autonomous execution, learned from the same
  humans: by default the ``intermediate`` profile, ``autonomous`` on request) and 9 copies with
  Test B noise, beta = 0.01 ... 0.09; the labels carry over;
- ``test-c``: the noiseless standard execution of Test B, ``fallen``, ``occupied``, ``simultaneous``,
  by the same profile.

Every recording ``NAME.bag`` (or ``.mcap``) has ``NAME.labels.json`` and ``NAME.scene.json`` beside
it. ``manifest.json``: ``{"recordings": [{"path", "labels", "scene", "scenario", "operator", "seed",
"beta", "actions"}]}`` with paths relative to the dataset folder. Same seed, same bytes.

Recordings are written by a ``writer(trace, path, frames=...)`` given by the caller (the command line
passes :func:`ringseg.io.write_recording`), so the twin does not depend on the readers and writers.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ringseg.core.atomic import write_json
from ringseg.core.errors import InputFileError, ParameterError
from ringseg.core.model import Provenance, RGBDFrame, Trace
from ringseg.core.output import staged_folder
from ringseg.core.progress import progress
from ringseg.io.labels import labels_path_for
from ringseg.io.manifest import MANIFEST_NAME
from ringseg.io.scene import scene_path_for, write_scene
from twin.execute import RATE_HZ, Execution, arm_trace, execute
from twin.ik import ik
from twin.noise import perturb_poses
from twin.operators import get_operator
from twin.scenarios import make_scenario

KINDS: tuple[str, ...] = ("test-a", "test-b", "test-c")
OPERATORS: tuple[str, ...] = ("expert", "intermediate", "novice")
BETAS: tuple[float, ...] = tuple(round(0.01 * k, 2) for k in range(1, 10))
SUFFIXES = {"bag": ".bag", "mcap": ".mcap"}

Writer = Callable[..., Path]


@dataclass(frozen=True)
class Item:
    """One recording of a dataset: ``scenario`` by ``operator`` with ``seed``; ``beta`` for a noisy copy."""

    name: str
    scenario: str
    operator: str
    seed: int
    beta: float | None = None


#: Who performs Test B's and Test C's executions unless told otherwise.
DEFAULT_BC_OPERATOR = "intermediate"


def items(kind: str, seed: int, operator: str | None = None) -> list[Item]:
    """The recordings of dataset ``kind`` for ``seed``, in manifest order.

    ``operator``: the profile of Test B's and Test C's executions (default ``intermediate``); Test A
    always has 3 executions by each human profile, so it takes none."""
    if kind not in KINDS:
        raise ParameterError("dataset", f"expected one of {', '.join(KINDS)}, got {kind!r}")
    if operator is not None and kind == "test-a":
        raise ParameterError("--operator", "test-a is performed by the three human profiles; choose no operator")
    op = get_operator(operator or DEFAULT_BC_OPERATOR).name
    base = 1000 * int(seed)
    if kind == "test-a":
        return [Item(f"test-a-{3 * i + j + 1:02d}-standard-{op}", "standard", op, base + 3 * i + j)
                for i, op in enumerate(OPERATORS) for j in range(3)]
    reference = Item(f"test-b-00-standard-{op}", "standard", op, base + 100)
    if kind == "test-b":
        return [reference] + [Item(f"test-b-{k:02d}-standard-beta{b:.2f}", "standard", op,
                                   reference.seed, b) for k, b in enumerate(BETAS, start=1)]
    return [Item("test-c-01-standard", "standard", op, reference.seed),
            Item("test-c-02-fallen", "fallen", op, base + 201),
            Item("test-c-03-occupied", "occupied", op, base + 202),
            Item("test-c-04-simultaneous", "simultaneous", op, base + 203)]


def perform(item: Item, frames_hz: float | None = None) -> Execution:
    """Perform an item's scenario in the twin (the noiseless execution)."""
    return execute(make_scenario(item.scenario, item.seed), item.operator, item.seed, frames_hz=frames_hz)


def noisy_copy(ex: Execution, beta: float, seed: int) -> Trace:
    """A copy of ``ex``'s trace with Test B noise of level ``beta`` on both arms' poses and jaws; joints
    follow by inverse kinematics so the recording stays consistent; the labels carry over."""
    rng = np.random.default_rng([int(seed), int(round(beta * 1000)), 4099])
    arms = {}
    for name, arm in ex.trace.arms.items():
        T_rcm = np.asarray(ex.scenario.scene.board_from_rcm[name], dtype=float)
        T, jaw = perturb_poses(ex.pivot[name], arm.jaw, RATE_HZ, beta, rng)
        q = ik(np.linalg.inv(T_rcm)[None] @ T, q_ref=arm.joints[0], where=f"{name} (noise beta {beta})")
        arms[name] = arm_trace(name, q, jaw, T_rcm)
    return Trace(time=ex.trace.time, arms=arms, segments=ex.trace.segments,
                 source=Provenance(path=f"{ex.trace.source.path} + noise beta {beta}", format="memory"))


def write_execution(trace: Trace, ex: Execution, path: Path, writer: Writer,
                    frames: Sequence[RGBDFrame] = ()) -> dict[str, object]:
    """Write a recording, its labels (by the writer) and its scene beside it; the manifest entry."""
    writer(trace, path, frames=frames)
    if not labels_path_for(path).exists():
        raise InputFileError(path, "the writer wrote no labels sidecar")
    write_scene(ex.scenario.scene, scene_path_for(path))
    return {"path": path.name, "labels": labels_path_for(path).name, "scene": scene_path_for(path).name,
            "scenario": ex.scenario.name, "operator": ex.operator, "seed": ex.seed, "beta": None,
            "actions": len(trace.segments or ())}


def perform_and_write(group: Sequence[Item], folder: Path, writer: Writer, suffix: str,
                      frames_hz: float | None = None) -> list[dict[str, object]]:
    """Perform the one execution the items of ``group`` share (same scenario, operator and seed) and
    write each item's recording into ``folder`` (a noisy copy for an item with ``beta``, camera
    frames only on the noiseless one): their manifest entries. One task of :func:`make_dataset`."""
    ex = perform(group[0], frames_hz=frames_hz)
    entries = []
    for it in group:
        trace = ex.trace if it.beta is None else noisy_copy(ex, it.beta, it.seed)
        frames = ex.frames if it.beta is None else ()
        entry = write_execution(trace, ex, folder / f"{it.name}{suffix}", writer, frames=frames)
        entry["beta"] = it.beta
        entries.append(entry)
    return entries


Map = Callable[[Callable[[Any], Any], Sequence[Any], Sequence[str]], list[Any]]


def _in_order(fn: Callable[[Any], Any], jobs: Sequence[Any], names: Sequence[str], desc: str = "") -> list[Any]:
    return [fn(job) for job in progress(jobs, desc=desc)]


def make_dataset(kind: str, seed: int, out: str | Path, writer: Writer, *, fmt: str = "bag",
                 frames_hz: float | None = None, overwrite: bool = False, operator: str | None = None,
                 map_: Map | None = None) -> Path:
    """Perform and write dataset ``kind`` into folder ``out``; returns the path of ``manifest.json``.
    ``operator``: Test B's and C's profile (see :func:`items`). Each execution is one job
    (:func:`perform_and_write`), run by ``map_(fn, jobs, names) -> results`` (default: one after the
    other here; :func:`ringseg.batch.mapper` runs them on Dask workers, which must reach ``out``)."""
    if fmt not in SUFFIXES:
        raise ParameterError("--format", f"expected one of {', '.join(SUFFIXES)}, got {fmt!r}")
    groups: dict[tuple[str, str, int], list[Item]] = {}
    for it in items(kind, seed, operator):
        groups.setdefault((it.scenario, it.operator, it.seed), []).append(it)
    jobs = list(groups.values())
    out = Path(out)
    with staged_folder(out, overwrite=overwrite, last=(MANIFEST_NAME,)) as tmp:  # whole, or nothing
        job = functools.partial(perform_and_write, folder=tmp, writer=writer, suffix=SUFFIXES[fmt], frames_hz=frames_hz)
        if map_ is None:
            map_ = functools.partial(_in_order, desc=f"{kind} (seed {seed})")
        entries = [e for done in map_(job, jobs, [g[0].name for g in jobs]) for e in done]
        write_json(tmp / MANIFEST_NAME, {"kind": kind, "seed": int(seed), "recordings": entries})
    return out / MANIFEST_NAME


def summarize(entries: Iterable[dict[str, object]]) -> str:
    """One line per recording: name, scenario, operator, actions."""
    return "\n".join(f"{Path(str(e['path'])).name}: {e['scenario']} / {e['operator']}"
                     f"{'' if e.get('beta') is None else ' / beta ' + str(e['beta'])}, {e['actions']} actions"
                     for e in entries)
