"""Executions in the twin: rings move by the twin's rules, and agree with the labels from the plan."""

from __future__ import annotations

import numpy as np
import pytest

from twin.execute import execute
from twin.execution import agrees
from twin.kinematics import fk
from twin.planner import reach
from twin.scenarios import arm_y, make_scenario

COUNTS = {"standard": 34, "occupied": 17, "fallen": 18, "simultaneous": 12}


@pytest.fixture(scope="module")
def runs():
    return {name: execute(make_scenario(name, 4), "intermediate", 4) for name in COUNTS}


def _assert_valid(ex):
    """Every ring on its own peg; the world agrees with the plan after every action; no peg holds two
    rings; each arm's jaw pivot stays in its own half (it touches only what it can reach)."""
    assert ex.final == {c: f"peg:{c}" for c in ("red", "green", "blue", "yellow")}
    assert ex.checks and not ex.disagreements
    by_segment = {}
    for i, ring, _, got in ex.checks:
        by_segment.setdefault(i, []).append(got)
    for states in by_segment.values():
        pegs = [s for s in states if s.startswith("peg:")]
        assert len(pegs) == len(set(pegs))
    scene = ex.scenario.scene
    ay = arm_y(scene)
    rr = scene.ring_radius
    for name, arm in ex.trace.arms.items():
        side = np.sign(ay[name])
        assert np.all(side * arm.position[:, 1] > -rr), name  # at most a ring radius past the dashed line
    segs = ex.trace.segments
    for s in segs:
        if s.action == "move_ring":
            i = int(round(s.end * 100))
            assert reach(ex.trace.arms[s.arm].position[i, 1], ay) == s.arm


def _assert_recording(ex):
    tr = ex.trace
    assert tr.time[0] == 0.0 and abs(tr.rate_hz - 100.0) < 1e-6
    for name, arm in tr.arms.items():
        local = fk(arm.joints)
        T = np.asarray(ex.scenario.scene.board_from_rcm[name])[None] @ local
        assert np.allclose(arm.local_position, local[:, :3, 3], atol=1e-12)
        assert np.allclose(arm.position, T[:, :3, 3], atol=1e-12)
        assert np.all(np.einsum("ij,ij->i", arm.orientation[1:], arm.orientation[:-1]) > 0)
        assert arm.jaw.shape == tr.time.shape


@pytest.mark.parametrize("name", sorted(COUNTS))
def test_scenarios_in_the_twin(runs, name):
    ex = runs[name]
    _assert_valid(ex)
    _assert_recording(ex)
    segs = ex.trace.segments
    assert len(segs) == COUNTS[name]
    for arm in ex.trace.arms:  # each arm's own segments never overlap
        own = [s for s in segs if s.arm == arm]
        assert all(a.end <= b.start + 1e-9 for a, b in zip(own, own[1:]))
    if name == "simultaneous":
        p1 = [s for s in segs if s.arm == "PSM1"]
        p2 = [s for s in segs if s.arm == "PSM2"]
        overlap = sum(max(0.0, min(a.end, b.end) - max(a.start, b.start)) for a in p1 for b in p2)
        assert overlap > 0.5 * min(p1[-1].end, p2[-1].end)  # both arms work at the same time
    else:  # sequential: the labels tile the whole timeline
        assert segs[0].start == 0.0 and abs(segs[-1].end - ex.trace.duration) < 1e-9
        assert all(abs(a.end - b.start) < 1e-9 for a, b in zip(segs, segs[1:]))


def test_ring_states_follow_the_twin_rules_during_a_hand_over(runs):
    ex = runs["standard"]
    checks = {(i, ring): (want, got) for i, ring, want, got in ex.checks}
    segs = ex.trace.segments
    i = next(k for k, s in enumerate(segs) if s.action == "move_center")
    ring, giver, taker = segs[i].color, segs[i].arm, segs[i + 1].arm
    assert checks[(i, ring)][1] == f"held:{giver}"
    assert checks[(i + 1, ring)][1] == f"held:{taker}"  # the second arm's grasp takes it
    assert checks[(i + 2, ring)][1] == f"held:{taker}"  # the first arm's release leaves it there
    assert agrees("held:PSM1|PSM2", "held:PSM2") and not agrees("held:PSM1|PSM2", "falling")
    assert not agrees("peg:red", "peg:grey0")


def test_fallen_ring_drops_by_physics_and_is_picked_up_from_the_base(runs):
    ex = runs["fallen"]
    segs = ex.trace.segments
    k = next(i for i, s in enumerate(segs) if s.action == "move_peg" and segs[i + 1].action == "move_ring")
    ring = segs[k].color
    assert [s.action for s in segs[k + 1:k + 5]] == ["move_ring", "grasp", "move_peg", "release"]
    checks = {(i, r): got for i, r, _, got in ex.checks}
    assert checks[(k, ring)] == "base"  # fallen by the twin's physics, at rest
    assert checks[(k + 1, ring)] == "base" and checks[(k + 2, ring)] == f"held:{segs[k + 2].arm}"
    # during the slip the jaw opened above pi/8 in the middle of the move
    jaw = ex.trace.arms[segs[k].arm].jaw[int(segs[k].start * 100):int(segs[k].end * 100)]
    assert jaw[0] < np.pi / 8 < jaw[-1]
    assert sum(s.action == "move_center" for s in segs) == 1  # the paper: once in this execution


def test_same_seed_same_execution():
    a = execute(make_scenario("simultaneous", 9), "novice", 9)
    b = execute(make_scenario("simultaneous", 9), "novice", 9)
    c = execute(make_scenario("simultaneous", 9), "novice", 10)
    assert a.trace.segments == b.trace.segments
    assert np.array_equal(a.trace.arms["PSM1"].joints, b.trace.arms["PSM1"].joints)
    assert a.trace.segments != c.trace.segments


def test_twenty_random_layouts_end_with_every_ring_on_its_own_peg():
    counts = []
    for seed in range(20):
        ex = execute(make_scenario("random", seed), "expert", seed)
        _assert_valid(ex)
        counts.append(len(ex.trace.segments))
    assert len(set(counts)) > 3
