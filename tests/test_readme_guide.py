"""Every command of the README's step-by-step guide for one's own recordings, in order, on the real
dVRK bag (skipped when ../shared/data is absent). The lab's touching recording is made by the twin in
a lab scene (PSM2's RCM 170 mm above the board), since the real bag holds no rest to calibrate from."""

from __future__ import annotations

import dataclasses
import json
import re
import shlex

from ringseg.cli import main
from ringseg.io import write_recording
from ringseg.io.scene import default_scene, load_scene, rcm_pose
from tests.conftest import ROOT
from twin.touching import touching_trace

PEGS = ("grey2", "red", "blue", "yellow")


def guide_commands() -> list[tuple[list[str], int]]:
    """Each command of the guide (without ``ringseg``) and the exit code it is marked with (0 unless
    its comment says ``exit N``)."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index("### Step by step: calibrate, identify with a reference, view"):]
    block = re.search(r"```bash\n(.*?)```", section, re.S).group(1)
    out = []
    for line in block.splitlines():
        if line.startswith("ringseg "):
            code = re.search(r"#\s*exit (\d+)", line)
            out.append((shlex.split(line, comments=True)[1:], int(code.group(1)) if code else 0))
    return out


def test_the_guide_runs_on_the_real_bag(tmp_path, shared, monkeypatch, capsys):
    bag = shared("dvrk", "pitch_exp_traj_01_test_cropped.bag")
    (tmp_path / "pitch.bag").symlink_to(bag)
    base = default_scene()
    lab = dataclasses.replace(base, board_from_rcm={**base.board_from_rcm, "PSM2": rcm_pose((0.0, -0.03, 0.17), -1)})
    trace, spans = touching_trace(lab, "PSM2", [lab.peg_tip(p) for p in PEGS])
    write_recording(trace, tmp_path / "touch.bag")
    (tmp_path / "touches.json").write_text(json.dumps(
        {"touches": [{"start": a, "end": b, "point": p} for (a, b), p in zip(spans, PEGS)]}))
    monkeypatch.chdir(tmp_path)
    outputs, errors = [], []
    for args, code in guide_commands():
        assert main(args) == code, args
        captured = capsys.readouterr()
        outputs.append(captured.out)
        errors.append(captured.err)
    assert len(outputs) == 7
    assert "30.8 mm below the board plane" in outputs[0]           # the default scene is warned
    assert "leaves the workspace by 40.3 mm" in outputs[0] and "(margin 5 mm)" in outputs[0]
    # the bag cannot calibrate itself: one line saying why, nothing written
    assert errors[1].count("\n") == 1 and "--auto found no touch: PSM2 is never still" in errors[1]
    assert "slower than 3 mm/s for at most 0.38 s at a time" in errors[1]
    assert not (tmp_path / "pitch.scene.json").exists()
    assert "residual" in outputs[2] and "scene check (PSM2 calibrated from touch.bag (4 points, residual RMS" in outputs[2]
    # calibrated: no warning, and the check says which calibration it used
    assert "lab.scene.json (PSM2 calibrated from touch.bag (4 points, residual RMS 0.00 mm" in outputs[3]
    assert "the tools stay on the board and in the workspace" in outputs[3] and "warning" not in outputs[3]
    assert "warning: scene" not in outputs[5] + outputs[6] + errors[5] + errors[6]
    assert abs(load_scene(tmp_path / "lab.scene.json").board_from_rcm["PSM2"] - lab.board_from_rcm["PSM2"]).max() < 1e-6
    res = json.loads((tmp_path / "result.json").read_text())
    assert res["mode"] == "prototype" and res["reference"] == ["demo.bag"]
    mine = [s for s in res["segments"] if s["recording"] == "pitch.bag"]
    assert mine and all(s["action"] in ("move_ring", "move_peg", "move_center", "grasp", "extract", "release") for s in mine)
    assert (tmp_path / "replay.html").stat().st_size > 10000
