"""Many recordings on Dask (ringseg/batch/): a cluster of 2 single-threaded processes gives the serial
results, a corrupt recording fails alone, an existing cluster is used through --scheduler (with and
without --ship), a worker holds one item at a time, and Ctrl-C stops the cluster with every process
it started.

Every cluster here listens on 127.0.0.1 only and has 2 workers of 1 thread. One cluster, started by
this module, serves the tests that pass --scheduler; two tests start a local cluster of their own
(--workers 2), since that is what they test."""

from __future__ import annotations

import contextlib
import functools
import itertools
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import twin_dataset

from ringseg import batch
from ringseg.cli import main
from ringseg.core.errors import ParameterError

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("dask")]

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    """Test C, seed 0: 4 labelled recordings with their scenes (the run's shared copy; read only)."""
    return twin_dataset(tmp_path_factory, "test-c", seed=0)


@pytest.fixture(scope="module")
def scheduler() -> str:
    """The address of a cluster of 2 single-threaded worker processes on 127.0.0.1, for this module."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as cluster:
        yield cluster.scheduler_address


@pytest.fixture(scope="module")
def serial(dataset, tmp_path_factory) -> dict[str, Path]:
    """identify's result.json and evaluate's JSON of the dataset in this process (--workers 1)."""
    out = tmp_path_factory.mktemp("serial")
    assert main(["identify", str(dataset), "--frames", "truth", "--out", str(out / "result.json"),
                 "--workers", "1"]) == 0
    assert main(["evaluate", str(dataset), "--frames", "truth", "--json", str(out / "eval.json"),
                 "--workers", "1"]) == 0
    return {"identify": out / "result.json", "evaluate": out / "eval.json"}


def _without_timing(path: Path) -> dict:
    obj = json.loads(path.read_text())
    obj.pop("timing_ms", None)
    return obj


def test_the_suite_runs_in_process_and_the_default_is_one_worker_per_core(monkeypatch):
    assert batch.run_each(abs, [-1, -2, 3], ["a", "b", "c"]).workers == 0  # RINGSEG_WORKERS=1: no cluster
    monkeypatch.delenv(batch.WORKERS_ENV)
    assert batch.default_workers() == len(os.sched_getaffinity(0))
    monkeypatch.setenv(batch.WORKERS_ENV, "0")
    with pytest.raises(ParameterError, match="RINGSEG_WORKERS"):
        batch.default_workers()


def test_evaluate_and_identify_on_a_cluster_are_the_serial_result(dataset, scheduler, serial, tmp_path, capsys):
    out = tmp_path / "eval.json"
    assert main(["evaluate", str(dataset), "--frames", "truth", "--json", str(out), "--scheduler", scheduler]) == 0
    assert _without_timing(out) == _without_timing(serial["evaluate"])
    for ship in ([], ["--ship"]):  # read where they lie, or sent as bytes: result.json the same bytes
        out = tmp_path / f"result{len(ship)}.json"
        assert main(["identify", str(dataset), "--frames", "truth", "--out", str(out), "--scheduler", scheduler]
                    + ship) == 0
        assert out.read_bytes() == serial["identify"].read_bytes()
    assert "[#" not in capsys.readouterr().out  # Dask's bar only on a terminal


def test_a_corrupt_recording_fails_alone(dataset, scheduler, serial, tmp_path, capsys):
    folder = tmp_path / "mixed"
    shutil.copytree(dataset, folder)
    bad = folder / "test-c-02-fallen.bag"
    bad.write_bytes(bad.read_bytes()[:5000])  # truncated
    capsys.readouterr()
    out = tmp_path / "result.json"
    assert main(["identify", str(folder), "--frames", "truth", "--out", str(out), "--scheduler", scheduler]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and err[0].startswith(f"error: {bad}: "), err
    assert err[1] == f"error: 1 of 4 recordings failed: {bad}"
    good = {str(p) for p in sorted(folder.glob("*.bag")) if p != bad}
    assert {s["recording"] for s in json.loads(out.read_text())["segments"]} == good  # nothing of the bad one
    ev = tmp_path / "eval.json"
    assert main(["evaluate", str(folder), "--frames", "truth", "--json", str(ev), "--scheduler", scheduler]) == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == f"error: 1 of 4 recordings failed: {bad}"
    assert ev.is_file()


def test_ship_needs_a_scheduler(dataset, tmp_path, capsys):
    out = tmp_path / "x.json"
    assert main(["identify", str(dataset), "--out", str(out), "--ship"]) == 2
    assert "error: --ship: " in capsys.readouterr().err and not out.exists()


def test_a_local_cluster_of_its_own_gives_the_same_bytes_and_says_nothing(dataset, serial, tmp_path, monkeypatch,
                                                                           capfd):
    started, pids = [], []
    own = batch.cluster.local_cluster

    @contextlib.contextmanager
    def spied(n: int):
        started.append(n)
        with own(n) as client:
            pids.extend(client.run(os.getpid).values())  # the worker processes
            yield client

    monkeypatch.setattr(batch.cluster, "local_cluster", spied)
    out = tmp_path / "result.json"
    capfd.readouterr()
    assert main(["identify", str(dataset), "--frames", "truth", "--out", str(out), "--workers", "2"]) == 0
    assert started == [2] and len(pids) == 2
    assert out.read_bytes() == serial["identify"].read_bytes()
    deadline = time.monotonic() + 30  # a closing worker's last words, if any, reach the shared stderr
    while time.monotonic() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.05)
    assert not [p for p in pids if _alive(p)], "workers left behind"
    assert capfd.readouterr().err == ""  # the workers' and the scheduler's logs included


def _stamp(item: int, folder: str) -> int:
    """A task that records which process ran it, when (start, end) and its malloc trim setting."""
    t0 = time.time()
    time.sleep(0.2)
    (Path(folder) / f"{item}.json").write_text(json.dumps([os.getpid(), t0, time.time(),
                                                            os.environ.get("MALLOC_TRIM_THRESHOLD_")]))
    return item * item


def test_each_worker_holds_one_item_at_a_time_and_allocates_as_this_process(tmp_path, monkeypatch):
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    done = batch.run_each(functools.partial(_stamp, folder=str(tmp_path)), list(range(6)), [str(i) for i in range(6)],
                          workers=2)
    assert done.results == [i * i for i in range(6)] and not done.failures and done.workers == 2
    runs: dict[int, list] = {}
    for f in tmp_path.glob("*.json"):
        pid, t0, t1, trim = json.loads(f.read_text())
        runs.setdefault(pid, []).append((t0, t1))
        assert trim is None  # glibc's adaptive mmap threshold, as in this process
    assert len(runs) == 2 and len(done.peak_mb) == 2  # both workers worked
    for spans in runs.values():
        spans.sort()
        assert all(a[1] <= b[0] for a, b in itertools.pairwise(spans)), spans  # never two at once


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is gone but for its parent's wait
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"
    except (OSError, IndexError):
        return False


def _replays(process) -> bool:
    """Whether ``process`` (psutil) has loaded PyBullet: a worker at work on a twin recording (its
    memory map lists PyBullet's library; /proc/PID/maps is read, not the slower per-mapping smaps)."""
    try:
        return "pybullet" in Path(f"/proc/{process.pid}/maps").read_text()
    except OSError:
        return False


def test_ctrl_c_stops_the_cluster_and_its_processes(dataset, tmp_path):
    import psutil

    out = tmp_path / "result.json"
    env = dict(os.environ, RINGSEG_WORKERS="2", PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "ringseg", "identify", str(dataset), "--frames", "twin",
                             "--out", str(out)], env=env, cwd=tmp_path, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        pids: set[int] = set()
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and proc.poll() is None:  # until a worker replays in the twin
            kids = psutil.Process(proc.pid).children(recursive=True)
            pids |= {k.pid for k in kids}
            if len(pids) >= 2 and any(_replays(k) for k in kids):
                break
            time.sleep(0.1)
        assert proc.poll() is None and len(pids) >= 2, "the cluster did not start in time"
        pids |= {k.pid for k in psutil.Process(proc.pid).children(recursive=True)}
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the terminal signals the whole foreground group
        _, err = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, err.decode()
    assert b"error: interrupted" in err and b"Traceback" not in err, err.decode()
    assert not out.exists()
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.05)
    assert not [p for p in pids if _alive(p)], "processes left behind"
