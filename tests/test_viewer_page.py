"""Viewer page machinery without a browser: timeline rules, resampling, escaping, serialisation."""

from __future__ import annotations

import base64
import json
import re

import msgpack
import numpy as np
import pytest

from ringseg.core.errors import ParameterError
from ringseg.core.model import Segment
from viewer.animation import MAX_FPS, Motion, build_tracks, frame_rate, frame_times, resample
from viewer.page import PageInput, build_model, pack_command, render, script_json
from viewer.scene import SceneGeometry, board_commands, torus
from viewer.timeline import build_gallery, build_timeline, identified_status, label_at, true_status

SCENE = SceneGeometry(board_size=(0.3, 0.2, 0.01), pegs={"red": np.array([0.0, 0.05, 0.03])}, peg_radius=0.003,
                      ring_radius=0.01, ring_tube=0.002, rings=("red",), board_from_rcm={})


def test_statuses_follow_overlap_rules():
    truth = [Segment(0, 4, "PSM1", "move_ring"), Segment(4, 6, "PSM1", "grasp"), Segment(6, 9, "PSM1", "extract")]
    ident = [Segment(0, 4.5, "PSM1", "move_ring"), Segment(4.5, 9, "PSM1", "release"), Segment(0, 9, "PSM2", "grasp")]
    assert [identified_status(s, truth) for s in ident] == ["ok", "misclassified", "unmatched"]
    # 4.5..9 overlaps grasp by 1.5 s and extract by 3 s: the longest overlap (extract) decides
    assert [true_status(s, ident) for s in truth] == ["ok", "missed", "missed"]
    assert identified_status(ident[1], None) == "ok"
    assert label_at(ident, "PSM1", 4.5) == "release"  # the latest-starting segment wins at a boundary
    assert label_at(ident, "PSM1", 9.5) == "none"
    tl = build_timeline(["PSM1", "PSM2"], ident, truth)
    assert [(b["arm"], b["kind"]) for b in tl["bands"]] == [
        ("PSM1", "identified"), ("PSM1", "true"), ("PSM2", "identified"), ("PSM2", "true")]
    gallery = {g["action"]: g["instances"] for g in build_gallery(ident, truth)}
    assert [(i["kind"], i["start"]) for i in gallery["grasp"]] == [("identified", 0), ("true", 4)]
    assert list(gallery)[:2] == ["move_ring", "grasp"]


def test_frame_times_cover_the_whole_recording_at_most_30_fps():
    t = frame_times(1.0, 11.05, 30.0)
    assert t[0] == 1.0 and t[-1] == pytest.approx(11.05)
    assert np.max(np.diff(t)) <= 1 / 30 + 1e-12
    assert len(t) == 303
    with pytest.raises(ParameterError, match="fps"):
        frame_rate(0, 1, 60, 100)


def test_resample_interpolates_and_keeps_hidden_objects_hidden():
    time = np.array([0.0, 1.0, 2.0, 3.0])
    v = np.array([[0.0], [1.0], [np.nan], [3.0]])
    out = resample(time, v, np.array([0.0, 0.5, 1.0, 1.5, 3.0]))
    assert out[:3, 0].tolist() == [0.0, 0.5, 1.0]
    assert np.isnan(out[3, 0]) and out[4, 0] == 3.0


def test_tracks_are_flat_float32_of_the_right_size():
    time = np.linspace(0, 10, 1001)
    rings = {"red": np.column_stack([time, np.zeros((1001, 5)), np.ones(1001)])}
    motion = Motion(time=time, joints={"PSM1": np.zeros((1001, 7))}, joint_names={}, rings=rings)
    index, buf = build_tracks(motion, MAX_FPS)
    assert index["n_frames"] == 301
    assert len(buf) == 301 * (7 + 7) * 4
    arr = np.frombuffer(buf, "<f4")
    red = arr[index["tracks"]["ring/red"]["offset"]:].reshape(301, 7)
    assert red[150, 0] == pytest.approx(5.0, abs=1e-5)


def test_text_from_recordings_is_escaped():
    evil = "</script><script>alert(1)</script>&<b>"
    assert "<" not in script_json({"x": evil}) and "&" not in script_json({"x": evil})
    time = np.array([0.0, 1.0])
    page = render(PageInput(title=evil, subtitle=evil, motion=Motion(time=time), scene=SCENE,
                            truth=(Segment(0, 1, "PSM1", "grasp"),)))
    assert evil not in page
    assert "&lt;/script&gt;&lt;script&gt;alert(1)" in page
    # the only script elements are the page's own five
    assert len(re.findall(r"<script\b", page)) == 5


