"""The replay page in real headless Chromium (Debian's chromium + chromedriver through Selenium).

One page is built and loaded once per module; the checks share it.
"""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import need_chromium

from viewer import browser

pytestmark = pytest.mark.browser

need_chromium(module=True)

from ringseg.core.model import ArmTrace, Segment, Trace  # noqa: E402
from viewer.page import write_page  # noqa: E402
from viewer.scene import RGB  # noqa: E402
from viewer.timeline import labels_at  # noqa: E402

T_SEEK = 12.5
EVIL = "<img src=x onerror=\"document.title='owned'\">&amp;"


def _joint_path(t: np.ndarray, phase: float) -> np.ndarray:
    """A smooth joint trajectory inside the PSM's limits: (n, 6)."""
    return np.column_stack([0.3 * np.sin(0.4 * t + phase), 0.25 * np.sin(0.3 * t + phase), 0.12 + 0.02 * np.sin(t),
                            0.8 * np.sin(0.5 * t), 0.4 * np.sin(0.7 * t + phase), 0.3 * np.sin(0.6 * t)])


def _input():
    """A 20 s two-arm trace at 100 Hz in the default scene, replayed by hand: FK for the jaw pivots, the red
    ring lifted and put down, the yellow one hidden after 10 s."""
    from ringseg.io.scene import default_scene
    from twin.kinematics import fk
    from viewer.from_twin import build_input

    scene = default_scene()
    t = np.arange(0.0, 20.0, 0.01)
    arms, pivots = {}, {}
    for k, (arm, T) in enumerate(scene.board_from_rcm.items()):
        q = _joint_path(t, 0.7 * k)
        jaw = 0.5 + 0.4 * np.sin(t)
        arms[arm] = ArmTrace(name=arm, joints=q, jaw=jaw)
        pivots[arm] = T @ fk(q)
    rings = {}
    for c in scene.layout:
        rings[c] = np.tile(np.r_[scene.initial_ring_center(c), 0, 0, 0, 1.0], (len(t), 1))
    rings["red"][:, 2] += 0.02 * (1 - np.cos(t)) / 2
    rings["yellow"][t > 10, :] = np.nan
    truth = (Segment(0, 6, "PSM1", "move_ring"), Segment(6, 20, "PSM1", "extract"))
    trace = Trace(time=t, arms=arms, segments=truth)
    ident = (Segment(0, 5, "PSM1", "move_ring"), Segment(5, 12.6, "PSM1", "grasp"),
             Segment(0, 20, "PSM2", "move_center"), Segment(15, 16, "PSM2", EVIL))
    status = {c: ["peg:grey0"] * len(t) for c in scene.layout}
    status["red"] = ["peg:grey2" if x < 1 else "held:PSM1" for x in t]
    rep = SimpleNamespace(time=t, rings=rings, jaw_pivot=pivots, ring_status=status)
    inp = build_input(f"runs/{EVIL}.bag", trace, scene, rep, ident, 30.0)
    return inp, pivots


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    inp, pivots = _input()
    path = tmp_path_factory.mktemp("viewer") / "replay.html"
    write_page(path, inp)
    with browser.chromium(900, 700) as driver:
        browser.requests_made(driver), browser.console_errors(driver)  # drop the start page's logs
        driver.get(path.as_uri() + f"#t={T_SEEK}")
        state = browser.wait_ready(driver)
        yield {"driver": driver, "state": state, "input": inp, "path": path, "pivots": pivots,
               "requests": browser.requests_made(driver, path.as_uri()), "errors": browser.console_errors(driver)}


def test_page_loads_offline_without_console_errors(page):
    assert page["errors"] == []
    foreign = [u for u in page["requests"] if not (u == page["path"].as_uri() or u.startswith(("data:", "blob:")))]
    assert foreign == []
    assert page["path"].as_uri() in page["requests"]


def test_hash_time_opens_there_with_the_labels_of_that_time(page):
    s, inp = page["state"], page["input"]
    assert s["ready"] is True and s["t"] == T_SEEK
    assert s["labels"] == dict(labels_at(inp.identified, ["PSM1", "PSM2"], T_SEEK)) == {
        "PSM1": "grasp", "PSM2": "move_center"}
    assert s["true_labels"] == {"PSM1": "extract", "PSM2": "none"}
    assert s["rings"]["yellow"] is None  # hidden after 10 s
    red = inp.motion.rings["red"][int(T_SEEK / 0.01)]
    assert np.allclose(s["rings"]["red"], red[:3], atol=1e-4)
    for arm in ("PSM1", "PSM2"):  # read back from the URDF arm's jaw_pivot node, vs numpy DH FK
        fk = page["pivots"][arm][int(T_SEEK / 0.01)]
        assert np.linalg.norm(np.subtract(s["jaw_pivot"][arm], fk[:3, 3])) < 1e-3


