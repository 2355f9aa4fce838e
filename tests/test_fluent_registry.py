"""The fluent registry: the paper's kinds as records, and a kind registered in one place reaching every
consumer (fluents, text forms both ways, f2, the fluent filter, per-arm tracks, validation, viewer)."""

from __future__ import annotations

import numpy as np
import pytest

from ringseg.core.errors import InputFileError, ParameterError
from ringseg.core.model import ObjectPoses
from ringseg.fluents.arms import ArmState
from ringseg.fluents.compute import compute_fluents
from ringseg.fluents.kind import AtomForm, FluentKind, Instant
from ringseg.fluents.registry import (
    F2_KINDS,
    FLUENT_KINDS,
    atom_from_term,
    atom_kind,
    atom_objects,
    format_atom,
    kinds,
    register,
    registered,
    unregister,
)
from ringseg.identify.features import f2_from_atoms, segment_features
from ringseg.identify.params import IdentifyParams
from ringseg.identify.pipeline import identify_authors
from ringseg.identify.segmentation import filter_by_fluents
from ringseg.identify.tracks import ArmFluents, arm_atoms
from ringseg.io.authors import parse_atom, read_authors_segments
from ringseg.io.result import result_json
from ringseg.perception.validate import compare, summarize, visible_atoms
from viewer.result import parse_result
from viewer.timeline import build_timeline

NEAR_M = 0.02
NEAR_ATOM = ("near", "PSM1", "PSM2")
RR = 0.01


def near_rule(s: Instant):
    """Both tools closer than NEAR_M (m), each pair once in name order."""
    names = list(s.arms)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            if np.linalg.norm(s.arms[a].position - s.arms[b].position) < NEAR_M:
                yield {"arm": a, "arm2": b}


NEAR = FluentKind("near", (AtomForm(("near", "{arm}", "{arm2}")),), near_rule)


@pytest.fixture
def near():
    before = kinds()
    with registered(NEAR):
        yield NEAR
    assert kinds() == before


def objects(**rings) -> ObjectPoses:
    return ObjectPoses(rings={c: np.array(p, float) for c, p in rings.items()}, pegs={}, base=None, ring_radius=RR)


def arms(gap_m: float, jaw: float = 1.0) -> dict[str, ArmState]:
    return {"PSM1": ArmState(np.array([0.0, gap_m / 2, 0.05]), jaw),
            "PSM2": ArmState(np.array([0.0, -gap_m / 2, 0.05]), jaw)}


# ------------------------------------------------------------------------------ the paper's kinds

def test_the_paper_kinds_in_f2_order():
    assert tuple(FLUENT_KINDS) == ("at_ring", "at_peg", "in_hand", "on", "closed_gripper", "at_center", "reachable",
                                   "holding", "still")
    assert F2_KINDS == ("at_ring", "at_peg", "in_hand", "on", "closed_gripper", "at_center")
    assert len(F2_KINDS) == 6 and F2_KINDS.index("on") == 3 and "reachable" not in F2_KINDS
    assert [k.name for k in kinds() if k.per_arm] == ["at_ring", "at_peg", "in_hand", "closed_gripper", "at_center",
                                                      "holding", "still"]


@pytest.mark.parametrize("atom, text", [
    (("at", "PSM1", "ring", "red"), "at(psm1,ring,red)"),
    (("at", "PSM2", "peg", "blue"), "at(psm2,peg,blue)"),
    (("in_hand", "PSM1", "ring", "green"), "in_hand(psm1,ring,green)"),
    (("on", "yellow", "red"), "on(ring,yellow,peg,red)"),
    (("closed_gripper", "PSM2"), "closed_gripper(psm2)"),
    (("at_center", "PSM1"), "at(psm1,center)"),
    (("reachable", "PSM1", "ring", "red"), "reachable(psm1,ring,red)"),
    (("reachable", "PSM2", "peg", "yellow"), "reachable(psm2,peg,yellow)")])
def test_text_forms_both_ways(atom, text):
    assert format_atom(atom) == text
    assert parse_atom(text, "x") == atom


