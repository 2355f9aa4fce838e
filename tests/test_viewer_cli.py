"""`ringseg view` end to end: a twin recording (cropped to 20 s), `ringseg identify`'s result, the twin's
replay, the page in headless Chromium; and the command's bad inputs."""

from __future__ import annotations

import dataclasses
import json
import re
import shutil

import numpy as np
import pytest
from conftest import need_chromium

from ringseg.cli import main
from viewer import browser

T_SEEK = 12.5
CROP_S = 20.0


def _crop(trace, t_end: float):
    from ringseg.core.model import Trace

    keep = trace.time <= t_end
    arms = {}
    for name, a in trace.arms.items():
        changes = {f.name: getattr(a, f.name)[keep] for f in dataclasses.fields(a)
                   if isinstance(getattr(a, f.name), np.ndarray)}
        arms[name] = dataclasses.replace(a, **changes)
    segs = tuple(dataclasses.replace(s, end=min(s.end, float(trace.time[keep][-1])))
                 for s in trace.segments if s.start < trace.time[keep][-1] - 0.05)
    return Trace(time=trace.time[keep], arms=arms, segments=segs)


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    from ringseg.io import read_recording
    from ringseg.io.writers import write_recording

    d = tmp_path_factory.mktemp("view")
    assert main(["simulate", "--out", str(d / "full.bag"), "--seed", "1"]) == 0
    trace = read_recording(d / "full.bag")
    write_recording(_crop(trace, CROP_S), d / "run.bag")
    shutil.copyfile(d / "full.scene.json", d / "run.scene.json")
    assert main(["identify", str(d / "run.bag"), "--out", str(d / "result.json")]) == 0
    assert main(["view", str(d / "run.bag"), "--result", str(d / "result.json"), "--out", str(d / "replay.html"),
                 "--perception", "3"]) == 0
    return d


def _labels_from_result(result: dict, t: float, arms=("PSM1", "PSM2")) -> dict:
    """What result.json says each arm does at t (latest-starting segment; no acting arm = every arm)."""
    out = {}
    for arm in arms:
        hits = [s for s in result["segments"] if s["start"] <= t <= s["end"] and (arm in s["arms"] or not s["arms"])]
        out[arm] = max(hits, key=lambda s: s["start"])["action"] if hits else "none"
    return out


