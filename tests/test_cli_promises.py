"""The command line's promises: one line and exit 2 on bad arguments (the traceback with --debug),
nothing left on interrupt, --help and --debug on every command, a progress bar on a terminal only."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ringseg.cli import COMMANDS, main
from ringseg.core.errors import RingsegError
from ringseg.core.progress import progress, stage

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("argv", [["simulate", "--seed", "-1", "--out", "x.bag"],
                                  ["dataset", "test-c", "--seed", "-1", "--out", "d"],
                                  ["dataset", "test-c", "--seed", "one", "--out", "d"],
                                  ["simulate", "--frames-hz", "0", "--out", "x.bag"],
                                  ["identify", "--no-such-option", "r.bag", "--out", "r.json"]])
def test_bad_arguments_give_one_line_and_exit_2_before_any_work(argv, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: ringseg {argv[0]}: "), err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_dataset_leaves_nothing(sig, tmp_path):
    out = tmp_path / "ds"
    proc = subprocess.Popen([sys.executable, "-m", "ringseg", "dataset", "test-a", "--seed", "0", "--out", str(out)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not any(p.name.endswith(".tmp") and any(p.iterdir())
                                                  for p in tmp_path.iterdir() if p.is_dir()):
        time.sleep(0.05)  # until the first recording is written into the staged folder
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, err
    assert err.strip().splitlines()[-1].startswith("error: interrupted")
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_no_pybullet_banner_on_stderr(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "ringseg", "simulate", "--scenario", "nowhere", "--out",
                           str(tmp_path / "x.bag")], cwd=ROOT, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()] and "pybullet" not in proc.stderr
    assert proc.stderr.startswith("error: ")


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_every_command_takes_help_and_debug(command, capsys):
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    help_text = capsys.readouterr().out
    assert help_text.startswith(f"usage: ringseg {command} ") and "--debug" in help_text


def test_debug_shows_the_traceback_of_a_bad_input(tmp_path, capsys):
    missing = str(tmp_path / "missing.bag")
    assert main(["info", missing]) == 2
    line = capsys.readouterr().err
    assert line.startswith("error: ") and "missing.bag" in line and line.count("\n") == 1
    with pytest.raises(RingsegError) as info:
        main(["info", missing, "--debug"])
    assert "missing.bag" in str(info.value)


def test_progress_is_a_bar_on_a_terminal_and_silent_otherwise(monkeypatch, capsys):
    assert list(progress(range(3), "work")) == [0, 1, 2]  # stderr is not a terminal under pytest
    stage("a stage")
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    assert list(progress(range(3), "work")) == [0, 1, 2]
    stage("a stage")
    err = capsys.readouterr().err
    assert "work: " in err and "0/3" in err and "-- a stage\n" in err