def test_commands_decode_as_meshcat_commands():
    cmds = board_commands(SCENE)
    decoded = [msgpack.unpackb(pack_command(c), raw=False) for c in cmds]
    assert [d["type"] for d in decoded] == ["set_object", "set_transform", "set_object", "set_transform", "set_object"]
    assert decoded[-1]["path"] == "/meshcat/rings/red"
    geom = decoded[-1]["object"]["geometries"][0]
    assert geom["type"] == "BufferGeometry"
    pos = geom["data"]["attributes"]["position"]["array"]
    assert isinstance(pos, msgpack.ExtType)  # typed array, as meshcat's own encoder sends it
    verts = np.frombuffer(pos.data, "<f4").reshape(-1, 3)
    r = np.hypot(verts[:, 0], verts[:, 1])
    assert r.min() == pytest.approx(0.008, abs=1e-6) and r.max() == pytest.approx(0.012, abs=1e-6)
    assert len(torus(0.01, 0.002).vertices) == 48 * 16


def test_model_marks_arms_from_segments_and_motion():
    time = np.array([0.0, 1.0])
    piv = np.tile(np.eye(4), (2, 1, 1))
    model, cmds, buf = build_model(PageInput(title="x", motion=Motion(time=time, jaw_pivot={"PSM2": piv}),
                                             scene=SCENE, identified=(Segment(0, 1, "PSM1", "grasp"),)))
    assert model["timeline"]["arms"] == ["PSM1", "PSM2"]
    assert [a["name"] for a in model["arms"]] == ["PSM2"]
    json.dumps(model, allow_nan=False)
    assert base64.b64decode(base64.b64encode(buf)) == buf


def two_arm_input():
    """A small 3 s two-arm PageInput in the default scene, arms from urdf/psm.urdf (shared by viewer tests)."""
    from types import SimpleNamespace

    from viewer.from_twin import build_input
    from ringseg.core.model import ArmTrace, Trace
    from ringseg.io.scene import default_scene
    from twin.kinematics import fk

    scene = default_scene()
    t = np.arange(0.0, 3.0, 0.01)
    arms, pivots = {}, {}
    for k, (arm, T) in enumerate(scene.board_from_rcm.items()):
        q = np.column_stack([0.2 * np.sin(t + k), 0.1 * np.cos(t), 0.1 + 0.01 * t, 0.3 * t, 0.1 * np.sin(t), 0.0 * t])
        arms[arm] = ArmTrace(name=arm, joints=q, jaw=0.4 + 0.1 * np.sin(t))
        pivots[arm] = T @ fk(q)
    rings = {c: np.tile(np.r_[scene.initial_ring_center(c), 0, 0, 0, 1.0], (len(t), 1)) for c in scene.layout}
    rep = SimpleNamespace(time=t, rings=rings, jaw_pivot=pivots)
    trace = Trace(time=t, arms=arms, segments=(Segment(0, 1.5, "PSM1", "grasp"),))
    return build_input("small.bag", trace, scene, rep, (Segment(0, 2, "PSM1", "grasp"),), 30.0)


def test_result_segments_of_the_recording_asked_for(tmp_path):
    from ringseg.core.errors import InputFileError
    from viewer.result import parse_result

    def seg(rec, start, arms, action="grasp"):
        return {"recording": rec, "start": start, "end": start + 1, "arms": arms, "action": action,
                "distance": 0.5, "fluents": ["closed_gripper(psm1)"]}

    obj = {"segments": [seg("a/run.bag", 0, ["PSM1"]), seg("b/run.bag", 1, ["PSM2"]), seg("c/other.bag", 2, []),
                        seg("d/solo.bag", 3, ["PSM1", "PSM2"], "move_ring")]}
    notes = {}
    got = parse_result(obj, "r.json", "a/run.bag", notes=notes)
    assert [(s.start, s.arm) for s in got] == [(0.0, "PSM1")]
    assert notes[("PSM1", 0.0, 1.0)] == "distance 0.5; fluents: closed_gripper(psm1)"
    cut = dict(seg("a/run.bag", 4, ["PSM1"]), cut={"features": ["PSM1_z", "PSM1_jaw"],
                                                 "fluents_gained": ["closed_gripper(psm1)"], "fluents_lost": []})
    parse_result({"segments": [cut]}, "r.json", "a/run.bag", notes=notes)
    assert notes[("PSM1", 4.0, 5.0)] == ("distance 0.5; fluents: closed_gripper(psm1); "
                                         "cut by PSM1_z, PSM1_jaw (+closed_gripper(psm1))")
    assert [(s.start, s.arm) for s in parse_result(obj, "r.json", "elsewhere/other.bag")] == [(2.0, "PSM1"), (2.0, "PSM2")]
    assert [s.arm for s in parse_result(obj, "r.json", "/x/solo.bag")] == ["PSM1", "PSM2"]
    with pytest.raises(InputFileError, match="several recordings are called 'run.bag'"):
        parse_result(obj, "r.json", "z/run.bag")
    with pytest.raises(InputFileError, match=r"segments\[0\]\.arms"):
        parse_result({"segments": [seg("a", 0, "PSM1")]}, "r.json", "a")


