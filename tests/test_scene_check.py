"""The scene check: a jaw tip below the board plane or out of the workspace by more than 5 mm gives
one line naming the scene file; the twin's own recordings pass it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ringseg.cli import main
from ringseg.core.errors import SceneError
from ringseg.io.scene import default_scene
from ringseg.io.scene_check import MARGIN_M, excursions, scene_warning


def test_excursions_and_the_margin():
    s = default_scene()
    t = np.arange(4) * 0.5
    tips = {"PSM1": np.array([[0, 0, 0.02], [0, 0, -0.004], [0, 0, -0.012], [0.11, 0, 0.01]])}
    (e,) = excursions(s, tips, t)
    assert (round(e.below_m, 6), e.below_t) == (0.012, 1.0)
    assert (round(e.outside_m, 6), e.outside_t) == (0.01, 1.5)   # the plate is 0.20 m long: |x| <= 0.10
    w = scene_warning(s, tips, t)
    assert w.startswith(f"warning: scene {s.source}: ") and "12.0 mm below the board plane (t = 1.00 s)" in w
    assert "leaves the workspace by 10.0 mm" in w and "margin 5 mm" in w and "\n" not in w
    assert MARGIN_M == 0.005
    assert scene_warning(s, {"PSM1": tips["PSM1"][:2]}, t[:2]) is None   # 4 mm below: within the margin


def test_the_real_bag_in_the_default_scene_is_warned(shared, capsys):
    bag = shared("dvrk", "pitch_exp_traj_01_test_cropped.bag")
    assert main(["info", str(bag), "--json"]) == 0
    sc = json.loads(capsys.readouterr().out)["scene_check"]
    assert sc["scene"].endswith("default_scene.json") and sc["margin_mm"] == 5.0
    assert 30.0 < sc["arms"]["PSM2"]["below_board_mm"] < 31.5
    assert "below the board plane" in sc["warning"]


@pytest.mark.parametrize("command", [["replay", "--out", "poses"], ["view", "--out", "replay.html"],
                                     ["identify", "--frames", "truth", "--out", "result.json"]])
def test_replay_view_and_identify_with_the_twin_print_the_warning(command, shared, tmp_path, monkeypatch, capsys):
    bag = shared("dvrk", "pitch_exp_traj_01_test_cropped.bag")
    monkeypatch.chdir(tmp_path)
    scene = default_scene().source
    assert main([command[0], str(bag), "--scene", scene, *command[1:]]) == 0
    captured = capsys.readouterr()
    lines = [x for x in (captured.out + captured.err).splitlines() if x.startswith("warning: scene")]
    assert len(lines) == 1 and lines[0].startswith(f"warning: scene {scene}: ") and "30.8 mm below" in lines[0]


def test_a_twin_recording_passes(tmp_path, capsys):
    out = tmp_path / "run.bag"
    assert main(["simulate", "--out", str(out), "--seed", "3"]) == 0
    capsys.readouterr()
    assert main(["info", str(out)]) == 0
    assert "the tools stay on the board and in the workspace (margin 5 mm)" in capsys.readouterr().out


def test_a_calibrated_scene_names_its_residuals_in_the_warning(tmp_path):
    """A scene written by calibrate keeps each arm's residuals through its file; the warning carries
    them for the arms it warns about (an arm given, not calibrated, is said so)."""
    import dataclasses

    from ringseg.io.scene import load_scene, write_scene

    rec = {"from": "touch.bag", "points": 4, "residual_rms_mm": 0.4, "residual_max_mm": 0.7, "worst": "red"}
    s = load_scene(write_scene(dataclasses.replace(default_scene(), calibration={"PSM2": rec}), tmp_path / "s.json"))
    assert s.calibration == {"PSM2": rec}
    t = np.arange(2) * 0.5
    low = np.array([[0, 0, 0.02], [0, 0, -0.012]])
    w = scene_warning(s, {"PSM1": low, "PSM2": low}, t)
    assert f"scene {tmp_path / 's.json'} (PSM1 not calibrated; PSM2 calibrated from touch.bag (4 points, residual RMS " \
           "0.40 mm, at most 0.70 mm at red)): PSM1's jaw tip goes 12.0 mm below" in w
    assert scene_warning(s, {"PSM2": low[:1]}, t[:1]) is None
    bad = json.loads((tmp_path / "s.json").read_text())
    bad["arms"]["PSM2"]["calibration"]["points"] = 2
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    with pytest.raises(SceneError, match=r"arms\.PSM2\.calibration\.points: expected an integer >= 3"):
        load_scene(tmp_path / "bad.json")


def test_info_on_the_real_bag_names_the_calibration_it_checks_with(tmp_path, shared, capsys):
    """A calibrated scene that does not fit the bag: info's warning carries the calibration's residuals."""
    import dataclasses

    from ringseg.io.scene import write_scene

    bag = shared("dvrk", "pitch_exp_traj_01_test_cropped.bag")
    rec = {"from": "touch.bag", "points": 4, "residual_rms_mm": 0.4, "residual_max_mm": 0.7, "worst": "red"}
    sp = write_scene(dataclasses.replace(default_scene(), calibration={"PSM2": rec}), tmp_path / "lab.scene.json")
    assert main(["info", str(bag), "--scene", str(sp)]) == 0
    line = [x for x in capsys.readouterr().out.splitlines() if x.startswith("warning: scene")]
    assert len(line) == 1 and line[0].startswith(f"warning: scene {sp} (PSM2 calibrated from touch.bag (4 points, "
                                                  "residual RMS 0.40 mm, at most 0.70 mm at red)): PSM2's jaw tip goes 30.8 mm below")
    assert main(["info", str(bag), "--scene", str(sp), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["scene_check"]["calibration"].startswith("PSM2 calibrated from touch.bag")