def test_authors_names_and_objects():
    assert atom_from_term("placed", ["ring", "red", "peg", "white2"]) == ("on", "red", "grey1")
    assert atom_from_term("reachable", ["psm2", "peg", "white4"]) == ("reachable", "PSM2", "peg", "grey3")
    assert format_atom(("on", "red", "grey1")) == "on(ring,red,peg,grey)"
    assert atom_from_term("at", ["psm1", "table"]) is None
    assert atom_from_term("closed_gripper", [""]) is None  # an empty argument is no arm
    assert atom_objects(("on", "red", "grey1")) == ("ring:red", "peg:grey1")
    assert atom_objects(("reachable", "PSM1", "peg", "grey0")) == ("peg:grey0",)
    assert atom_objects(("at_center", "PSM1")) == ()
    with pytest.raises(ParameterError, match="unknown fluent atom"):
        atom_kind(("at", "PSM1", "table", "t"))


# ------------------------------------------------------------------------- a kind added in one place

def test_compute_fluents_emits_the_registered_kind(near):
    assert NEAR_ATOM in compute_fluents(objects(), arms(NEAR_M - 1e-6))
    assert NEAR_ATOM not in compute_fluents(objects(), arms(NEAR_M + 1e-6))
    assert atom_kind(NEAR_ATOM) == "near" and FLUENT_KINDS[-1] == "near"


def test_without_the_kind_nothing_knows_it():
    assert "near" not in FLUENT_KINDS
    assert not any(a[0] == "near" for a in compute_fluents(objects(), arms(0.0)))
    with pytest.raises(InputFileError, match="unknown fluent atom"):
        parse_atom("near(psm1,psm2)", "x")
    with pytest.raises(ParameterError, match="unknown fluent atom"):
        format_atom(NEAR_ATOM)


def test_f2_gains_a_column_pair(near):
    paper = {("closed_gripper", "PSM1"), ("on", "red", "grey0")}
    assert len(F2_KINDS) == 7 and F2_KINDS[-1] == "near"
    f2 = f2_from_atoms(paper | {NEAR_ATOM})
    assert f2.shape == (14,) and f2[-2:].tolist() == [True, False]
    assert f2[:12].tolist() == f2_from_atoms(paper)[:12].tolist()
    assert f2_from_atoms(None).shape == (14,)
    # "acting" slots: the kind's subject is its {arm}
    assert f2_from_atoms({NEAR_ATOM}, ("PSM2", "PSM1"))[-2:].tolist() == [False, True]
    time = np.linspace(0.0, 2.0, 201)
    feats = segment_features(time, np.zeros((201, 16)), [(0.0, 1.0), (1.0, 2.0)], [frozenset({NEAR_ATOM}), None])
    assert feats.f2.shape == (2, 14) and feats.f2[0, -2:].tolist() == [True, False] and not feats.f2[1].any()


def test_the_fluent_filter_keeps_a_changepoint_where_only_it_changes(near):
    """The tools come together at t = 2 s: only ``near`` changes, and that cut is kept."""
    def source(t):
        return compute_fluents(objects(red=(0.3, 0.0, 0.0)), arms(0.1 if t < 2.0 else 0.01))

    times = np.array([1.0, 2.0, 3.0])
    kept, fl, removed, _ = filter_by_fluents(times, source, start=0.0)
    assert kept.tolist() == [1.0, 2.0] and removed.tolist() == [3.0]
    assert fl[2] - fl[1] == {NEAR_ATOM}
    unregister("near")
    try:
        assert filter_by_fluents(times, source, start=0.0)[0].tolist() == [1.0]
    finally:
        register(NEAR)


def test_per_arm_tracks_leave_a_kind_that_names_both_arms(near):
    atoms = frozenset({NEAR_ATOM, ("closed_gripper", "PSM1"), ("on", "red", "grey0")})
    assert arm_atoms(atoms, "PSM1") == {("closed_gripper", "PSM1")}
    src = ArmFluents(lambda t: atoms, "PSM1")
    assert src(1.0) == {("closed_gripper", "PSM1")}
    assert src.features_atoms(1.0) == {("closed_gripper", "PSM1"), ("on", "red", "grey0")}


def test_validation_counts_it_per_kind(near):
    truth = frozenset({NEAR_ATOM, ("closed_gripper", "PSM1")})
    poses = objects()
    frames = [compare(poses, poses, fluents_truth=truth, fluents_perceived=truth - {NEAR_ATOM}),
              compare(poses, poses, fluents_truth=truth, fluents_perceived=truth)]
    main, details = summarize(frames)
    assert details["fluent_agreement_by_kind"] == {"closed_gripper": 1.0, "near": 0.5}
    assert main["fluent_agreement"] == pytest.approx(0.75)
    assert visible_atoms(truth, {"ring:red": 0.0}, 0.5) == truth  # it is about no object


