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


def guide_commands() -> list[list[str]]:
    text = (ROOT / "README.md").read_text()
    section = text[text.index("### Step by step: calibrate, identify with a reference, view"):]
    block = re.search(r"```bash\n(.*?)```", section, re.S).group(1)
    return [shlex.split(line)[1:] for line in block.splitlines() if line.startswith("ringseg ")]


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
    outputs = []
    for args in guide_commands():
        assert main(args) == 0, args
        outputs.append(capsys.readouterr().out)
    assert len(outputs) == 6
    assert "30.8 mm below the board plane" in outputs[0]           # the default scene is warned
    assert "residual" in outputs[1] and "scene check: the tools stay" in outputs[1]
    assert "the tools stay on the board and in the workspace" in outputs[2]   # calibrated: no warning
    assert abs(load_scene(tmp_path / "lab.scene.json").board_from_rcm["PSM2"] - lab.board_from_rcm["PSM2"]).max() < 1e-6
    res = json.loads((tmp_path / "result.json").read_text())
    assert res["mode"] == "prototype" and res["reference"] == ["demo.bag"]
    mine = [s for s in res["segments"] if s["recording"] == "pitch.bag"]
    assert mine and all(s["action"] in ("move_ring", "move_peg", "move_center", "grasp", "extract", "release") for s in mine)
    assert (tmp_path / "replay.html").stat().st_size > 10000
