"""Per-arm segmentation tracks: the label-free bimanual test, each arm segmented on its own features
and fluents, each track's truth and result rows, and one recording's tracks kept together."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ringseg.core.errors import ParameterError
from ringseg.core.model import ArmTrace, Segment, Signature, Trace
from ringseg.evaluation.evaluate import evaluate
from ringseg.identify.features import F2_KINDS
from ringseg.identify.params import IdentifyParams
from ringseg.identify.pipeline import executions, identify, segment_trace
from ringseg.identify.segmentation import SegmentationParams
from ringseg.identify.tracks import (
    ArmFluents,
    arm_atoms,
    arm_signature,
    moving_together,
    track_slots,
)
from ringseg.io.result import result_json

RATE = 100.0
DURATION = 13.0
# each arm's moves (start s, end s, target xyz); PSM2's start 1.2 s after PSM1's: both move at once
MOVES = {"PSM1": [(1.5, 4.5, (0.04, 0.03, 0.02)), (6.0, 9.0, (-0.03, 0.05, 0.05))],
         "PSM2": [(2.7, 5.7, (0.02, -0.06, 0.03)), (7.2, 10.2, (-0.04, -0.01, 0.06))]}


def smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def arm_path(t: np.ndarray, moves, start=(0.0, 0.0, 0.06), rng=None) -> np.ndarray:
    pos = np.tile(np.asarray(start, dtype=float), (len(t), 1))
    p = np.asarray(start, dtype=float)
    for a, b, q in moves:
        m = t >= a
        pos[m] = p + (np.asarray(q) - p) * smoothstep((t[m] - a) / (b - a))[:, None]
        p = np.asarray(q, dtype=float)
    if rng is not None:
        pos += rng.normal(0, 2e-5, pos.shape)
    return pos


def bimanual_trace(moves=MOVES, seed: int = 0):
    """Both arms move (per ``moves``); each arm's fluent ``at(arm, ring, k)`` changes where its own
    moves start and end. Returns (trace, fluents_at)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, DURATION, 1.0 / RATE)
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (len(t), 1))
    arms, segs = {}, []
    for name, mv in moves.items():
        arms[name] = ArmTrace(name, jaw=np.full(len(t), 0.8) + rng.normal(0, 1e-4, len(t)),
                              position=arm_path(t, mv, rng=rng), orientation=quat.copy())
        edges = [0.0] + [x for a, b, _ in mv for x in (a, b)] + [DURATION - 1.0 / RATE]
        for k, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
            segs.append(Segment(a, b, name, "move_ring" if k % 2 else "release"))

    def fluents_at(x: float):
        atoms = {("on", "blue", "grey0")}
        for name, mv in moves.items():
            done = sum(e - 0.3 <= x for a, b, _ in mv for e in (a, b))  # changepoints come a little early
            atoms.add(("at", name, "ring", f"r{done}"))
            atoms.add(("reachable", name, "ring", "blue"))
        return frozenset(atoms)

    return Trace(time=t, arms=arms, segments=tuple(sorted(segs, key=lambda s: (s.start, s.arm)))), fluents_at


def near(times, targets, tol: float = 0.45) -> bool:
    return len(times) == len(targets) and all(abs(a - b) <= tol for a, b in zip(sorted(times), sorted(targets)))


# ------------------------------------------------------------------------------------------ the test

def test_moving_together_is_the_shared_fraction_of_motion():
    t = np.arange(0.0, DURATION, 1.0 / RATE)
    sig = lambda m1, m2: np.hstack([arm_path(t, m1), np.zeros((len(t), 5)), arm_path(t, m2, (0, -0.05, 0.06)),
                                    np.zeros((len(t), 5))])
    both = moving_together(t, sig(MOVES["PSM1"], MOVES["PSM1"]), 0.01, 1.5)
    assert both > 0.95  # the same moves at the same times
    alternating = moving_together(t, sig(MOVES["PSM1"][:1], [(6.0, 9.0, (0.02, -0.06, 0.03))]), 0.01, 1.5)
    assert alternating == 0.0
    overlapping = moving_together(t, sig(MOVES["PSM1"], MOVES["PSM2"]), 0.01, 1.5)
    assert 0.3 < overlapping < 0.8  # PSM2 starts 1.2 s into each 3 s move of PSM1
    still = np.hstack([np.zeros((len(t), 8)), np.full((len(t), 8), np.nan)])
    assert moving_together(t, still, 0.01, 1.5) == 0.0
    assert moving_together(t[:10], sig(MOVES["PSM1"], MOVES["PSM1"])[:10], 0.01, 1.5) == 0.0


