"""Many recordings on Dask (ringseg/batch.py): a LocalCluster of 2 single-threaded processes gives the
serial results, a corrupt recording fails alone, an existing cluster is used through --scheduler
(with and without --ship), and Ctrl-C stops the cluster with every process it started.

Every cluster here listens on 127.0.0.1 only, has 2 workers of 1 thread, and is closed by its test."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ringseg.cli import main

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("dask")]

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    """Test C, seed 0: 4 labelled recordings with their scenes."""
    from ringseg.io import write_recording
    from twin.dataset import make_dataset

    folder = tmp_path_factory.mktemp("batch") / "test-c"
    make_dataset("test-c", 0, folder, write_recording)
    return folder


def _without_timing(path: Path) -> dict:
    obj = json.loads(path.read_text())
    obj.pop("timing_ms", None)
    return obj


def test_evaluate_on_two_workers_is_the_serial_result(dataset, tmp_path, capsys):
    runs = {}
    for workers in ("1", "2"):
        out = tmp_path / f"eval-{workers}.json"
        assert main(["evaluate", str(dataset), "--frames", "truth", "--json", str(out), "--workers", workers]) == 0
        runs[workers] = out
    assert _without_timing(runs["1"]) == _without_timing(runs["2"])
    for workers in ("1", "2"):  # result.json: the same bytes
        assert main(["identify", str(dataset), "--frames", "truth", "--out", str(tmp_path / f"r{workers}.json"),
                     "--workers", workers]) == 0
    assert (tmp_path / "r1.json").read_bytes() == (tmp_path / "r2.json").read_bytes()


def test_a_corrupt_recording_fails_alone(dataset, tmp_path, capsys):
    import shutil

    folder = tmp_path / "mixed"
    shutil.copytree(dataset, folder)
    bad = folder / "test-c-02-fallen.bag"
    bad.write_bytes(bad.read_bytes()[:5000])  # truncated
    out = tmp_path / "result.json"
    assert main(["identify", str(folder), "--frames", "truth", "--out", str(out), "--workers", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith(f"error: {bad}: ") and len(err) == 2, err
    assert err[1] == f"error: 1 of 4 recordings failed: {bad}"
    names = {s["recording"] for s in json.loads(out.read_text())["segments"]}
    assert names == {str(p) for p in sorted(folder.glob("*.bag")) if p != bad}


def test_an_existing_cluster_through_scheduler_with_and_without_ship(dataset, tmp_path):
    from distributed import LocalCluster

    serial = tmp_path / "serial.json"
    assert main(["identify", str(dataset), "--frames", "truth", "--out", str(serial), "--workers", "1"]) == 0
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as cluster:
        for ship in ([], ["--ship"]):
            out = tmp_path / f"cluster{len(ship)}.json"
            assert main(["identify", str(dataset), "--frames", "truth", "--out", str(out),
                         "--scheduler", cluster.scheduler_address] + ship) == 0
            assert out.read_bytes() == serial.read_bytes()
    assert main(["identify", str(dataset), "--out", str(tmp_path / "x.json"), "--ship"]) == 2  # needs --scheduler


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is gone but for its parent's wait
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"
    except (OSError, IndexError):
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
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:  # until both workers run
            kids = psutil.Process(proc.pid).children(recursive=True)
            pids |= {k.pid for k in kids}
            if sum("distributed" in " ".join(k.cmdline()) or "spawn" in " ".join(k.cmdline()) for k in kids) >= 2:
                break
            time.sleep(0.3)
        assert proc.poll() is None and len(pids) >= 2, "the cluster did not start in time"
        time.sleep(3.0)  # the workers are at work
        pids |= {k.pid for k in psutil.Process(proc.pid).children(recursive=True)}
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the terminal signals the whole foreground group
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, err.decode()
    assert b"error: interrupted" in err
    assert not out.exists()
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.2)
    assert not [p for p in pids if _alive(p)], "processes left behind"
