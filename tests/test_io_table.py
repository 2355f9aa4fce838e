"""Any kinematics table by a column map (--columns), the built-in COMPASS/DESK layout with its
gesture files, and JIGSAWS trials and task folders in info and view."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ringseg.cli import main
from ringseg.core.errors import InputFileError, LabelsError
from ringseg.io.recording import read_recording

CLASSIC_MAP = {"rate_hz": 100, "frame": "rcm",
               "arms": {"PSM2": {"joints": [f"measured_q{i}" for i in range(1, 7)],
                                 "position": ["measured_x", "measured_y", "measured_z"],
                                 "rotation_vector": ["measured_rx", "measured_ry", "measured_rz"]}}}


def compass_table(path, n=300, gestures=True):
    """A COMPASS/DESK-layout table (tab-separated, 16 columns, m and unit quaternions, 30 Hz) with
    a gesture file beside it; PSM1 moves along x, PSM2 rests."""
    cols = [f"{a}_{q}" for a in ("PSM1", "PSM2") for q in
            ("position_x", "position_y", "position_z", "orientation_x", "orientation_y", "orientation_z",
             "orientation_w", "gripper_angle")]
    t = np.arange(n) / 30.0
    rows = []
    for k in range(n):
        q1 = Rotation.from_rotvec([0, 0, 0.2 * np.sin(t[k])]).as_quat()
        rows.append([0.02 * np.sin(t[k]), 0.01, 0.05, *q1, 0.5 + 0.3 * np.sin(2 * t[k]),
                     -0.02, -0.01, 0.05, 0, 0, 0, 1, 0.4])
    path.write_text("\t".join(cols) + "\n" + "\n".join("\t".join(f"{v:.9f}" for v in r) for r in rows) + "\n")
    if gestures:
        path.with_name(path.stem + ".gestures.txt").write_text(
            "0 99 G1 reach\n100 199 G2\n200 299 G1\n")
    return path


def test_compass_layout_is_read_from_its_header_with_its_gestures(tmp_path):
    tr = read_recording(compass_table(tmp_path / "desk01.txt"))
    assert list(tr.arms) == ["PSM1", "PSM2"] and len(tr.time) == 300
    assert tr.rate_hz == pytest.approx(30.0) and tr.time[-1] == pytest.approx(299 / 30)
    assert tr.arms["PSM1"].position[30] == pytest.approx([0.02 * np.sin(1.0), 0.01, 0.05], abs=1e-9)
    assert tr.arms["PSM1"].jaw[0] == pytest.approx(0.5)
    assert [(s.start, s.action) for s in tr.segments] == [(0.0, "G1"), (100 / 30, "G2"), (200 / 30, "G1")]
    mapped = read_recording(tmp_path / "desk01.txt", label_map={"G1": "move_ring", "G2": "grasp"})
    assert [s.action for s in mapped.segments] == ["move_ring", "grasp", "move_ring"]


def test_table_errors_name_the_row_and_column(tmp_path):
    p = compass_table(tmp_path / "bad.txt", gestures=False)
    lines = p.read_text().splitlines()
    cells = lines[5].split("\t")
    cells[3] = "oops"
    lines[5] = "\t".join(cells)
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputFileError, match=r"row 6, column 'PSM1_orientation_x'.*'oops' is not a number"):
        read_recording(p)
    p2 = compass_table(tmp_path / "short.txt", gestures=False)
    lines = p2.read_text().splitlines()
    lines[9] = "\t".join(lines[9].split("\t")[:-1])
    p2.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputFileError, match=r"row 10, column 'PSM2_gripper_angle': expected 16 columns, got 15"):
        read_recording(p2)
    g = compass_table(tmp_path / "g.txt")
    g.with_name("g.gestures.txt").write_text("0 10 G1\n10 999 G2\n")
    with pytest.raises(LabelsError, match=r"g.gestures.txt: line 2.*outside"):
        read_recording(g)
    m = tmp_path / "map.json"
    m.write_text(json.dumps({"arms": {"PSM1": {"position": ["PSM1_position_x", "nope", "PSM1_position_z"],
                                               "quaternion": [3, 4, 5, 6]}}}))
    with pytest.raises(InputFileError, match=r"column 'nope'.*not in the table's header"):
        read_recording(p2, columns=m)


def test_a_toml_map_with_indices_and_a_time_column(tmp_path):
    p = tmp_path / "plain.csv"
    t = np.arange(50) * 0.01
    p.write_text("\n".join(f"{1000 * ti:.1f},{0.01 * ti},0,0.05,0,0,0" for ti in t) + "\n")   # no header, ms
    m = tmp_path / "map.toml"
    m.write_text('time = 0\ntime_unit = "ms"\n[arms.PSM1]\nposition = [1, 2, 3]\nrotation_vector = [4, 5, 6]\n')
    tr = read_recording(p, columns=m)
    assert tr.time[-1] == pytest.approx(0.49) and tr.arms["PSM1"].orientation[0] == pytest.approx([0, 0, 0, 1])
    assert main(["info", str(p), "--columns", str(m)]) == 0


def test_a_table_without_time_needs_a_rate(tmp_path, capsys):
    p = tmp_path / "plain.csv"
    p.write_text("x,y,z,rx,ry,rz\n" + "0.01,0,0.05,0,0,0\n" * 5)
    m = tmp_path / "map.json"
    m.write_text(json.dumps({"arms": {"PSM1": {"position": ["x", "y", "z"], "rotation_vector": ["rx", "ry", "rz"]}}}))
    assert main(["info", str(p), "--columns", str(m)]) == 2
    assert "--rate" in capsys.readouterr().err
    assert main(["info", str(p), "--columns", str(m), "--rate", "50", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["arms"]["PSM1"]["rate_hz"] == pytest.approx(50.0)


def test_classic_tool_table_with_the_documented_map(tmp_path, shared):
    csv = shared("dvrk", "classic_tool_fixed.csv")
    m = tmp_path / "classic.json"
    m.write_text(json.dumps(CLASSIC_MAP))
    tr = read_recording(csv, columns=m)
    a = tr.arms["PSM2"]
    assert len(tr.time) == 4506 and tr.time[-1] == pytest.approx(45.05)
    assert a.joints[0, 2] == pytest.approx(0.16894936457) and a.local_position[0, 2] == pytest.approx(-0.1238874803934401)
    assert a.position is None and a.jaw is None
    from twin.kinematics import fk   # the recorded tool pose is FK of the recorded joints (RCM frame)
    assert np.abs(fk(a.joints[:200])[:, :3, 3] - a.local_position[:200]).max() < 2e-3


def test_identify_a_compass_table_unsupervised(tmp_path, capsys):
    p = compass_table(tmp_path / "desk01.txt")
    out = tmp_path / "r.json"
    assert main(["identify", str(p), "--out", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["mode"] == "prototype" and res["segments"]   # its gestures are its labels: seeds from them
    assert {s["action"] for s in res["segments"]} <= {"G1", "G2"}


def test_info_and_view_take_jigsaws_trials_and_task_folders(tmp_path, shared, capsys):
    task = shared("jigsaws", "Knot_Tying")
    trial = task / "kinematics" / "AllGestures" / "Knot_Tying_B001.txt"
    assert main(["info", str(task), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert len(d["trials"]) == 35 and d["trials"][0]["trial"] == "Knot_Tying_B001" and d["trials"][0]["labels"] == 10
    assert main(["info", str(trial)]) == 0
    assert "JIGSAWS trial" in capsys.readouterr().out
    assert main(["view", str(trial), "--out", str(tmp_path / "t.html")]) == 0
    assert main(["view", str(task), "--out", str(tmp_path / "f.html")]) == 0
    assert (tmp_path / "f.html").stat().st_size > 10000


def jigsaws_folder(root, trials=("T_B001", "T_B002"), n=240):
    """A small JIGSAWS task folder: 76 numbers a line at 30 Hz (both patient-side arms moving, identity
    rotations) and transcriptions of 1-based frames with gestures G1, G2, G1."""
    t = np.arange(n) / 30.0
    for k, name in enumerate(trials):
        rows = np.zeros((n, 76))
        for c, sign in ((38, 1.0), (57, -1.0)):
            rows[:, c] = 0.03 * np.sin(t * (1 + 0.1 * k))
            rows[:, c + 1] = sign * 0.02 * np.cos(2 * t)
            rows[:, c + 2] = 0.05 + 0.01 * np.sin(3 * t)
            rows[:, c + 3:c + 12] = [1, 0, 0, 0, 1, 0, 0, 0, 1]
            rows[:, c + 18] = 0.5 + 0.4 * np.sin(2 * t)
        for sub, text in (("kinematics/AllGestures", "\n".join(" ".join(f"{v:.6f}" for v in r) for r in rows) + "\n"),
                          ("transcriptions", f"1 80 G1\n81 160 G2\n161 {n} G1\n")):
            (root / sub).mkdir(parents=True, exist_ok=True)
            (root / sub / f"{name}.txt").write_text(text)
    return root


def test_a_label_map_renames_every_gesture_file_kind(tmp_path, capsys):
    """--label-map renames COMPASS gesture files and JIGSAWS transcriptions (task folder and trial)
    alike; without one the gestures are evaluated as their own classes."""
    from ringseg.io.jigsaws import read_jigsaws_trial, transcription_for

    lmap = tmp_path / "map.json"
    lmap.write_text(json.dumps({"G1": "move_ring", "G2": "grasp"}))
    task = jigsaws_folder(tmp_path / "Task")
    trial = task / "kinematics" / "AllGestures" / "T_B001.txt"
    assert [s.action for s in read_jigsaws_trial(trial, transcription_for(trial), {"G1": "move_ring"}).segments] \
        == ["move_ring", "G2", "move_ring"]   # a label the map does not name keeps its own name
    from ringseg.io.recording import read_recording
    assert [s.action for s in read_recording(trial, label_map={"G2": "grasp"}).segments] == ["G1", "grasp", "G1"]
    table = compass_table(tmp_path / "desk01.txt")
    for path in (table, task):
        for extra, names in (([], ("G1", "G2")), (["--label-map", str(lmap)], ("move_ring", "grasp"))):
            out = tmp_path / f"e{len(extra)}.json"
            assert main(["evaluate", str(path), "--frames", "none", "--json", str(out), "--overwrite", *extra]) == 0
            cls = json.loads(out.read_text())["classification"]["ours"]
            assert set(cls) == {*names, "average"}, (path, cls)
    capsys.readouterr()
    assert main(["info", str(task), "--label-map", str(lmap)]) == 0
    assert "gestures: grasp x2, move_ring x4" in capsys.readouterr().out
    assert main(["info", str(table), "--label-map", str(lmap)]) == 0
    text = capsys.readouterr().out
    assert "labels: 3 segments (move_ring 2, grasp 1)" in text
    assert "gaps: not checked (one time base, no topics paired)" in text   # a table pairs no topics
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"G1": "reach"}))
    assert main(["evaluate", str(task), "--frames", "none", "--json", str(tmp_path / "x.json"), "--label-map", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert "bad.json: 'G1'" in err and "expected one of our actions (move_ring, " in err and "got 'reach'" in err


def test_replay_refuses_a_table_without_joints(tmp_path, capsys):
    """A COMPASS table holds poses and jaws, no joints: replay says so in one line and writes nothing."""
    table = compass_table(tmp_path / "desk01.txt")
    assert main(["replay", str(table), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "desk01.txt" in err[0] and "no arm has joint positions" in err[0], err
    assert not (tmp_path / "r").exists()