def test_a_too_short_trace_gets_segmentations_named_error():
    trace, src = bimanual_trace()
    short = replace(trace, time=trace.time[:8], segments=None,
                    arms={k: replace(a, jaw=a.jaw[:8], position=a.position[:8], orientation=a.orientation[:8])
                          for k, a in trace.arms.items()})
    with pytest.raises(ParameterError, match="samples"):
        segment_trace(short, src, params("auto"), "short")


def test_track_slots_follow_the_choice_and_the_test():
    trace, _ = bimanual_trace()
    sig = trace.signature()
    assert track_slots(sig, "joint", 0.01, 0.2, 1.5) == [None]
    assert track_slots(sig, "apart", 0.01, 0.2, 1.5) == [0, 1]
    assert track_slots(sig, "auto", 0.01, 0.2, 1.5) == [0, 1]
    assert track_slots(sig, "auto", 0.01, 0.95, 1.5) == [None]  # a stricter fraction: one timeline


def test_arm_signature_holds_the_other_arm_still():
    trace, _ = bimanual_trace()
    sig = trace.signature()
    one = arm_signature(sig, 0)
    assert np.array_equal(one.values[:, :8], sig.values[:, :8])
    assert np.ptp(one.values[:, 8:], axis=0).max() == 0.0
    assert np.ptp(sig.values[:, 8:11], axis=0).max() > 0.03  # the input is not changed
    assert isinstance(one, Signature) and one.arms == sig.arms


def test_arm_atoms_keep_what_names_the_arm():
    atoms = {("at", "PSM1", "ring", "red"), ("closed_gripper", "PSM2"), ("on", "red", "grey1"),
             ("reachable", "PSM1", "peg", "grey1"), ("at_center", "PSM1")}
    assert arm_atoms(atoms, "PSM1") == {("at", "PSM1", "ring", "red"), ("at_center", "PSM1")}
    assert arm_atoms(atoms, "PSM2") == {("closed_gripper", "PSM2")}
    assert arm_atoms(None, "PSM1") is None


def test_arm_fluents_keep_the_arms_own_and_pass_prefetch_on():
    seen = []

    class Source:
        def __call__(self, t):
            return frozenset({("closed_gripper", "PSM2"), ("at_center", "PSM1")})

        def prefetch(self, times):
            seen.extend(times)

    src = ArmFluents(Source(), "PSM1")
    assert src(2.0) == {("at_center", "PSM1")}
    assert src.features_atoms(2.0) == {("at_center", "PSM1")}
    ring = ArmFluents(lambda t: frozenset({("on", "red", "grey1"), ("in_hand", "PSM2", "ring", "blue")}), "PSM1")
    assert ring(1.0) == frozenset() and ring.features_atoms(1.0) == {("on", "red", "grey1")}
    assert ArmFluents(lambda t: None, "PSM1")(1.0) is None
    src.prefetch([1.0, 2.0])
    assert seen == [1.0, 2.0]
    assert not hasattr(ArmFluents(lambda t: None, "PSM1"), "prefetch")


def test_tracks_parameters_are_checked():
    with pytest.raises(ParameterError, match="tracks"):
        SegmentationParams(tracks="both").check()
    with pytest.raises(ParameterError, match="track_fraction"):
        SegmentationParams(track_fraction=1.0).check()
    with pytest.raises(ParameterError, match="track_speed_mps"):
        SegmentationParams(track_speed_mps=0.0).check()


