"""The CSV form of a trace: exact round trip, labels sidecar, bad files."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ringseg.cli import main
from twin.example import example_trace
from ringseg.core.errors import InputFileError, TopicError
from ringseg.core.model import ArmTrace, Trace
from ringseg.io import read_csv, read_recording, write_csv


def test_csv_round_trip_is_exact_and_keeps_labels(tmp_path):
    trace, _ = example_trace(seconds=1.5, frames_hz=0)
    p = write_csv(trace, tmp_path / "run.csv")
    lines = p.read_text().splitlines()
    assert lines[0] == "# ringseg-trace/1"
    assert lines[1].startswith("time,PSM1_yaw,PSM1_pitch,PSM1_insertion,PSM1_roll,PSM1_wrist_pitch,PSM1_wrist_yaw,"
                               "PSM1_jaw,PSM1_x,PSM1_y,PSM1_z,PSM1_qx,PSM1_qy,PSM1_qz,PSM1_qw,PSM1_local_x")
    assert len(lines) == 2 + 150
    back = read_recording(p)
    assert back.source.format == "csv" and back.segments == trace.segments
    np.testing.assert_array_equal(back.time, trace.time)
    for arm in trace.arms:
        for f in ("joints", "jaw", "position", "orientation", "local_position", "local_orientation"):
            np.testing.assert_array_equal(getattr(back.arms[arm], f), getattr(trace.arms[arm], f))
    assert back.source.missing == ()


def test_csv_with_one_arm_reports_what_is_missing(tmp_path):
    t = np.arange(4) * 0.01
    tr = Trace(time=t, arms={"PSM2": ArmTrace("PSM2", position=np.ones((4, 3)), orientation=np.tile([0, 0, 0, 1.0], (4, 1)))})
    back = read_csv(write_csv(tr, tmp_path / "one.csv"))
    assert back.arms["PSM2"].joints is None and back.arms["PSM2"].has_cartesian
    assert back.source.missing == ("PSM1: arm absent", "PSM2: joints", "PSM2: jaw")


def test_bad_csv_files(tmp_path, capsys):
    trace, _ = example_trace(seconds=0.5, frames_hz=0)
    good = write_csv(dataclasses.replace(trace, segments=None), tmp_path / "good.csv").read_text().splitlines()
    p = tmp_path / "bad.csv"
    p.write_text("a,b\n1,2\n")
    with pytest.raises(InputFileError, match="expected a first line '# ringseg-trace/1'"):
        read_csv(p)
    p.write_text("\n".join([good[0], good[1].replace("PSM1_qy,", "")] + good[2:]))
    with pytest.raises(InputFileError, match="expected all of PSM1_qx, PSM1_qy, PSM1_qz, PSM1_qw"):
        read_csv(p)
    rows = list(good)
    rows[5] = rows[5].replace(rows[5].split(",")[3], "nan", 1)
    p.write_text("\n".join(rows))
    with pytest.raises(TopicError, match=r"1 rows with NaN or infinite values, first at t = 0\.030 s"):
        read_csv(p)
    assert len(read_csv(p, drop_nonfinite=True).time) == 49
    rows = list(good)
    rows[4], rows[5] = rows[5], rows[4]
    p.write_text("\n".join(rows))
    assert main(["info", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {p}: time: expected finite, strictly increasing seconds") and "\n" not in err


def test_a_csv_of_many_chunks_reads_back_exactly_into_arrays_of_its_size(tmp_path, monkeypatch):
    import tracemalloc

    from ringseg.io import csvtrace
    from twin.example import example_trace

    trace = example_trace(seconds=300.0, frames_hz=0)[0]
    path = csvtrace.write_csv(trace, tmp_path / "long.csv")
    with path.open("a") as f:
        f.write("\n\n")  # blank lines at the end are no rows
    monkeypatch.setattr(csvtrace, "CHUNK_ROWS", 1000)
    tracemalloc.start()
    back = csvtrace.read_csv(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    np.testing.assert_array_equal(back.time, trace.time)
    arrays = back.time.nbytes
    for name, a in trace.arms.items():
        for field in ("joints", "jaw", "position", "orientation", "local_position", "local_orientation"):
            np.testing.assert_array_equal(getattr(back.arms[name], field), getattr(a, field))
            arrays += getattr(back.arms[name], field).nbytes
    assert peak < 2.0 * arrays, (peak, arrays)  # the arrays, a chunk, and the checks' masks
