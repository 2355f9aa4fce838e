"""Scene calibration from touches: a twin-made touching execution in a scene of known RCM pose,
calibrated from a scene perturbed by 20 mm and 5 degrees, recovers the pose; --auto finds the touches;
too few or collinear points, and a wrong point, give one-line errors naming the worst point."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ringseg.calibration.rigid import rigid_fit
from ringseg.cli import main
from ringseg.io import write_recording
from ringseg.io.scene import default_scene, load_scene, rcm_pose, write_scene
from twin.touching import touching_trace

PEGS = ("grey2", "red", "blue", "yellow")   # two rows: not collinear
ARM = "PSM2"


def perturbed(scene, mm=20.0, deg=5.0):
    """``scene`` with ARM's RCM moved by ``mm`` and turned by ``deg`` about a tilted axis."""
    T = np.array(scene.board_from_rcm[ARM], dtype=float)
    d = np.array([1.0, -1.0, 0.5]) / np.linalg.norm([1.0, -1.0, 0.5])
    R = Rotation.from_rotvec(np.radians(deg) * np.array([0.3, 1.0, 0.2]) / np.linalg.norm([0.3, 1.0, 0.2])).as_matrix()
    T[:3, :3] = R @ T[:3, :3]
    T[:3, 3] += d * mm / 1000
    return dataclasses.replace(scene, board_from_rcm={**scene.board_from_rcm, ARM: T})


def pose_error(a, b):
    """(mm, mrad) between two poses."""
    a, b = np.asarray(a), np.asarray(b)
    return 1000 * np.linalg.norm(a[:3, 3] - b[:3, 3]), 1000 * Rotation.from_matrix(a[:3, :3] @ b[:3, :3].T).magnitude()


def true_scene():
    """The default scene with PSM2's RCM above the board's centre line (both peg rows in reach)."""
    s = default_scene()
    T = rcm_pose((0.01, -0.02, 0.14), -1)
    T[:3, :3] = Rotation.from_rotvec([0.02, -0.03, 0.1]).as_matrix() @ T[:3, :3]
    return dataclasses.replace(s, board_from_rcm={**s.board_from_rcm, ARM: T})


def workspace_error_mm(est, truth) -> float:
    """The largest distance (mm) between where ``est`` and ``truth`` put a point of the RCM frame, over
    the scene's peg tips and plate corners (where the tools work)."""
    from ringseg.calibration.touches import scene_points

    pts = np.array(list(scene_points(default_scene()).values()))
    a, b = np.asarray(est), np.asarray(truth)
    local = (pts - b[:3, 3]) @ b[:3, :3]   # truth^-1 p
    return float(1000 * np.linalg.norm(local @ a[:3, :3].T + a[:3, 3] - pts, axis=1).max())


def setup(tmp_path, beta=None, joint_noise=0.0):
    truth = true_scene()
    trace, spans = touching_trace(truth, ARM, [truth.peg_tip(p) for p in PEGS], noise_beta=beta,
                                  joint_noise=joint_noise, seed=1)
    bag = write_recording(trace, tmp_path / "touch.bag")
    guess = tmp_path / "guess.scene.json"
    write_scene(perturbed(truth), guess)
    touch = tmp_path / "touch.json"
    touch.write_text(json.dumps({"touches": [{"start": a, "end": b, "point": p} for (a, b), p in zip(spans, PEGS)]}))
    return truth, bag, guess, touch


def test_rigid_fit_recovers_a_known_transform():
    rng = np.random.default_rng(0)
    p = rng.normal(size=(6, 3))
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec([0.1, -0.4, 0.7]).as_matrix()
    T[:3, 3] = (0.3, -0.2, 0.1)
    got, res = rigid_fit(p, p @ T[:3, :3].T + T[:3, 3])
    assert np.allclose(got, T, atol=1e-12) and res.max() < 1e-12


def test_touches_of_four_pegs_recover_the_rcm_pose(tmp_path, capsys):
    truth, bag, guess, touch = setup(tmp_path)
    assert pose_error(load_scene(guess).board_from_rcm[ARM], truth.board_from_rcm[ARM])[0] == pytest.approx(20.0)
    out = tmp_path / "run.scene.json"
    assert main(["calibrate", str(bag), "--touch", str(touch), "--scene", str(guess), "--out", str(out)]) == 0
    mm, mrad = pose_error(load_scene(out).board_from_rcm[ARM], truth.board_from_rcm[ARM])
    print("no noise: RCM error %.2g mm %.2g mrad" % (mm, mrad))
    assert mm < 1.0 and mrad < 1.0
    text = capsys.readouterr().out
    assert "residual" in text and "grey2" in text and "scene check: the tools stay" in text
    # never overwritten without --overwrite
    assert main(["calibrate", str(bag), "--touch", str(touch), "--scene", str(guess), "--out", str(out)]) == 2
    assert main(["calibrate", str(bag), "--touch", str(touch), "--scene", str(guess), "--out", str(out),
                 "--overwrite"]) == 0


@pytest.mark.parametrize("beta, joint_noise, bound_mm", [(None, 2e-3, 2.0), (0.01, 0.0, 3.0)])
def test_with_noise(tmp_path, beta, joint_noise, bound_mm):
    """White encoder noise (2 mrad on every joint, 2 um on the insertion): within 2 mm at the RCM and over
    the board. Test B's slow drift at its smallest beta (about 1 mm and 1 degree, not averaged out by a
    touch's span): within 3 mm; four points 45 to 135 mm apart leave a rotation error of about 1 mm / 45 mm."""
    truth, bag, guess, touch = setup(tmp_path, beta=beta, joint_noise=joint_noise)
    out = tmp_path / "run.scene.json"
    assert main(["calibrate", str(bag), "--touch", str(touch), "--scene", str(guess), "--out", str(out)]) == 0
    est, true = load_scene(out).board_from_rcm[ARM], truth.board_from_rcm[ARM]
    mm, mrad = pose_error(est, true)
    print(f"noise beta={beta} joints={joint_noise}: RCM error {mm:.2f} mm {mrad:.2f} mrad; "
          f"workspace error {workspace_error_mm(est, true):.2f} mm")
    assert mm < bound_mm and workspace_error_mm(est, true) < bound_mm


def test_auto_finds_the_touches(tmp_path, capsys):
    truth, bag, guess, _ = setup(tmp_path)
    out = tmp_path / "auto.scene.json"
    assert main(["calibrate", str(bag), "--auto", "--scene", str(guess), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "found 4 touches" in text and all(p in text for p in PEGS)
    mm, mrad = pose_error(load_scene(out).board_from_rcm[ARM], truth.board_from_rcm[ARM])
    assert mm < 1.0 and mrad < 1.0


def test_collinear_points_and_a_wrong_point_are_refused(tmp_path, capsys):
    truth, bag, guess, touch = setup(tmp_path)
    obj = json.loads(touch.read_text())
    few = tmp_path / "few.json"
    few.write_text(json.dumps({"touches": obj["touches"][:2]}))
    assert main(["calibrate", str(bag), "--touch", str(few), "--scene", str(guess), "--out", str(tmp_path / "a.json")]) == 2
    assert "fewer than 3 non-collinear points" in capsys.readouterr().err
    wrong = tmp_path / "wrong.json"
    obj["touches"][1]["point"] = "green"   # the tool was on red
    wrong.write_text(json.dumps(obj))
    assert main(["calibrate", str(bag), "--touch", str(wrong), "--scene", str(guess), "--out", str(tmp_path / "b.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert "bound 5 mm" in err and "\n" not in err and not (tmp_path / "b.json").exists()
