"""The skeleton: error base, atomic writes, labels, the CLI's error contract."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ringseg.core.atomic import write_json, write_with
from ringseg.core.errors import LabelsError, MissingArmError, RingsegError
from ringseg.core.model import ArmTrace, Segment, Trace
from ringseg.io.labels import labels_path_for, read_labels, write_labels


def test_error_names_where_and_what():
    e = LabelsError("run.labels.json: segments[0].end", "expected end > start")
    assert isinstance(e, RingsegError)
    assert str(e) == "run.labels.json: segments[0].end: expected end > start"


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.json"
    target.write_text("user data")

    def boom(tmp):
        tmp.write_text("half")
        raise ValueError("writer failed")

    with pytest.raises(ValueError):
        write_with(target, boom)
    assert target.read_text() == "user data"
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]
    write_json(target, {"a": 1})
    assert json.loads(target.read_text()) == {"a": 1}


def test_labels_round_trip_and_bad_fields(tmp_path):
    segs = [Segment(1.2, 2.35, "PSM1", "move_ring", "ring", "red"), Segment(2.35, 3.0, "PSM1", "grasp", "ring", "red")]
    p = tmp_path / "run.labels.json"
    write_labels(p, segs)
    assert read_labels(p) == tuple(segs)
    assert labels_path_for(tmp_path / "run.bag") == p
    bad = {"segments": [{"start": 1.0, "end": 2.0, "arm": "PSM1", "action": "fly"}]}
    p.write_text(json.dumps(bad))
    with pytest.raises(LabelsError, match=r"segments\[0\]\.action: expected one of move_ring"):
        read_labels(p)
    bad["segments"][0].update(action="grasp", end=0.5)
    p.write_text(json.dumps(bad))
    with pytest.raises(LabelsError, match=r"segments\[0\]\.end: expected end > start"):
        read_labels(p)


def test_the_readme_labels_form_reads_and_each_bad_field_is_named(tmp_path):
    p = tmp_path / "run.labels.json"
    ok = [{"start": 1.20, "end": 2.35, "arm": "PSM1", "action": "move_ring", "object": "ring", "color": "red"},
          {"start": 2.35, "end": 3.0, "arm": "PSM2", "action": "move_peg", "object": "peg", "color": "grey"},
          {"start": 3.0, "end": 3.5, "arm": "PSM2", "action": "move_center", "object": "center", "color": None},
          {"start": 3.5, "end": 4.0, "arm": "PSM1", "action": "release", "object": None, "color": None}]
    p.write_text(json.dumps({"segments": ok}))
    assert [(s.action, s.object, s.color) for s in read_labels(p)] == [(o["action"], o["object"], o["color"]) for o in ok]
    bad = [{"start": 1.0, "end": 2.0, "arm": "PSM4", "action": "grasp", "object": "table", "color": "purple", "x": 1}]
    p.write_text(json.dumps({"segments": bad}))
    with pytest.raises(LabelsError) as info:
        read_labels(p)
    text = str(info.value)
    assert text.startswith(f"{p}: 4 bad field(s): ") and "\n" not in text
    for field in ("segments[0].arm", "segments[0].object: expected ring, peg, center or null",
                  "segments[0].color: expected one of", "unknown field(s) x"):
        assert field in text, text


def test_signature_reports_missing_arm_instead_of_zero_filling():
    t = np.arange(5) * 0.01
    arm = ArmTrace("PSM2", joints=np.zeros((5, 6)), jaw=None, position=np.ones((5, 3)),
                   orientation=np.tile([0, 0, 0, 1.0], (5, 1)))
    tr = Trace(time=t, arms={"PSM2": arm})
    with pytest.raises(MissingArmError, match="PSM1_x"):
        tr.signature()
    sig = tr.signature(allow_missing=True)
    assert np.isnan(sig.values[:, :8]).all() and np.isnan(sig.values[:, 15]).all()
    assert np.allclose(sig.values[:, 8:11], 1.0)
    assert "PSM2_jaw" in sig.missing and "PSM1_x" in sig.missing


