"""Readers refuse values no dVRK recording holds, naming the file, the field and the first bad row."""

from __future__ import annotations

import numpy as np
import pytest

from ringseg.cli import main
from ringseg.core.errors import ParameterError
from ringseg.core.model import ArmTrace, Trace
from ringseg.io import read_recording, write_csv


def _trace(n: int = 50) -> Trace:
    t = np.arange(n) * 0.01
    q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    pos = np.column_stack([0.01 * np.sin(t), 0.01 * np.cos(t), 0.05 + 0 * t])
    return Trace(time=t, arms={"PSM1": ArmTrace("PSM1", joints=np.zeros((n, 6)) + [0, 0, 0.1, 0, 0, 0],
                                                jaw=np.full(n, 0.3), position=pos, orientation=q)})


def _with(trace: Trace, **changes) -> Trace:
    import dataclasses

    time = changes.pop("time", trace.time)
    arm = dataclasses.replace(trace.arms["PSM1"], **changes)
    return Trace(time=time, arms={"PSM1": arm})


def _bad(field: str, row: int, value, trace: Trace) -> Trace:
    a = np.array(getattr(trace.arms["PSM1"], field) if field != "time" else trace.time, dtype=float)
    a[row] = value
    return _with(trace, **{field: a})


CASES = {
    "tiny time step": ("time", 7, None, r"time: 1 samples closer than 1e-05 s .* row 7"),
    "huge timestamp": ("time", 49, 1e300, r"time: spans 1e\+300 s"),
    "zero quaternion": ("orientation", 3, [0, 0, 0, 0], r"PSM1.orientation: 1 samples whose quaternion norm .* row 3"),
    "non-unit quaternion": ("orientation", 5, [0, 0, 0.1, 1.0], r"PSM1.orientation: .* row 5"),
    "huge position": ("position", 11, [1e300, 0, 0], r"PSM1.position: 1 samples beyond 2 m .* row 11"),
    "millimetres": ("position", 0, [12.0, 40.0, 50.0], r"PSM1.position: .* row 0"),
    "joint": ("joints", 2, [0, 0, 3.0, 0, 0, 0], r"PSM1.joints: .* row 2"),
    "jaw": ("jaw", 9, 40.0, r"PSM1.jaw: .* row 9"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_an_implausible_csv_is_refused_with_file_field_and_row(case, tmp_path, capsys):
    field, row, value, match = CASES[case]
    tr = _trace()
    if field == "time" and value is None:
        t = tr.time.copy()
        t[7:] -= t[7] - t[6] - 1e-12
        bad = _with(tr, time=t)
    else:
        bad = _bad(field, row, value, tr)
    path = write_csv(bad, tmp_path / "run.csv")
    with pytest.raises(ParameterError, match=match):
        read_recording(path)
    for argv in (["info", str(path)], ["view", str(path), "--out", str(tmp_path / "page.html")],
                 ["replay", str(path), "--out", str(tmp_path / "replayed")],
                 ["identify", str(path), "--mode", "unsupervised", "--frames", "none", "--out", str(tmp_path / "r.json")]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"error: {path}: "), (argv, err)
    assert [p.name for p in tmp_path.iterdir()] == ["run.csv"]  # nothing written, not even a folder


def test_a_plausible_trace_reads_back():
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        back = read_recording(write_csv(_trace(), Path(d) / "ok.csv"))
    assert len(back.time) == 50


def test_replay_refuses_an_implausible_calibration_csv(tmp_path, capsys):
    cols = [f"measured_q{i}" for i in range(1, 7)] + [f"measured_{k}" for k in ("x", "y", "z", "rx", "ry", "rz")]
    rows = np.zeros((50, 12))
    rows[:, 2] = rows[:, 8] = 0.1
    rows[10, 6] = 1e300  # would overflow the FK parity's errors (no JSON for an infinity)
    path = tmp_path / "calibration.csv"
    np.savetxt(path, rows, delimiter=",", header=",".join(cols), comments="")
    assert main(["replay", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {path}: PSM1.local_position: 1 samples beyond 2 m (positions must be in metres); "
                   "the first is row 10 (t = 0.1 s)"]
    assert [p.name for p in tmp_path.iterdir()] == ["calibration.csv"]