# ------------------------------------------------------------------------------- the segmentation

def params(tracks: str) -> IdentifyParams:
    return IdentifyParams(segmentation=SegmentationParams(tracks=tracks))


def test_each_arm_is_cut_at_its_own_motions_only():
    trace, src = bimanual_trace()
    tracks = segment_trace(trace, src, params("auto"), "run")
    assert [t.track for t in tracks] == ["PSM1", "PSM2"]
    for tr in tracks:
        ends = [x for a, b, _ in MOVES[tr.track] for x in (a, b)]
        assert near(tr.segmentation.changepoints, ends), (tr.track, tr.segmentation.changepoints)
        assert {s[2] for s in tr.truth} == {"move_ring", "release"}
        assert len(tr.truth) == 5  # that arm's true segments only
        slot = tr.arms.index(tr.track)
        assert not tr.features.acting[:, 1 - slot].any() and tr.features.acting[:, slot].any()
        # a track's fluents (its f2) are its arm's own and the rings on pegs
        assert all(fl and {a[1] for a in fl if a[0] != "on"} == {tr.track} for fl in tr.fluents)
        assert all(("on", "blue", "grey0") in fl for fl in tr.fluents)
        f2 = tr.features.f2.reshape(-1, 6, 2)  # the track's arm leads every segment, moving or not
        assert f2[:, :, 0].any(axis=1).all() and not np.delete(f2, F2_KINDS.index("on"), axis=1)[:, :, 1].any()
        assert not tr.features.f3.reshape(-1, 2, 8)[:, 1].any()
        assert not tr.features.f1.reshape(-1, 2, 48)[:, 1].any()
    joint = segment_trace(trace, src, params("joint"), "run")
    assert len(joint) == 1 and joint[0].track is None
    assert len(joint[0].truth) == 10
    cps = joint[0].segmentation.changepoints
    assert len(cps) < 8  # the union of both arms' 8 motion ends, thinned by the 1 s spacing
    assert all(abs(c - min([x for m in MOVES.values() for a, b, _ in m for x in (a, b)],
                           key=lambda x: abs(x - c))) <= 0.45 for c in cps)


def test_an_arm_track_is_filtered_by_that_arms_fluents_only():
    trace, src = bimanual_trace()

    def frozen_psm1(x: float):  # PSM1's own fluents stop changing after 7.5 s; PSM2's go on
        now, then = src(x), src(min(x, 7.5))
        return frozenset({a for a in now if a[1] != "PSM1"} | {a for a in then if a[1] == "PSM1"})

    psm1 = segment_trace(trace, frozen_psm1, params("apart"), "run")[0]
    assert psm1.track == "PSM1"
    assert near(psm1.segmentation.removed_by_fluents, [9.0])  # the whole set changed there (PSM2 moved)
    assert near(psm1.segmentation.changepoints, [1.5, 4.5, 6.0])


def test_tracks_of_one_recording_are_one_execution_in_identification_and_results():
    both, src = bimanual_trace()
    one_arm = {"PSM1": MOVES["PSM1"], "PSM2": []}
    seq, src2 = bimanual_trace(one_arm, seed=1)
    ident = identify([seq, both, seq], [src2, src, src2], params("auto"), ["a", "b", "c"])
    assert [t.track for t in ident.traces] == [None, "PSM1", "PSM2", None]
    assert executions(ident.traces) == [0, 1, 1, 2]
    assert len(ident.per_trace_ms()) == 3
    res = result_json(ident, "truth")
    rows_b = [r for r in res["segments"] if r["recording"] == "b"]
    assert {tuple(r["arms"]) for r in rows_b} == {("PSM1",), ("PSM2",)}
    assert all(r["track"] == r["arms"][0] for r in rows_b)
    assert not any("track" in r for r in res["segments"] if r["recording"] != "b")
    assert sum(r["arms"] == ["PSM2"] for r in rows_b) == len(ident.traces[2].bounds)
    ev = evaluate(ident)
    assert ev["segments"]["true"] == len(seq.segments) * 2 + len(both.segments)
    # each arm's segments are matched to that arm's truth: PSM2's moves are covered by PSM2's track
    assert ev["matching_score"]["move_ring"] > 90.0
    joint = evaluate(identify([seq, both, seq], [src2, src, src2], params("joint"), ["a", "b", "c"]))
    assert joint["matching_score"]["move_ring"] < ev["matching_score"]["move_ring"]


