"""Shared fixtures. Real data lives in ../shared/data and is read in place, never copied."""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

import pytest

# The commands that take many recordings run them in this process unless a test asks for workers
# (tests/test_batch.py): the suite already uses both cores, and a cluster per command would slow it.
# Set, not defaulted: a RINGSEG_WORKERS of the developer's shell must not start clusters in the suite.
os.environ["RINGSEG_WORKERS"] = "1"

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"


def need_chromium(module: bool = False) -> None:
    """Skip the test (or, with ``module``, the whole module) when headless Chromium is absent."""
    from viewer import browser

    missing = browser.available()
    if missing:
        pytest.skip(f"headless Chromium not available: {missing} missing (.ci/run installs them)",
                    allow_module_level=module)


def shared_path(*parts: str) -> Path:
    """Path inside ../shared/data; the calling test is skipped with a reason when it is absent."""
    p = SHARED_DATA.joinpath(*parts)
    if not p.exists():
        pytest.skip(f"real data not available: {p} is absent (it sits beside the project in CI)")
    return p


@pytest.fixture
def shared():
    return shared_path


def run_folder(tmp_path_factory, name: str) -> Path:
    """A folder ``name`` shared by every worker of this pytest run (pytest-xdist's workers each have
    their own basetemp inside the run's one; a run without workers has only its own)."""
    base = tmp_path_factory.getbasetemp()
    root = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    folder = root / name
    folder.mkdir(exist_ok=True)
    return folder


def twin_dataset(tmp_path_factory, kind: str, seed: int = 0) -> Path:
    """The folder of ``ringseg dataset kind --seed seed``, made once per pytest run and shared by its
    workers (same seed, same bytes: every test reads the same dataset; none writes into it). The folder
    is named ``kind`` inside ``seed<seed>/`` (what tests/golden/golden.py reads)."""
    from ringseg.cli import main

    folder = run_folder(tmp_path_factory, "twin-datasets") / f"seed{seed}"
    folder.mkdir(exist_ok=True)
    out = folder / kind
    with open(folder / f".{kind}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # one worker makes it, the others wait and read it
        if not (out / "manifest.json").is_file():
            assert main(["dataset", kind, "--seed", str(seed), "--out", str(out)]) == 0
    return out


def write_ros1_bag(path: Path, topics: dict) -> Path:
    """A ROS 1 bag written by rosbags' own writer from {topic: (msgtype, [(log ns, msg), ...])}."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    with Writer(path) as w:
        for topic, (mt, msgs) in topics.items():
            c = w.add_connection(topic, mt, typestore=ts)
            for ns, m in msgs:
                w.write(c, ns, ts.serialize_ros1(m, mt))
    return path


def _group(item) -> str:
    mark = item.get_closest_marker("xdist_group")
    return mark.kwargs.get("name", mark.args[0] if mark.args else "default")


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist's ``loadgroup``, a test file's tests share one worker (their module
    fixtures are made once) unless a test names its own ``xdist_group``. The groups holding a test
    marked ``slow`` come first: the workers take groups in this order (``--no-loadscope-reorder``),
    so the long ones start at once and the short ones fill in at the end."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))
    slow = {_group(item) for item in items if item.get_closest_marker("slow")}
    items.sort(key=lambda item: _group(item) not in slow)
