"""`ringseg watch --live`: meshcat's server gets the labels as they are decided, and a page in
headless Chromium sees them change during playback."""

from __future__ import annotations

import itertools
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import need_chromium

from viewer import browser

need_chromium(module=True)

ROOT = Path(__file__).resolve().parents[1]
STATE = """
const out = {};
for (const arm of ["PSM1", "PSM2"]) {
  const node = viewer.scene_tree.find(["meshcat", "watch", arm, "label"]);
  out[arm] = Object.keys(node.children).filter(a => node.children[a].object && node.children[a].object.visible);
}
return out;
"""


@pytest.mark.slow
def test_live_labels_change_in_the_page_during_playback(tmp_path):
    from ringseg.io.writers import write_recording
    from twin.example import example_trace

    ref, _ = example_trace(seconds=20.0, seed=0, frames_hz=0.0)
    # 7.5 s at --rate 2, labels replaced from 2.2 s in: a page that loads slowly on a busy machine still
    # sees several replacements
    src, _ = example_trace(seconds=15.0, seed=1, frames_hz=0.0)
    ref_p, src_p = write_recording(ref, tmp_path / "ref.mcap"), write_recording(src, tmp_path / "src.mcap")
    out = tmp_path / "segments.jsonl"
    proc = subprocess.Popen([sys.executable, "-m", "ringseg", "watch", str(src_p), "--reference", str(ref_p),
                             "--rate", "2", "--live", "--out", str(out)], cwd=ROOT,
                            env=dict(os.environ, PYTHONPATH=str(ROOT)), stderr=subprocess.PIPE, text=True)
    try:
        seen: list[dict] = []
        from selenium.common.exceptions import JavascriptException

        with browser.chromium() as driver:  # started while the watcher fits its reference
            line = proc.stderr.readline()
            m = re.match(r"live: (http://127\.0\.0\.1:\d+/static/) .*meshcat-server pid (\d+)", line)
            assert m, line
            url, server = m.group(1), int(m.group(2))
            driver.get(url)
            while proc.poll() is None:
                try:
                    state = driver.execute_script(STATE)
                except JavascriptException:  # the page's scripts not loaded yet
                    state = None
                if state and (not seen or state != seen[-1]):
                    seen.append(state)
                time.sleep(0.1)
        err = proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(30)
    assert proc.returncode == 0, err
    rows = [json.loads(x) for x in out.read_text().splitlines()]
    for arm in ("PSM1", "PSM2"):
        shown = [s[arm] for s in seen if s[arm]]
        assert all(len(x) == 1 for x in shown)  # one label an arm at a time
        decided = [r["action"] for r in rows if arm in r["arms"]]
        assert {x[0] for x in shown} <= set(decided)
    changes = sum(1 for a, b in itertools.pairwise(seen) for arm in ("PSM1", "PSM2") if a[arm] and b[arm] and a[arm] != b[arm])
    assert changes >= 1  # a label replaced by the next one while the recording plays
    with pytest.raises(ProcessLookupError):  # meshcat's server ended with the stream
        os.kill(server, 0)