def test_tracks_default_is_auto_and_the_cli_offers_the_choice():
    import argparse

    from ringseg.cli.identify import add_identification_arguments, params_from_args

    assert SegmentationParams().tracks == "auto"
    ap = argparse.ArgumentParser()
    add_identification_arguments(ap)
    assert params_from_args(ap.parse_args([])).segmentation.tracks == "auto"
    assert params_from_args(ap.parse_args(["--tracks", "joint"])).segmentation.tracks == "joint"
    assert replace(params("apart"), mode="unsupervised").segmentation.tracks == "apart"


def test_identify_command_segments_a_bimanual_bag_per_arm(tmp_path, capsys):
    import json

    from ringseg.cli import main
    from ringseg.io import write_recording

    trace, _ = bimanual_trace()
    bag = write_recording(trace, tmp_path / "both.bag")
    out = tmp_path / "result.json"
    assert main(["identify", str(bag), "--mode", "unsupervised", "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert "in 1 recording(s)" in said and "segmented per arm" in said
    rows = json.loads(out.read_text())["segments"]
    assert {r["track"] for r in rows} == {"PSM1", "PSM2"}
    for arm in ("PSM1", "PSM2"):  # each arm's segments tile the recording
        mine = sorted((r["start"], r["end"]) for r in rows if r["track"] == arm)
        assert mine[0][0] == pytest.approx(0.0) and mine[-1][1] == pytest.approx(trace.time[-1])
        assert all(b == pytest.approx(c) for (_, b), (c, _) in zip(mine[:-1], mine[1:]))
    assert main(["identify", str(bag), "--mode", "unsupervised", "--tracks", "joint", "--out", str(out), "--overwrite"]) == 0
    assert not any("track" in r for r in json.loads(out.read_text())["segments"])


def test_actions_of_both_arms_are_each_tracks_truth():
    trace, src = bimanual_trace()
    both = tuple(Segment(s.start, s.end, "both", s.action) for s in trace.segments if s.arm == "PSM1")
    trace = replace(trace, segments=both)
    tracks = segment_trace(trace, src, params("apart"), "run")
    assert [len(t.truth) for t in tracks] == [5, 5]


@pytest.mark.slow
def test_jigsaws_trials_stay_one_timeline_by_default(tmp_path, shared):
    import json

    from ringseg.cli import main

    assert IdentifyParams.for_inputs(kind="jigsaws").segmentation.tracks == "joint"
    assert IdentifyParams.for_inputs(kind="jigsaws", tracks="apart").segmentation.tracks == "apart"
    assert IdentifyParams.for_inputs(kind="dataset").segmentation.tracks == "auto"

    task = shared("jigsaws", "Knot_Tying")
    out = tmp_path / "result.json"
    assert main(["identify", str(task), "--frames", "none", "--mode", "unsupervised", "--out", str(out)]) == 0
    rows = json.loads(out.read_text())["segments"]
    assert rows and not any("track" in r for r in rows)  # gestures are both hands'
    assert main(["identify", str(task), "--frames", "none", "--mode", "unsupervised", "--tracks", "auto",
                 "--out", str(out), "--overwrite"]) == 0
    assert any("track" in r for r in json.loads(out.read_text())["segments"])  # though both hands move at once
    assert main(["evaluate", str(task), "--frames", "none", "--tracks", "apart", "--json", str(tmp_path / "e.json")]) == 0
    ev = json.loads((tmp_path / "e.json").read_text())
    assert ev["segments"]["true"] == 2 * 355  # every gesture is each hand's track's truth
