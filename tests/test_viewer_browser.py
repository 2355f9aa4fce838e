"""The replay page in real headless Chromium (Debian's chromium + chromedriver through Selenium).

One page is built and loaded once per module; the checks share it.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from viewer import browser

pytestmark = pytest.mark.browser

missing = browser.available()
if missing:
    pytest.skip(f"headless Chromium not available: {missing} missing (.ci/run installs them)",
                allow_module_level=True)

from ringseg.model import Segment  # noqa: E402
from viewer.animation import Motion  # noqa: E402
from viewer.page import PageInput, write_page  # noqa: E402
from viewer.scene import RGB, SceneGeometry  # noqa: E402
from viewer.timeline import labels_at  # noqa: E402

T_SEEK = 12.5


def _synthetic_input() -> PageInput:
    t = np.arange(0.0, 20.0, 0.01)
    piv = np.tile(np.eye(4), (len(t), 1, 1))
    piv[:, 0, 3], piv[:, 1, 3], piv[:, 2, 3] = 0.05 * np.sin(t), 0.05, 0.05
    rings = {c: np.tile([x, 0.02, 0.03, 0, 0, 0, 1.0], (len(t), 1))
             for c, x in zip(("red", "green", "blue", "yellow"), (-0.06, -0.02, 0.02, 0.06))}
    rings["red"][:, 2] = 0.03 + 0.02 * np.sin(t)
    rings["yellow"][t > 10, :] = np.nan  # hidden from 10 s on
    scene = SceneGeometry(board_size=(0.3, 0.2, 0.01), pegs={"red": np.array([-0.06, -0.05, 0.03])},
                          peg_radius=0.003, ring_radius=0.01, ring_tube=0.002,
                          rings=("red", "green", "blue", "yellow"), board_from_rcm={"PSM1": np.eye(4)})
    ident = (Segment(0, 5, "PSM1", "move_ring"), Segment(5, 12.6, "PSM1", "grasp"),
             Segment(0, 20, "PSM2", "move_center"))
    truth = (Segment(0, 6, "PSM1", "move_ring"), Segment(6, 20, "PSM1", "extract"))
    return PageInput(title="run <b>&amp;</b>.bag", motion=Motion(time=t, jaw_pivot={"PSM1": piv}, rings=rings),
                     scene=scene, identified=ident, truth=truth)


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    inp = _synthetic_input()
    path = tmp_path_factory.mktemp("viewer") / "replay.html"
    write_page(path, inp)
    with browser.chromium(900, 700) as driver:
        browser.requests_made(driver), browser.console_errors(driver)  # drop the start page's logs
        driver.get(path.as_uri() + f"#t={T_SEEK}")
        state = browser.wait_ready(driver)
        yield {"driver": driver, "state": state, "input": inp, "path": path,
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
    piv = inp.motion.jaw_pivot["PSM1"][int(T_SEEK / 0.01)]
    assert np.allclose(s["jaw_pivot"]["PSM1"], piv[:3, 3], atol=1e-3)


def _colour_mask(img: np.ndarray, rgb) -> np.ndarray:
    """Pixels whose colour direction is the ring's and whose brightness is at least a ring's lit one."""
    ref = np.asarray(rgb, dtype=float)
    f = img[..., :3].astype(float)
    norm = np.linalg.norm(f, axis=-1) + 1e-9
    cos = (f @ ref) / (norm * np.linalg.norm(ref))
    return (cos > 0.97) & (norm > 0.75 * 255 * np.linalg.norm(ref))


def test_screenshot_shows_each_visible_ring_in_its_colour(page):
    import cv2

    d, s = page["driver"], page["state"]
    png = np.frombuffer(d.get_screenshot_as_png(), np.uint8)
    img = cv2.cvtColor(cv2.imdecode(png, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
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
    assert np.allclose(s["jaw_pivot"]["PSM1"][0], 0.05 * np.sin(3.0), atol=1e-4)
    json.dumps(s)
