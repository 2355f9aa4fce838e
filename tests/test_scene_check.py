"""The scene check: a jaw tip below the board plane or out of the workspace by more than 5 mm gives
one line naming the scene file; the twin's own recordings pass it."""

from __future__ import annotations

import json

import numpy as np

from ringseg.cli import main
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


def test_a_twin_recording_passes(tmp_path, capsys):
    out = tmp_path / "run.bag"
    assert main(["simulate", "--out", str(out), "--seed", "3"]) == 0
    capsys.readouterr()
    assert main(["info", str(out)]) == 0
    assert "the tools stay on the board and in the workspace (margin 5 mm)" in capsys.readouterr().out
