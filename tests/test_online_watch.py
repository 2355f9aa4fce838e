"""`ringseg watch` on a recording played as fast as possible: JSON lines, one per decided segment."""

from __future__ import annotations

import json

import pytest


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    from ringseg.io.writers import write_recording
    from twin.example import example_trace

    d = tmp_path_factory.mktemp("watch")
    ref, _ = example_trace(seconds=20.0, seed=0, frames_hz=0.0)
    src, _ = example_trace(seconds=15.0, seed=1, frames_hz=0.0)
    return write_recording(ref, d / "ref.mcap"), write_recording(src, d / "src.mcap"), d


def test_watch_writes_one_whole_line_per_segment_in_decision_order(recordings, capsys):
    from ringseg.cli import main

    ref, src, d = recordings
    out = d / "segments.jsonl"
    assert main(["watch", str(src), "--reference", str(ref), "--rate", "0", "--out", str(out)]) == 0
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert rows and out.read_text().endswith("\n")
    keys = {"start", "end", "action", "arms", "track", "distance", "decided_at", "delay", "fluents"}  # the README's
    assert all(set(r) == keys for r in rows)
    assert all(r["delay"] == pytest.approx(r["decided_at"] - r["end"], abs=2e-4) for r in rows)
    decided = [r["decided_at"] for r in rows]
    assert decided == sorted(decided)
    assert all(r["decided_at"] >= r["end"] for r in rows)
    assert rows[-1]["end"] == pytest.approx(15.0, abs=0.02)
    assert f"watch: {len(rows)} segments" in capsys.readouterr().err
    # an existing output is not replaced without --overwrite (one line, exit 2)
    assert main(["watch", str(src), "--reference", str(ref), "--rate", "0", "--out", str(out)]) == 2
