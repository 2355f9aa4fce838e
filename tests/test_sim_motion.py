"""Human-like motion: minimum-jerk paths, action builders, operator profiles, Test A durations."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import twin_dataset

from ringseg.core.errors import ParameterError
from ringseg.core.model import JAW_CLOSED_RAD, SHORT_ACTIONS
from ringseg.io.labels import read_labels
from ringseg.io.scene import default_scene
from twin import motion as mo
from twin.dataset import items
from twin.operators import PROFILES, get_operator


def test_min_jerk_profile():
    s = np.linspace(0, 1, 1001)
    y = mo.min_jerk(s)
    assert y[0] == 0 and y[-1] == 1 and np.all(np.diff(y) >= 0)
    v = np.gradient(y, s)
    assert abs(v[0]) < 1e-3 and abs(v[-1]) < 1e-3 and abs(v[500] - 1.875) < 1e-3  # peak speed 15/8
    assert mo.min_jerk(np.array([-1.0, 2.0])).tolist() == [0.0, 1.0]


def _start(scene, arm="PSM1"):
    p = np.array([0.0, 0.045, 0.055])
    return mo.ArmState(p, mo.tool_rotation(scene.board_from_rcm[arm], p, 0.3), 0.0)


@pytest.mark.parametrize("name", sorted(PROFILES))
def test_move_reaches_its_goal_through_the_approach_via_point(name):
    scene = default_scene()
    op = get_operator(name)
    start = _start(scene)
    goal = np.array([-0.06, 0.05, 0.012])
    R = mo.tool_rotation(scene.board_from_rcm["PSM1"], goal)
    for seed in range(5):
        rng = np.random.default_rng(seed)
        m = mo.move_to(start, goal, R, 2.5, 100.0, op, rng, approach_m=0.02, jaw_goal=op.jaw_open, pause=0.4)
        assert len(m) == 250
        assert np.allclose(m.p[-1], goal, atol=1e-9) and np.allclose(m.R[-1], R, atol=1e-9)
        assert np.allclose(m.p[:40], start.p, atol=1e-12)  # still during the pause
        assert abs(m.jaw[-1] - op.jaw_open) < 1e-9 and m.jaw[0] == 0.0
        # the last centimetre is a descent: arriving from above the goal
        near = np.linalg.norm(m.p[:, :2] - goal[:2], axis=1) < 0.002
        assert m.p[near, 2].max() > goal[2] + 0.01
        v = np.linalg.norm(np.diff(m.p, axis=0), axis=1) * 100.0
        assert v.max() < 0.3 and v[-1] < 0.01  # smooth, and at rest on arrival


def test_grasp_and_release_jaw_profiles_cross_the_closed_threshold_once():
    scene = default_scene()
    op = get_operator("intermediate")
    rng = np.random.default_rng(0)
    s = _start(scene)
    opened = mo.release(s, 0.8, 100.0, op, rng, retract=np.array([0, 0, 0.01]))
    assert opened.jaw[-1] > 0.8 and np.allclose(opened.p[-1], s.p + [0, 0, 0.01])
    closed = mo.grasp(opened.end, opened.end.p + [0.002, 0, 0], 0.9, 100.0, op, rng, pause=0.2)
    assert abs(closed.jaw[-1] - mo.JAW_HOLD_RAD) < 1e-9
    below = closed.jaw < JAW_CLOSED_RAD
    assert below[-1] and np.count_nonzero(below[1:] != below[:-1]) == 1


def test_profiles_differ_in_speed_tremor_and_corrections():
    ex, no = get_operator("expert"), get_operator("novice")
    rng = np.random.default_rng(1)
    d_ex = [ex.timing("move_ring", 0.08, rng)[1] for _ in range(400)]
    d_no = [no.timing("move_ring", 0.08, rng)[1] for _ in range(400)]
    assert np.mean(d_no) > 2 * np.mean(d_ex)
    assert np.std(d_no) > 2 * np.std(d_ex)
    assert no.tremor_m > ex.tremor_m and no.correction_p > ex.correction_p and no.jaw_s > ex.jaw_s
    assert no.wrist_sd > ex.wrist_sd and no.curvature > ex.curvature
    tr = mo.tremor(3000, 100.0, no, rng)
    f = np.fft.rfftfreq(3000, 0.01)
    spec = np.abs(np.fft.rfft(tr[:, 0]))
    assert 6.0 < f[np.argmax(spec)] < 10.0  # physiological tremor band
    with pytest.raises(ParameterError, match="--operator: expected one of expert"):
        get_operator("surgeon")


def test_the_autonomous_profile_replays_without_human_variability():
    robot, human = get_operator("autonomous"), get_operator("intermediate")
    rng = np.random.default_rng(2)
    d_robot = [robot.timing("move_peg", 0.08, rng) for _ in range(400)]
    d_human = [human.timing("move_peg", 0.08, rng) for _ in range(400)]
    assert abs(np.mean([d for _, d in d_robot]) / np.mean([d for _, d in d_human]) - 1) < 0.25  # human speeds
    assert np.std([d for _, d in d_robot]) < 0.3 * np.std([d for _, d in d_human])
    assert max(p for p, _ in d_robot) < 1.0 < max(p for p, _ in d_human)  # no hesitation
    assert robot.correction_p == 0 and robot.hesitation_p == 0
    assert not np.any(mo.tremor(1000, 100.0, robot, rng))


@pytest.mark.slow
def test_test_a_durations_match_the_paper(tmp_path_factory):
    """Paper, Test A: gripper actions and extract 1.05 +- 1.09 s, moves 3.69 +- 2.90 s (means within 25 %).
    The executions are those of ``ringseg dataset test-a --seed 0`` (the twin's labels beside each)."""
    folder = twin_dataset(tmp_path_factory, "test-a", seed=0)
    recordings = json.loads((folder / "manifest.json").read_text())["recordings"]
    assert [(r["path"], r["operator"]) for r in recordings] == [(f"{it.name}.bag", it.operator) for it in items("test-a", 0)]
    short, moves, per_op = [], [], {}
    for rec in recordings:
        for s in read_labels(folder / rec["labels"]):
            (short if s.action in SHORT_ACTIONS else moves).append(s.duration)
            if s.action not in SHORT_ACTIONS:
                per_op.setdefault(rec["operator"], []).append(s.duration)
    assert len(short) + len(moves) == 9 * 34
    assert abs(np.mean(short) - 1.05) < 0.25 * 1.05, np.mean(short)
    assert abs(np.mean(moves) - 3.69) < 0.25 * 3.69, np.mean(moves)
    assert abs(np.std(short) - 1.09) < 0.5 * 1.09, np.std(short)  # the spread comes from the mixture
    assert abs(np.std(moves) - 2.90) < 0.5 * 2.90, np.std(moves)
    means = [np.mean(per_op[o]) for o in ("expert", "intermediate", "novice")]
    assert means[0] < means[1] < means[2]