def _unsupervised_rows(rec: str = "run.bag") -> list[dict]:
    """An unsupervised result's segments: groups 0..2, named for evaluation except group 2."""
    names = {0: "move_ring", 1: "grasp", 2: "group2"}
    return [{"recording": rec, "start": float(k), "end": k + 1.0, "arms": ["PSM1"], "action": names[k % 3],
             "group": k % 3, "distance": 0.1} for k in range(6)]


def test_label_free_groups_get_colours_of_their_own_and_nothing_is_judged():
    from ringseg.core.colours import ACTION_COLORS, GROUP_COLORS
    from ringseg.core.errors import InputFileError
    from viewer.result import parse_result

    notes = {}
    ident = parse_result({"segments": _unsupervised_rows()}, "r.json", "run.bag", notes=notes)
    assert [s.action for s in ident] == ["group 0", "group 1", "group 2"] * 2
    assert notes[("PSM1", 0.0, 1.0)] == "named move_ring for evaluation; distance 0.1"
    assert notes[("PSM1", 2.0, 3.0)] == "distance 0.1"  # a group left unnamed
    truth = [Segment(0, 3, "PSM1", "move_ring"), Segment(3, 6, "PSM1", "release")]
    tl = build_timeline(["PSM1"], ident, truth)
    assert tl["judged"] is False and tl["groups"] == ["group 0", "group 1", "group 2"]
    assert {seg["status"] for b in tl["bands"] for seg in b["segments"]} == {"ok"}
    assert set(tl["counts"]) == {"identified:ok", "true:ok"}
    assert [g["title"] for g in tl["legend"]] == ["label-free groups", "true actions"]
    assert tl["legend"][1]["keys"] == ["move_ring", "release"]
    colours = [tl["colors"][g] for g in tl["groups"]]
    assert colours == list(GROUP_COLORS[:3]) and not set(colours) & set(ACTION_COLORS.values())
    assert [g["action"] for g in build_gallery(ident, truth)] == ["group 0", "group 1", "group 2", "move_ring", "release"]
    assert {i["status"] for g in build_gallery(ident, truth) for i in g["instances"]} == {"ok"}
    # a prototype result on an unlabelled recording: actions, nothing judged either
    named = build_timeline(["PSM1"], truth, None)
    assert named["judged"] is False and named["legend"] == [{"title": "actions", "keys": list(ACTION_COLORS)}]
    assert build_timeline(["PSM1"], truth, truth)["judged"] is True
    bad = dict(_unsupervised_rows()[0], group=-1)
    with pytest.raises(InputFileError, match=r"segments\[0\]\.group"):
        parse_result({"segments": [bad]}, "r.json", "run.bag")


def test_ring_status_reads_as_a_phrase():
    from viewer.timeline import ring_status_text

    assert ring_status_text("red", "peg:grey2") == "red ring on grey peg 2"
    assert ring_status_text("blue", "peg:blue") == "blue ring on blue peg"
    assert ring_status_text("green", "held:PSM1") == "green ring held by PSM1"
    assert ring_status_text("yellow", "falling") == "yellow ring falling"
    assert ring_status_text("yellow", "base") == "yellow ring on the board"
    time = np.arange(3.0)
    model, _, _ = build_model(PageInput(title="x", motion=Motion(time=time, ring_status={"red": ["base", "held:PSM2", "held:PSM2"]}),
                                        scene=SCENE, warnings=("warning: scene s.json: PSM1's jaw tip goes below",)))
    assert model["ring_status"]["red"] == [[0.0, "base", "red ring on the board"], [1.0, "held:PSM2", "red ring held by PSM2"]]
    assert model["warnings"] == ["warning: scene s.json: PSM1's jaw tip goes below"]


def test_the_board_is_drawn_in_the_twins_urdf_colour():
    import xml.etree.ElementTree as ET
    from pathlib import Path

    rgba = ET.parse(Path(__file__).parents[1] / "urdf" / "base_plate.urdf").find("material/color").get("rgba")
    board = msgpack.unpackb(pack_command(board_commands(SCENE)[0]), raw=False)
    colour = board["object"]["materials"][0]["color"]
    assert colour == int("".join(f"{round(255 * float(v)):02x}" for v in rgba.split()[:3]), 16)


def test_a_twin_page_carries_the_scene_check_and_the_tip_offset():
    from twin.kinematics import TIP_OFFSET_M

    inp = two_arm_input()  # its PSM1 swings 13 mm past the board's edge
    assert inp.tip_offset_m == TIP_OFFSET_M
    assert len(inp.warnings) == 1 and "PSM1's jaw tip leaves the workspace by 13.0 mm" in inp.warnings[0]
    model, _, _ = build_model(inp)
    assert model["trail"] == {"seconds": 3.0, "tip_offset": TIP_OFFSET_M} and model["warnings"] == list(inp.warnings)
