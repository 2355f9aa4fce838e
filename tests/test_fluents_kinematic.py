"""The kinematic fluent source (--frames kinematic): each atom on signals with a known answer."""

import numpy as np
import pytest

from ringseg.core.errors import ParameterError
from ringseg.core.model import ArmTrace, Trace
from ringseg.fluents.kinematic import KinematicFluents, KinematicParams, hysteresis, jaw_closed, jaw_holding, tool_still
from ringseg.fluents.registry import atom_kind, format_atom

RATE = 100.0
#: A 10 mm jaw closing on a 5 mm object stops at 2 atan(2.5 / 10) rad.
OBJECT_RAD = 2 * np.arctan(2.5 / 10)


def jaw_profile(closed_at: float) -> tuple[np.ndarray, np.ndarray]:
    """Open (1 rad) 0-2 s, closing empty to 0 rad 2-3 s, held 3-5 s, reopening 5-6 s, open 6-8 s,
    closing to ``closed_at`` 8-9 s, held 9-12 s."""
    t = np.arange(0, 12, 1 / RATE)
    knots = [(0, 1), (2, 1), (3, 0), (5, 0), (6, 1), (8, 1), (9, closed_at), (12, closed_at)]
    return t, np.interp(t, *zip(*knots))


def at(t: np.ndarray, s: float) -> int:
    return int(np.searchsorted(t, s))


def test_a_jaw_closing_on_a_5mm_object_is_holding_and_an_empty_close_is_not():
    p = KinematicParams()
    t, j = jaw_profile(OBJECT_RAD)
    hold = jaw_holding(t, j, p)
    assert hold[at(t, 10.5)] and hold[at(t, 11.0)]
    assert not hold[at(t, 4.0)] and not hold[at(t, 1.0)] and not hold[at(t, 7.0)]
    closed = jaw_closed(t, j, p)
    assert closed[at(t, 4.0)] and not closed[at(t, 1.0)] and not closed[at(t, 7.0)]


def test_the_closed_rule_reads_the_recording_s_own_jaw_range():
    t, j = jaw_profile(0.0)
    p = KinematicParams()
    shifted = jaw_closed(t, j * 1.4 - 0.9, p)  # a JIGSAWS-like convention: -0.9 closed, 0.5 open
    assert np.array_equal(shifted, jaw_closed(t, j, p))
    assert not jaw_closed(t, np.full_like(t, 0.3), p).any()  # a jaw that never moves is never closed


def test_hysteresis_does_not_chatter_between_its_thresholds():
    x = np.array([1.0, 0.5, 0.2, 0.5, 0.4, 0.6, 0.8, 0.5, 0.2])
    assert hysteresis(x, 0.3, 0.7).tolist() == [False, False, True, True, True, True, False, False, True]


def test_still_is_a_speed_under_10_mm_per_s():
    t = np.arange(0, 6, 1 / RATE)
    x = np.where(t < 2, 0.0, np.where(t < 4, 0.02 * (t - 2), 0.04))  # 20 mm/s from 2 to 4 s
    pos = np.c_[x, np.zeros_like(t), np.zeros_like(t)]
    still = tool_still(t, pos, KinematicParams())
    assert still[at(t, 1.0)] and not still[at(t, 3.0)] and still[at(t, 5.0)]
    slow = np.c_[0.005 * t, np.zeros_like(t), np.zeros_like(t)]  # 5 mm/s
    assert tool_still(t, slow, KinematicParams()).all()


def test_the_source_gives_registered_atoms_at_the_sample_at_or_before_t():
    t, j = jaw_profile(OBJECT_RAD)
    pos = np.zeros((len(t), 3))
    tr = Trace(time=t, arms={"PSM1": ArmTrace("PSM1", jaw=j, position=pos)})
    src = KinematicFluents(tr, KinematicParams(atoms=("closed_gripper", "holding", "still")))
    assert src(4.0) == {("closed_gripper", "PSM1"), ("still", "PSM1")}
    assert src(10.5) == {("holding", "PSM1"), ("still", "PSM1")}
    assert src(1.0) == {("still", "PSM1")} and src.frames == 3
    assert atom_kind(("holding", "PSM1")) == "holding" and format_atom(("still", "PSM2")) == "still(psm2)"
    default = KinematicFluents(tr)
    assert default(4.0) == {("closed_gripper", "PSM1")} and default(1.0) == frozenset()


def test_a_trace_without_a_jaw_says_nothing_so_every_changepoint_stays():
    t = np.arange(0, 3, 1 / RATE)
    tr = Trace(time=t, arms={"PSM2": ArmTrace("PSM2", position=np.zeros((len(t), 3)))})
    src = KinematicFluents(tr)
    assert src.states == {} and src(1.0) is None


def test_bad_kinematic_parameters_are_refused():
    with pytest.raises(ParameterError):
        KinematicParams(atoms=("touching",)).check()
    with pytest.raises(ParameterError):
        KinematicParams(close_fraction=0.8, open_fraction=0.7).check()