def _colour_mask(img: np.ndarray, rgb) -> np.ndarray:
    """Pixels whose colour direction is the ring's and whose brightness is at least a ring's lit one."""
    ref = np.asarray(rgb, dtype=float)
    f = img[..., :3].astype(float)
    norm = np.linalg.norm(f, axis=-1) + 1e-9
    cos = (f @ ref) / (norm * np.linalg.norm(ref))
    return (cos > 0.97) & (norm > 0.75 * 255 * np.linalg.norm(ref))


def _screenshot(d) -> np.ndarray:
    """The page as an (h, w, 3) RGB image."""
    import cv2

    png = np.frombuffer(d.get_screenshot_as_png(), np.uint8)
    return cv2.cvtColor(cv2.imdecode(png, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)


def test_screenshot_shows_each_visible_ring_in_its_colour(page):
    d, s = page["driver"], page["state"]
    img = _screenshot(d)
    labels = d.find_element("id", "overlay").rect  # its ring-status lines have a swatch of each ring's colour
    img[int(labels["y"]):int(labels["y"] + labels["height"]) + 1, int(labels["x"]):int(labels["x"] + labels["width"]) + 1] = 0
    for color, pos in s["rings"].items():
        mask = _colour_mask(img, RGB[color])
        if pos is None:
            assert mask.sum() == 0, f"{color} ring is hidden yet drawn"
            continue
        x, y = d.execute_script("return window.ringseg.project(arguments[0])", pos)
        win = mask[int(y) - 20:int(y) + 20, int(x) - 20:int(x) + 20]
        assert win.sum() >= 15, f"{color} ring: {win.sum()} pixels of its colour near {x:.0f},{y:.0f}"


def test_seek_moves_the_scene(page):
    d, inp = page["driver"], page["input"]
    s = d.execute_script("return window.ringseg.seek(3.0) && window.ringseg.state()")
    assert s["t"] == 3.0 and s["labels"]["PSM1"] == "move_ring"
    assert s["rings"]["yellow"] is not None
    for arm in ("PSM1", "PSM2"):
        fk = page["pivots"][arm][300]
        assert np.linalg.norm(np.subtract(s["jaw_pivot"][arm], fk[:3, 3])) < 1e-3
    json.dumps(s)


def _state(d) -> dict:
    return json.loads(d.find_element("id", "ringseg-state").get_attribute("textContent"))


def test_timeline_marks_errors_and_seeks_on_click_and_arrow_keys(page):
    from selenium.webdriver.common.keys import Keys

    d = page["driver"]
    wrong = d.find_elements("css selector", ".band.identified .seg.misclassified")
    assert [float(e.get_attribute("data-start")) for e in wrong] == [5.0]  # grasp where the truth says move_ring/extract
    missed = d.find_elements("css selector", ".band.true .seg.missed")
    assert [float(e.get_attribute("data-start")) for e in missed] == [6.0]  # extract never identified
    assert "PSM1 | identified | grasp" in wrong[0].get_attribute("title")
    wrong[0].click()
    assert _state(d)["t"] == 5.0 and _state(d)["labels"]["PSM1"] == "grasp"
    d.find_element("tag name", "body").send_keys(Keys.ARROW_RIGHT)
    assert _state(d)["t"] == pytest.approx(5.0 + 1 / 30, abs=1e-9)
    d.find_element("tag name", "body").send_keys(Keys.ARROW_LEFT, Keys.ARROW_LEFT)
    assert _state(d)["t"] == pytest.approx(5.0 - 1 / 30, abs=1e-9)
    overlay = d.find_element("id", "label-PSM1").text
    assert "move_ring" in overlay and "true: move_ring" in overlay


def test_gallery_plays_the_instances_of_a_class(page):
    d = page["driver"]
    box = d.find_element("css selector", "#gallery details[data-action='move_ring']")
    box.click()  # open it
    items = box.find_elements("css selector", "li")
    assert [i.text for i in items] == ["PSM1 identified 0.00-5.00 s", "PSM1 true 0.00-6.00 s"]
    d.execute_script("window.ringseg.seek(10)")
    box.find_element("css selector", "button.play-true").click()
    s = _state(d)
    assert s["playing"] is True and 0.0 <= s["t"] < 6.0
    d.execute_script("window.ringseg.pause()")
    assert _state(d)["playing"] is False


def test_text_from_recordings_and_results_stays_text(page):
    d = page["driver"]
    assert d.find_elements("css selector", "img") == []
    assert d.title == EVIL + ".bag" and d.find_element("id", "title").text == EVIL + ".bag"
    s = d.execute_script("return window.ringseg.seek(15.5) && window.ringseg.state()")
    assert s["labels"]["PSM2"] == EVIL
    assert d.find_element("css selector", "#label-PSM2 .act").text == EVIL
    assert EVIL in d.find_element("id", "gallery").get_attribute("textContent")


def test_play_button_advances_time_at_the_chosen_speed(page):
    import time

    from selenium.webdriver.support.ui import Select

    d = page["driver"]
    d.execute_script("window.ringseg.seek(2.0)")
    Select(d.find_element("id", "speed")).select_by_value("4")
    # every animation frame's time is recorded with the page's time after it, so the advance can be
    # checked frame by frame: the clock moves speed x the interval since the previous frame, capped at
    # 0.25 s (a stalled tab does not jump ahead), whatever the frame rate of a software renderer
    d.execute_script("window.__frames = []; const raf = window.requestAnimationFrame.bind(window);"
                     "window.requestAnimationFrame = (cb) => raf((now) => { cb(now);"
                     " window.__frames.push([now, window.ringseg.state().t]); });")
    deadline = time.monotonic() + 30
    while not d.execute_script("return window.__frames.length") and time.monotonic() < deadline:
        time.sleep(0.02)
    # the buttons are clicked from the page's own script and timed with its clock (a WebDriver click
    # can take seconds to return while the page keeps animating)
    p0 = d.execute_script("const p = performance.now(); document.getElementById('play').click(); return p")
    time.sleep(0.5)
    p1 = d.execute_script("document.getElementById('play').click(); return performance.now()")
    s = _state(d)
    assert s["playing"] is False
    elapsed = (p1 - p0) / 1000
    assert 0 < s["t"] - 2.0 <= 4 * elapsed + 1e-6, (s["t"], elapsed)
    at = {}  # frame time (ms) -> the page's time (s) once every callback of that frame ran
    for now, t in d.execute_script("return window.__frames"):
        at[now] = t
    frames = sorted(at.items())
    steps = [(t1 - t0, 4 * min(0.25, (n1 - n0) / 1000)) for (n0, t0), (n1, t1) in zip(frames, frames[1:]) if t1 != t0]
    assert len(steps) >= 1 and abs(sum(a for a, _ in steps) - (s["t"] - 2.0)) < 1e-9, steps
    for advance, expected in steps:
        assert abs(advance - expected) < 1e-9, steps
    Select(d.find_element("id", "speed")).select_by_value("1")


def test_camera_presets_and_timeline_zoom(page):
    from selenium.webdriver.support.ui import Select

    from ringseg.io.scene import default_scene

    d = page["driver"]
    scene = default_scene()
    cam = scene.board_from_camera[:3, 3]
    d.find_element("xpath", "//span[@id='cameras']/button[text()='camera']").click()
    pos = d.execute_script("return window.ringseg.viewer.camera.position.toArray()")
    assert np.allclose(pos, [cam[0], cam[2], -cam[1]], atol=1e-5)  # three.js is y up (orbit pole clamp ~1e-7)
    d.find_element("xpath", "//span[@id='cameras']/button[text()='PSM2']").click()
    s = d.execute_script("return window.ringseg.seek(7.0) && window.ringseg.state()")
    target = d.execute_script("return window.ringseg.viewer.controls.target.toArray()")
    p = s["jaw_pivot"]["PSM2"]
    assert np.allclose(target, [p[0], p[2], -p[1]], atol=1e-6)  # the arm preset follows its jaw pivot
    d.find_element("xpath", "//span[@id='cameras']/button[text()='overview']").click()
    Select(d.find_element("id", "zoom")).select_by_value("16")
    d.execute_script("window.ringseg.seek(15.0)")
    widths = d.execute_script("const t = document.querySelector('#timeline .lanes-scroll');"
                              "return [t.querySelector('.lanes').scrollWidth, t.clientWidth, t.scrollLeft]")
    assert widths[0] > 10 * widths[1] and widths[2] > 0
    Select(d.find_element("id", "zoom")).select_by_value("1")


def test_hash_changes_seek_and_out_of_range_times_clamp(page):
    from selenium.webdriver.support.ui import WebDriverWait

    d = page["driver"]
    t_end = float(page["input"].motion.time[-1])
    for hash_, expected in (("#t=7.25", 7.25), ("#t=999", t_end), ("#t=-3", 0.0), ("#t=nonsense", 0.0)):
        d.execute_script("location.hash = arguments[0]", hash_)
        WebDriverWait(d, 5, poll_frequency=0.02).until(lambda dr: abs(_state(dr)["t"] - expected) < 1e-9)
    assert browser.console_errors(d) == []


def test_error_navigation_and_summary(page):
    from selenium.webdriver.common.keys import Keys

    d = page["driver"]
    d.execute_script("window.ringseg.seek(5.5)")
    d.execute_script("document.getElementById('next-error').click()")
    assert _state(d)["t"] == 6.0  # the missed true extract
    d.find_element("tag name", "body").send_keys("n")
    assert _state(d)["t"] == 15.0  # PSM2's segment with no true segment
    d.find_element("tag name", "body").send_keys("p", "p")
    assert _state(d)["t"] == 5.0  # the misclassified grasp
    text = d.find_element("css selector", "#timeline .summary").text
    assert text == "4 identified segments: 1 misclassified, 2 without a true segment; 2 true: 1 missed"
    d.find_element("tag name", "body").send_keys(Keys.ARROW_RIGHT)


def test_trails_follow_the_tool_tips_and_toggle(page):
    d = page["driver"]
    s = d.execute_script("return window.ringseg.seek(8.0) && window.ringseg.state()")
    assert s["trails"]["on"] is True and s["trails"]["seconds"] == 3.0
    assert s["trails"]["points"] == {"PSM1": 91, "PSM2": 91}  # 3 s at 30 fps, both ends included
    assert d.find_element("id", "trails-label").text == "tool-tip trails (last 3 s)"
    view = d.find_element("id", "view").rect
    box = (slice(int(view["y"]), int(view["y"] + view["height"])), slice(int(view["x"]), int(view["x"] + view["width"])))
    on = _screenshot(d)[box].astype(int)
    d.find_element("id", "trails").click()
    off_state = _state(d)
    d.execute_script("window.ringseg.viewer.render()")
    off = _screenshot(d)[box].astype(int)
    shown = d.execute_script("return ['PSM1', 'PSM2'].map((a) => window.ringseg.viewer.scene_tree"
                             ".find(['meshcat', 'trails', a]).object.visible)")
    d.find_element("id", "trails").click()
    assert off_state["trails"] == {"on": False, "seconds": 3.0, "points": {"PSM1": 0, "PSM2": 0}}
    assert shown == [False, False] and _state(d)["trails"]["on"] is True
    changed = (np.abs(on - off).sum(axis=-1) > 30).sum()
    assert changed > 100, changed  # the trails' own pixels, drawn and then gone


def test_time_axis_labels_in_seconds_and_the_cursor_time(page):
    d = page["driver"]
    d.execute_script("window.ringseg.seek(12.5)")
    ticks = d.execute_script(
        "const tr = document.querySelector('.axis-track').getBoundingClientRect();"
        "return [...document.querySelectorAll('.axis-track .tick')].map((e) => "
        "[e.textContent, (e.getBoundingClientRect().left - tr.left) / tr.width])")
    values = [float(text.removesuffix(" s")) for text, _ in ticks]
    assert all(text.endswith(" s") for text, _ in ticks) and values[0] == 0.0
    step = values[1] - values[0]
    t1 = float(page["input"].motion.time[-1])
    assert step in (1, 2, 5) and np.allclose(np.diff(values), step) and t1 - step < values[-1] <= t1
    for (_, frac), v in zip(ticks, values):  # each label sits at its time on the bands' scale
        assert frac == pytest.approx(v / t1, abs=1e-3)
    assert d.find_element("css selector", ".axis-track .cursor-time").text == "12.50 s"


def test_a_quiet_page_ring_phrases_and_the_scene_warning(page):
    d, inp = page["driver"], page["input"]
    gui = "return getComputedStyle(document.querySelector('#view > .dg.main')).display"
    assert d.execute_script(gui) == "none"  # meshcat's controls wait behind our button
    d.find_element("id", "scene-controls").click()
    assert d.execute_script(gui) == "block"
    d.find_element("id", "scene-controls").click()
    assert d.execute_script(gui) == "none"
    # the panel under the 3-D view holds the bands, the legend and the gallery, and nothing else
    empty = d.execute_script("const b = document.getElementById('bottom');"
                             "return b.scrollHeight - [...b.children].reduce((h, c) => h + c.offsetHeight, 0)")
    assert abs(empty) <= 2, empty
    d.execute_script("window.ringseg.seek(0.5)")
    assert "red ring on grey peg 2" in d.find_element("id", "ring-status").text
    d.execute_script("window.ringseg.seek(12.5)")
    lines = d.find_element("id", "ring-status").text.splitlines()
    assert lines[0] == "red ring held by PSM1" and "green ring on grey peg 0" in lines
    assert len(inp.warnings) == 1  # the arms swing past the board's edge: the scene check says so
    assert [e.text for e in d.find_elements("css selector", "#warnings .warning")] == list(inp.warnings)
