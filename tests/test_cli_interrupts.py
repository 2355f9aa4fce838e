"""Ctrl-C and SIGTERM: one line, status 128 + the signal, and nothing partial left by replay, demo and
view (the dataset's case is in tests/test_cli_promises.py); an interrupt while starting is one line too."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    """A 120 s two-arm recording (its replay takes several seconds, longer than start-up)."""
    from ringseg.io import write_recording
    from twin.example import example_trace

    return write_recording(example_trace(seconds=120.0, frames_hz=0)[0], tmp_path_factory.mktemp("rec") / "run.bag")


@pytest.fixture(scope="module")
def long_recording(tmp_path_factory) -> Path:
    """A 600 s two-arm recording: ``view`` takes about twice its start-up to replay and draw it."""
    from ringseg.io import write_recording
    from twin.example import example_trace

    return write_recording(example_trace(seconds=600.0, frames_hz=0)[0], tmp_path_factory.mktemp("long") / "run.bag")


def _staged(folder: Path) -> bool:
    """A staged folder or file of ringseg's writers is in ``folder``, with something in it."""
    return any(p.name.startswith(".") and ".tmp" in p.name and (p.is_file() or any(p.iterdir()))
               for p in folder.iterdir())


def _interrupt(argv: list[str], folder: Path, sig: int, ready: Callable[[], bool], timeout: float) -> str:
    """Run ``ringseg argv``, send ``sig`` once ``ready()`` (or after ``timeout`` s); its stderr."""
    proc = subprocess.Popen([sys.executable, "-m", "ringseg", *argv], cwd=folder, env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not ready() and proc.poll() is None:
        time.sleep(0.02)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + sig, err
    assert err.strip().splitlines()[-1].startswith("error: interrupted") and "Traceback" not in err, err
    return err


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_replay_leaves_nothing(sig, recording, tmp_path):
    work = tmp_path / "w"
    work.mkdir()
    _interrupt(["replay", str(recording), "--every", "1.0", "--out", "out"], work, sig,
               lambda: _staged(work), timeout=90)
    assert list(work.iterdir()) == []


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_view_leaves_nothing(sig, long_recording, tmp_path):
    work = tmp_path / "w"
    work.mkdir()
    started = time.monotonic()
    _interrupt(["view", str(long_recording), "--out", "replay.html"], work, sig,
               lambda: time.monotonic() - started > 3.0, timeout=10)  # after start-up, during the twin's replay
    assert list(work.iterdir()) == []


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_demo_leaves_nothing(sig, tmp_path):
    work = tmp_path / "w"
    (work / "out").mkdir(parents=True)
    (work / "out" / "theirs.txt").write_text("theirs")
    _interrupt(["demo", "--out", "out", "--overwrite"], work, sig,
               lambda: any(_staged(p) for p in work.iterdir() if p.is_dir() and p.name.endswith(".tmp")),
               timeout=120)  # while the dataset is being written into the demo's staged folder
    assert sorted(p.name for p in work.iterdir()) == ["out"]
    assert [p.name for p in (work / "out").iterdir()] == ["theirs.txt"]


def test_ctrl_c_while_starting_is_one_line(tmp_path):
    code = ("import runpy, sys\n"
            "class Stop:\n"
            "    def find_spec(self, name, path=None, target=None):\n"
            "        if name == 'ringseg.cli':\n"
            "            raise KeyboardInterrupt\n"
            "sys.meta_path.insert(0, Stop())\n"
            "sys.argv = ['ringseg', '--help']\n"
            "runpy.run_module('ringseg', run_name='__main__')\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=ENV, capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 128 + signal.SIGINT
    assert proc.stderr.strip().splitlines() == ["error: interrupted"]


def test_ctrl_c_in_the_entry_point_is_one_line(monkeypatch, capsys):
    import ringseg.cli as cli

    def stop(argv=None):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "main", stop)
    with pytest.raises(SystemExit) as info:
        cli.entry()
    assert info.value.code == 128 + signal.SIGINT
    assert capsys.readouterr().err.strip().splitlines() == ["error: interrupted"]
