"""`ringseg clip`: video clips of identified actions rendered by the twin, decoded back with OpenCV."""

from __future__ import annotations

import json
import math
import time

import cv2
import numpy as np
import pytest
from conftest import need_chromium

from ringseg.cli import main
from ringseg.core.errors import ParameterError
from twin import clip
from twin.clip_views import SIZE_PX
from viewer import browser
from viewer.timeline import ACTION_COLORS


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A twin recording (``ringseg simulate``) and a result.json of five of its true segments."""
    d = tmp_path_factory.mktemp("clip")
    assert main(["simulate", "--out", str(d / "run.bag"), "--seed", "1"]) == 0
    labels = json.loads((d / "run.labels.json").read_text())["segments"]
    short = [s for s in labels if s["end"] - s["start"] < 1.2][:5]
    segs = [{"recording": "run.bag", "start": s["start"], "end": s["end"], "arms": [s["arm"]], "action": s["action"],
             "distance": 0.1, "fluents": []} for s in short]
    (d / "result.json").write_text(json.dumps({"segments": segs}))
    return d, sorted(segs, key=lambda s: (s["start"], s["arms"][0]))


def _frames(path) -> list[np.ndarray]:
    cap = cv2.VideoCapture(str(path))
    out = []
    while True:
        ok, img = cap.read()
        if not ok:
            return out
        out.append(img)


def _run(d, *args) -> int:
    return main(["clip", str(d / "run.bag"), "--result", str(d / "result.json"), *args])


def _bgr(hex_colour: str) -> np.ndarray:
    h = hex_colour.lstrip("#")
    return np.array([int(h[4:6], 16), int(h[2:4], 16), int(h[0:2], 16)])


def test_a_segment_clip_has_its_frames_motion_and_label(made):
    d, segs = made
    assert _run(d, "--segment", "2", "--out", str(d / "seg.mp4")) == 0
    frames = _frames(d / "seg.mp4")
    s = segs[2]
    assert len(frames) == math.floor((s["end"] - s["start"]) * 30 + 1e-9)
    assert frames[0].shape == (SIZE_PX[1], SIZE_PX[0], 3)
    stack = np.stack(frames).astype(int)
    assert np.abs(np.diff(stack, axis=0)).sum(axis=-1).max() > 100  # the arms move: frames differ
    banner = stack[:, :clip.BANNER_PX]
    white = (banner.min(axis=-1) > 200).sum(axis=(1, 2))
    assert white.min() >= 60  # the time, arm and action written in every frame
    near = np.abs(banner - _bgr(ACTION_COLORS[s["action"]])).max(axis=-1) < 40
    assert near.sum(axis=(1, 2)).min() >= 200  # on the action's colour
    body = stack[:, clip.BANNER_PX:]
    assert (body.std(axis=(1, 2)) > 10).all()  # the scene is drawn under the banner


def test_a_span_from_the_camera_view(made):
    d, _ = made
    assert _run(d, "--from", "2.0", "--to", "2.5", "--view", "camera", "--out", str(d / "cam.webm")) == 0
    frames = _frames(d / "cam.webm")
    assert len(frames) == 15 and frames[0].shape == (480, 640, 3)


@pytest.mark.parametrize("args, match", [
    (["--segment", "99"], "--segment: expected 0..4"),
    (["--action", "dance"], "no identified segment of action 'dance'"),
    (["--from", "60", "--to", "70"], "--from/--to: expected 0.000 <= from < to"),
    (["--from", "3", "--to", "2"], "--from/--to: expected"),
    (["--from", "3"], "--from: expected --to"),
    (["--segment", "0", "--view", "sky"], "--view: expected one of camera, overview, psm1, psm2"),
])
def test_bad_requests_are_one_line_errors_and_write_nothing(made, capsys, args, match):
    d, _ = made
    before = set(d.iterdir())
    assert _run(d, *args, "--out", str(d / "bad.mp4")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and match in err[0], err
    assert set(d.iterdir()) == before


def test_bad_outputs_are_refused(made, capsys):
    d, _ = made
    assert _run(d, "--segment", "0", "--out", str(d / "x.avi")) == 2
    assert "expected a video file name ending in .mp4 or .webm" in capsys.readouterr().err
    (d / "full").mkdir(exist_ok=True)
    (d / "full" / "keep.txt").write_text("mine")
    assert _run(d, "--gallery", str(d / "full")) == 2
    assert "exists and is not empty; choose a new folder or pass --overwrite" in capsys.readouterr().err
    assert [p.name for p in (d / "full").iterdir()] == ["keep.txt"]
    (d / "mine.mp4").write_text("mine")
    assert _run(d, "--segment", "0", "--out", str(d / "mine.mp4")) == 2
    assert "mine.mp4 exists; choose another name or pass --overwrite" in capsys.readouterr().err
    assert (d / "mine.mp4").read_text() == "mine"
    assert _run(d, "--segment", "0", "--out", str(d / "run.bag")) == 2  # an input is refused by its suffix first
    assert "expected a video file name" in capsys.readouterr().err
    assert _run(d, "--gallery", str(d / "run.labels.json")) == 2  # and as a gallery, for being an input
    assert "refusing to overwrite it" in capsys.readouterr().err
    assert _run(d, "--segment", "0", "--out", str(d / "mine.mp4"), "--overwrite") == 0
    assert (d / "mine.mp4").read_bytes()[4:8] == b"ftyp"  # an MPEG-4 file in place of the user's


def test_an_interrupted_clip_leaves_nothing(tmp_path):
    def frames():
        for k in range(5):
            if k == 3:
                raise KeyboardInterrupt
            yield np.full((48, 64, 3), 40 * k, np.uint8)

    with pytest.raises(KeyboardInterrupt):
        clip.write_video(tmp_path / "c.mp4", frames())
    assert list(tmp_path.iterdir()) == []
    assert clip.write_video(tmp_path / "c.mp4", (np.full((48, 64, 3), 9 * k, np.uint8) for k in range(4))) == 4
    assert len(_frames(tmp_path / "c.mp4")) == 4 and [p.name for p in tmp_path.iterdir()] == ["c.mp4"]


def test_frame_times_count_the_span():
    assert len(clip.frame_times(1.0, 2.0)) == 30 and clip.frame_times(1.0, 2.0)[1] == pytest.approx(1 + 1 / 30)
    with pytest.raises(ParameterError, match="shorter than one frame"):
        clip.frame_times(1.0, 1.01)


def test_layered_fixed_views_equal_whole_renders(made):
    """The overview (cached board layer + arm windows) is the whole render of the same state."""
    from ringseg.io import read_recording
    from ringseg.io.scene import scene_for_recording
    from twin import camera
    from twin import robot as rb
    from twin.clip_views import view_camera
    from twin.replay import replay

    d, _ = made
    trace = read_recording(d / "run.bag")
    scene = scene_for_recording(d / "run.bag")
    rep = replay(trace, scene, progress=False)
    with clip.ClipRenderer(trace, scene, rep, "overview") as r:
        for t in (7.0, 7.3, 12.0):  # a grasp: the red ring held and moving
            layered = r.render(t)
            r.culler.hidden.clear()
            r.visibility.show([x.body for x in r.world.robots.values()], True)
            piv = {a: rb.link_pose(x, x.jaw_pivot)[:3, 3] for a, x in r.world.robots.items()}
            K, T = view_camera("overview", scene, piv)
            whole = camera.render_buffers(r.world.client, K, T, segmentation=False)[0][:, :, :3]
            assert (np.abs(layered.astype(int) - whole).max(axis=-1) > 0).mean() < 0.002


@pytest.mark.slow
@pytest.mark.browser
def test_the_gallery_plays_offline_in_chromium(made):
    need_chromium()
    d, segs = made
    segs = [segs[0], segs[3]]  # two arms, two actions: a third of the fixture's frames to render
    (d / "gallery.json").write_text(json.dumps({"segments": segs}))
    assert main(["clip", str(d / "run.bag"), "--result", str(d / "gallery.json"), "--gallery", str(d / "gallery"),
                 "--view", "psm1"]) == 0
    videos = sorted(p.name for p in (d / "gallery").glob("*.webm"))
    assert len(videos) == len(segs) and (d / "gallery" / "index.html").exists()
    assert not [p for p in d.iterdir() if p.name.startswith(".gallery")]
    html = (d / "gallery" / "index.html").read_text()
    assert all(f'src="{v}"' in html for v in videos) and "http" not in html
    with browser.chromium(900, 700) as drv:
        drv.get((d / "gallery" / "index.html").as_uri())
        state = []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:  # until every video has its metadata
            state = drv.execute_script(
                "return [...document.querySelectorAll('video')].map(v => [v.getAttribute('src'), v.readyState, "
                "v.duration, v.error && v.error.code, v.closest('section').dataset.action])")
            if state and all(s[1] >= 1 for s in state):
                break
            time.sleep(0.05)
        requests = browser.requests_made(drv, (d / "gallery" / "index.html").as_uri())
    assert [u for u in requests if not u.startswith(("file:", "data:"))] == []  # data: the player's own icons
    by_src = {s[0]: s for s in state}
    for k, s in enumerate(segs):
        name = [v for v in videos if v.startswith(f"{k:03d}_")][0]
        src, ready, duration, error, action = by_src[name]
        assert error is None and ready >= 1 and action == s["action"]
        frames = math.floor((s["end"] - s["start"]) * 30 + 1e-9)
        assert duration == pytest.approx(frames / 30, abs=0.05)


def test_a_gallery_of_segments_too_short_for_a_frame_is_refused(made, tmp_path, capsys):
    d, _ = made
    (tmp_path / "short.json").write_text(json.dumps({"segments": [
        {"recording": "run.bag", "start": 3.0, "end": 3.01, "arms": ["PSM1"], "action": "grasp"}]}))
    assert main(["clip", str(d / "run.bag"), "--result", str(tmp_path / "short.json"),
                 "--gallery", str(tmp_path / "g")]) == 2
    assert "every identified segment is shorter than one frame" in capsys.readouterr().err
    assert not (tmp_path / "g").exists()
