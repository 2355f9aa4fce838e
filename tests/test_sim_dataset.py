"""`ringseg simulate` and `ringseg dataset`: real bags with labels and scenes beside them, same seed same bytes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ringseg.cli import main
from ringseg.core.errors import ParameterError
from ringseg.io import read_recording
from ringseg.io.labels import read_labels
from ringseg.io.scene import load_scene
from twin.dataset import BETAS, items, perform
from twin.scenarios import make_scenario


def test_simulate_writes_a_recording_that_reads_back(tmp_path, capsys):
    out = tmp_path / "a" / "run.bag"
    assert main(["simulate", "--scenario", "simultaneous", "--operator", "expert", "--seed", "3",
                 "--out", str(out)]) == 0
    assert "12 actions" in capsys.readouterr().out
    tr = read_recording(out)
    assert sorted(tr.arms) == ["PSM1", "PSM2"]
    for arm in tr.arms.values():
        assert arm.has_jaw and arm.has_cartesian and arm.local_position is not None
    assert tr.time[0] == 0.0 and abs(tr.rate_hz - 100.0) < 0.01
    assert tr.segments == read_labels(tmp_path / "a" / "run.labels.json") and len(tr.segments) == 12
    scene = load_scene(tmp_path / "a" / "run.scene.json")
    assert dict(scene.layout) == dict(make_scenario("simultaneous", 3).scene.layout)
    again = tmp_path / "b" / "run.bag"
    assert main(["simulate", "--scenario", "simultaneous", "--operator", "expert", "--seed", "3",
                 "--out", str(again)]) == 0
    for suffix in (".bag", ".labels.json", ".scene.json"):
        assert (tmp_path / "a" / f"run{suffix}").read_bytes() == (tmp_path / "b" / f"run{suffix}").read_bytes()
    # never overwrites a user's file
    before = out.read_bytes()
    assert main(["simulate", "--scenario", "standard", "--out", str(out)]) == 2
    assert "pass --overwrite" in capsys.readouterr().err and out.read_bytes() == before


def test_simulate_rejects_bad_options(tmp_path, capsys):
    assert main(["simulate", "--scenario", "sideways", "--out", str(tmp_path / "x.bag")]) == 2
    assert "--scenario: expected one of standard" in capsys.readouterr().err
    assert main(["simulate", "--operator", "robot", "--out", str(tmp_path / "x.bag")]) == 2
    assert "--operator" in capsys.readouterr().err
    assert main(["simulate", "--out", str(tmp_path / "x.txt")]) == 2
    assert ".bag" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_dataset_test_c(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["dataset", "test-c", "--seed", "1", "--out", str(out)]) == 0
    man = json.loads((out / "manifest.json").read_text())
    recs = man["recordings"]
    assert [r["scenario"] for r in recs] == ["standard", "fallen", "occupied", "simultaneous"]
    assert [r["actions"] for r in recs] == [34, 18, 17, 12]
    for r in recs:
        assert set(r) >= {"path", "labels", "scenario", "operator", "actions"}
        tr = read_recording(out / r["path"])
        assert len(tr.segments) == r["actions"] and (out / r["labels"]).exists() and (out / r["scene"]).exists()
        assert all(a.has_jaw and a.has_cartesian for a in tr.arms.values()) and len(tr.arms) == 2
    assert main(["info", str(out / recs[1]["path"])]) == 0
    assert "18 segments" in capsys.readouterr().out
    again = tmp_path / "c2"  # same seed, same bytes
    assert main(["dataset", "test-c", "--seed", "1", "--out", str(again)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(p.name for p in again.iterdir()) and len(names) == 13
    assert all((out / n).read_bytes() == (again / n).read_bytes() for n in names)
    assert main(["dataset", "test-c", "--seed", "1", "--out", str(out)]) == 2  # not empty
    assert "not empty" in capsys.readouterr().err


def test_dataset_plans():
    a = items("test-a", 0)
    assert len(a) == 9 and [i.operator for i in a].count("novice") == 3 and {i.scenario for i in a} == {"standard"}
    assert len({i.seed for i in a}) == 9
    b = items("test-b", 0)
    assert len(b) == 10 and b[0].beta is None and tuple(i.beta for i in b[1:]) == BETAS
    assert len({(i.scenario, i.operator, i.seed) for i in b}) == 1  # nine noisy copies of one execution
    c = items("test-c", 0)
    assert (c[0].scenario, c[0].operator, c[0].seed) == (b[0].scenario, b[0].operator, b[0].seed)
    with pytest.raises(Exception, match="test-d"):
        items("test-d", 0)
    assert np.isclose(BETAS[0], 0.01) and np.isclose(BETAS[-1], 0.09)


def test_test_b_and_c_can_be_performed_by_the_autonomous_profile(tmp_path, capsys):
    for kind in ("test-b", "test-c"):
        default, robot = items(kind, 3), items(kind, 3, "autonomous")
        assert {i.operator for i in default} == {"intermediate"} and {i.operator for i in robot} == {"autonomous"}
        assert [i.seed for i in robot] == [i.seed for i in default]  # the same layouts, another performer
    assert items("test-b", 3, "autonomous")[0].name == "test-b-00-standard-autonomous"
    with pytest.raises(ParameterError, match="--operator: expected one of"):
        items("test-c", 0, "surgeon")
    with pytest.raises(ParameterError, match="test-a is performed by the three human profiles"):
        items("test-a", 0, "autonomous")
    assert main(["dataset", "test-a", "--operator", "autonomous", "--out", str(tmp_path / "a")]) == 2
    assert "--operator: test-a" in capsys.readouterr().err and not (tmp_path / "a").exists()
    ex = perform(items("test-c", 3, "autonomous")[2])  # occupied: every ring state checked by the twin
    assert ex.operator == "autonomous" and len(ex.trace.segments) == 17 and not ex.disagreements


def test_simulate_with_camera_frames(tmp_path):
    out = tmp_path / "cam.bag"
    assert main(["simulate", "--scenario", "simultaneous", "--operator", "expert", "--seed", "1",
                 "--frames-hz", "0.5", "--out", str(out)]) == 0
    tr = read_recording(out)
    kinds = {c.kind: c for c in tr.cameras}
    assert {"color", "depth"} <= set(kinds)
    times = kinds["color"].times
    assert len(times) >= 3 and np.allclose(np.diff(times), 2.0, atol=1e-6) and times[0] == 0.0
    rgb = kinds["color"].frame(1)
    assert rgb.shape == (480, 640, 3) and rgb.std() > 10
    assert main(["simulate", "--frames-hz", "500", "--out", str(tmp_path / "bad.bag")]) == 2