@pytest.mark.browser
def test_page_from_a_replayed_recording_in_chromium(made):
    import cv2

    from ringseg.io import read_recording
    from ringseg.io.scene import load_scene
    from twin.kinematics import fk
    from viewer.animation import resample
    from viewer.scene import RGB
    from viewer.timeline import ring_status_text

    need_chromium()
    page = made / "replay.html"
    assert page.stat().st_size < 5e6
    result = json.loads((made / "result.json").read_text())
    with browser.chromium(900, 1000) as d:
        browser.requests_made(d), browser.console_errors(d)
        d.get(page.as_uri() + f"#t={T_SEEK}")
        s = browser.wait_ready(d)
        d.execute_script("window.ringseg.camera('camera'); window.ringseg.viewer.render()")
        png = np.frombuffer(d.get_screenshot_as_png(), np.uint8)
        img = cv2.cvtColor(cv2.imdecode(png, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
        scene = load_scene(made / "run.scene.json")
        windows = {}
        for color, pos in s["rings"].items():
            if pos is not None:
                c = d.execute_script("return window.ringseg.project(arguments[0])", pos)
                e = d.execute_script("return window.ringseg.project(arguments[0])",
                                     [pos[0] + scene.ring_radius, pos[1], pos[2]])
                windows[color] = (c, float(np.hypot(e[0] - c[0], e[1] - c[1])))
        titles = [e.get_attribute("title") for e in d.find_elements("css selector", ".band.identified .seg")]
        d.find_element("id", "perception").click()  # the overlay: the latest snapshot at or before T_SEEK
        with_overlay = json.loads(d.find_element("id", "ringseg-state").get_attribute("textContent"))
        overlay_text = d.find_element("id", "perception-info").text
        ring_lines = d.find_element("id", "ring-status").text.splitlines()
        errors, requests = browser.console_errors(d), browser.requests_made(d, page.as_uri())

    assert errors == []
    assert [u for u in requests if not (u == page.as_uri() or u.startswith(("data:", "blob:")))] == []
    assert s["ready"] is True and s["t"] == T_SEEK
    assert s["labels"] == _labels_from_result(result, T_SEEK)
    # the rings as the twin replayed them, every one visible, each showing its colour on screen
    assert set(windows) == {"red", "green", "blue", "yellow"}
    for color, ((x, y), r) in windows.items():
        h = int(1.5 * r) + 3
        ref = np.asarray(RGB[color], float)
        win = img[max(0, int(y) - h):int(y) + h, max(0, int(x) - h):int(x) + h].astype(float)
        norm = np.linalg.norm(win, axis=-1) + 1e-9
        mask = ((win @ ref) / (norm * np.linalg.norm(ref)) > 0.97) & (norm > 0.75 * 255 * np.linalg.norm(ref))
        assert mask.sum() >= 20, f"{color} ring: {mask.sum()} pixels of its colour within {h} px of {x:.0f},{y:.0f}"
    # tooltips carry the result's distance of each identified segment
    n_ident = sum(len(s_["arms"]) or 2 for s_ in result["segments"])
    assert len(titles) == n_ident and all("distance " in x for x in titles)
    # the twin's ring states at that time agree with what the page draws
    assert set(s["ring_status"]) == {"red", "green", "blue", "yellow"}
    for color, st in s["ring_status"].items():
        kind, _, what = st.partition(":")
        pos = np.asarray(s["rings"][color])
        if kind == "held":
            assert np.linalg.norm(pos - np.asarray(s["jaw_pivot"][what])) < 0.03, (color, st)
        elif kind == "peg":
            assert np.linalg.norm(pos[:2] - scene.peg_tip(what)[:2]) < scene.ring_radius, (color, st)
        else:
            assert kind in ("base", "falling"), st
    assert any(st.startswith(("held:", "peg:")) for st in s["ring_status"].values())
    assert ring_lines == [ring_status_text(c, st) for c, st in s["ring_status"].items()]  # "red ring on red peg"
    # perception overlay at identified changepoints, detected beside true, errors in mm
    starts = sorted({s_["start"] for s_ in result["segments"] if 0 < s_["start"] < CROP_S})
    chosen = [starts[int(i)] for i in np.linspace(0, len(starts) - 1, 3).round().astype(int)]
    before = [c for c in chosen if c <= T_SEEK]
    assert s["perception"] is None and with_overlay["perception"] == pytest.approx(max(before))
    assert "rings (error, mm): red" in overlay_text
    errs = [float(v) for v in re.findall(r"(\d+\.\d) ?(?:,|$)", overlay_text.replace("\n", ","))]
    assert errs and max(errs) < 5.0, overlay_text
    # the jaw pivots the page shows, vs the twin's forward kinematics of the recorded joints at that time
    trace = read_recording(made / "run.bag")
    for arm, T in scene.board_from_rcm.items():
        q = resample(trace.time, trace.arms[arm].joints, np.array([T_SEEK]))[0]
        assert np.linalg.norm(np.subtract(s["jaw_pivot"][arm], (T @ fk(q))[:3, 3])) < 1e-3


def test_bad_inputs_exit_2_with_one_line_and_write_nothing(made, capsys, tmp_path):
    rec = str(made / "run.bag")
    out = tmp_path / "x.html"
    cases = [
        (["view", rec, "--out", str(out), "--fps", "60"], "--fps"),
        (["view", rec, "--out", str(tmp_path / "x.txt")], "--out"),
        (["view", str(tmp_path / "nope.bag"), "--out", str(out)], "no such recording"),
        (["view", rec, "--result", str(tmp_path / "none.json"), "--out", str(out)], "no such result file"),
        (["view", rec, "--scene", str(tmp_path / "none.scene.json"), "--out", str(out)], "no such scene file"),
        (["view", rec, "--out", str(out), "--perception", "-1"], "--perception"),
        (["view", rec, "--out", str(out), "--fps", "0"], "--fps"),
    ]
    for argv, needle in cases:
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error: ") and needle in err[0], err
        assert not out.exists()
    scene_html = tmp_path / "scene.html"  # an input named like an output is never overwritten
    shutil.copyfile(made / "run.scene.json", scene_html)
    assert main(["view", rec, "--scene", str(scene_html), "--out", str(scene_html)]) == 2
    assert "refusing to overwrite" in capsys.readouterr().err
    assert scene_html.read_bytes() == (made / "run.scene.json").read_bytes()
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"segments": [{"recording": "run.bag", "start": 0, "end": "x", "arms": []}]}))
    assert main(["view", rec, "--result", str(bad), "--out", str(out)]) == 2
    assert "segments[0].end" in capsys.readouterr().err
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"segments": [{"recording": "else.bag", "start": 0, "end": 1, "arms": [],
                                              "action": "grasp"}]}))
    assert main(["view", rec, "--result", str(other), "--out", str(out)]) == 2
    assert "else.bag" in capsys.readouterr().err
    assert not out.exists() and list(tmp_path.glob(".x.html*")) == []


def test_real_dvrk_recording_with_one_arm_and_no_labels(tmp_path, capsys):
    from conftest import shared_path

    bag = shared_path("dvrk", "pitch_exp_traj_01_test_cropped.bag")
    out = tmp_path / "dvrk.html"
    assert main(["view", str(bag), "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    html = out.read_text(encoding="utf-8")
    model = json.loads(re.search(r'<script type="application/json" id="ringseg-model">(.*?)</script>', html, re.S).group(1))
    assert [a["name"] for a in model["arms"]] == ["PSM1", "PSM2"]  # PSM1 parked at q = 0 as in the twin
    assert model["timeline"]["bands"] == [] and model["timeline"]["legend"] == []  # no labels, no result
    # the default scene does not describe this bag's table: the page shows the scene check's warning
    assert len(model["warnings"]) == 1 and "PSM2's jaw tip goes" in model["warnings"][0]
    assert "below the board plane" in model["warnings"][0] and model["warnings"][0] in printed
    assert model["animation"]["fps"] == 30.0
    assert model["animation"]["t1"] - model["animation"]["t0"] == pytest.approx(34, abs=1.5)


def test_live_flag_serves_then_ends_the_server(made, capsys):
    import os
    import time

    assert main(["view", str(made / "run.bag"), "--out", str(made / "live.html"), "--live", "--live-seconds", "1"]) == 0
    out = capsys.readouterr().out
    m = re.search(r"live: http://127\.0\.0\.1:\d+/static/ .*meshcat-server pid (\d+)", out)
    assert m and "live: server stopped" in out, out
    pid = int(m.group(1))
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        pytest.fail(f"meshcat-server {pid} still runs after --live ended")
    assert (made / "live.html").exists()