def test_authors_file_to_result_json_to_the_viewer(near, tmp_path):
    folder = tmp_path / "ex"
    folder.mkdir()
    np.save(folder / "coeffs.npy", np.random.default_rng(0).normal(0.0, 0.1, (4, 96)))
    (folder / "fluents.txt").write_text(
        "TIMESTEP 1\nnear(psm1, psm2)\nmove(psm1,ring,red)\nTIMESTEP 2\nat(psm1,ring,red)\ngrasp(psm1,ring,red)\n"
        "TIMESTEP 3\nin_hand(psm1,ring,red)\nnear(psm1,psm2)\nmove(psm1,peg,red)\n"
        "TIMESTEP 4\nat(psm1,peg,red)\nrelease(psm1,none,none)\n")
    segs = read_authors_segments(folder)
    assert segs.atoms[0] == {NEAR_ATOM} and NEAR_ATOM in segs.atoms[2]
    ident = identify_authors([segs], IdentifyParams(mode="prototype"))
    f2 = ident.traces[0].features.f2
    assert f2.shape == (4, 14) and f2[:, -2].tolist() == [True, False, True, False]
    res = result_json(ident, "authors")
    assert res["segments"][2]["fluents"] == ["in_hand(psm1,ring,red)", "near(psm1,psm2)"]
    notes: dict = {}
    found = parse_result(res, "result.json", str(folder), notes=notes)
    page = build_timeline(["PSM1", "PSM2"], found, None, notes)
    shown = [s.get("note", "") for b in page["bands"] if b["arm"] == "PSM1" for s in b["segments"]]
    assert ["near(psm1,psm2)" in n for n in shown] == [True, False, True, False]


# ------------------------------------------------------------------------------ registering errors

def test_registering_checks_names_layouts_and_text_forms(near):
    with pytest.raises(ParameterError, match="registered already"):
        register(NEAR)
    clash_atom = FluentKind("touching", (AtomForm(("at", "{arm}", "{ring}", "{peg}")),), near_rule, in_f2=False)
    with pytest.raises(ParameterError, match="at_ring"):
        register(clash_atom)
    clash_text = FluentKind("beside", (AtomForm(("beside", "{arm}", "{arm2}"), text="at({arm},{arm2})"),), near_rule)
    with pytest.raises(ParameterError, match="at_center"):
        register(clash_text)
    assert kinds()[-1] is NEAR and "touching" not in FLUENT_KINDS
    with pytest.raises(ParameterError, match="not registered"):
        unregister("touching")


def test_registered_restores_the_registry_on_error():
    before = kinds()
    with pytest.raises(RuntimeError), registered(NEAR):
        assert "near" in FLUENT_KINDS
        raise RuntimeError("inside")
    assert kinds() == before
    with pytest.raises(ParameterError), registered(NEAR, NEAR):
        pass
    assert kinds() == before


@pytest.mark.parametrize("make, match", [
    (lambda: FluentKind("still", (AtomForm(("still", "{ring}")),), near_rule, per_arm=True), "per-arm"),
    (lambda: FluentKind("still", (AtomForm(("still", "{tool}")),), near_rule), "placeholder"),
    (lambda: FluentKind("still", (AtomForm(("still", "{arm}"), text="still(arm)"),), near_rule), "each placeholder"),
    (lambda: FluentKind("Still", (AtomForm(("still", "{arm}")),), near_rule), "lower-case"),
    (lambda: FluentKind("still", (AtomForm(("still", "{arm}")), AtomForm(("stopped", "{arm}"))), near_rule),
     "same placeholders"),
    (lambda: FluentKind("still", (AtomForm(("still", "{arm}", "{arm}")),), near_rule), "twice")])
def test_bad_kinds_raise(make, match):
    with pytest.raises(ParameterError, match=match):
        make()


def test_a_rule_giving_no_form_raises(near):
    bad = FluentKind("odd", (AtomForm(("odd", "{arm}")),), lambda s: [{"ring": "red"}], in_f2=False)
    with registered(bad), pytest.raises(ParameterError, match="no form"):
        compute_fluents(objects(), arms(0.1))
