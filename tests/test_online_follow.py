"""`ringseg watch` following a recording that another process writes: every segment on time,
the same segments as the finished recording played back, --idle, Ctrl-C, whole lines, bad input
mid-stream."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=str(ROOT))
LAG_S = 0.4 + 0.1 + 0.3 + 0.3 + 0.25  # the identifier's decision delay (ringseg.cli.watch's doc)
WRITER = """
import sys, time
from ringseg.online.grow import write_growing
from twin.example import example_trace
trace, _ = example_trace(seconds=float(sys.argv[2]), seed=1, frames_hz=0.0)
sys.stdin.readline()  # ready: the stream starts when told
first = []


def clock():  # the writer's clock; its first reading is the start of the stream
    t = time.monotonic()
    if not first:
        first.append(print(t, flush=True))
    return t


write_growing(trace, sys.argv[1], rate=float(sys.argv[3]), clock=clock)
print(time.monotonic(), flush=True)
"""


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    from ringseg.io.writers import write_recording
    from twin.example import example_trace

    d = tmp_path_factory.mktemp("follow")
    ref, _ = example_trace(seconds=20.0, seed=0, frames_hz=0.0)
    return write_recording(ref, d / "ref.mcap")


def _watch(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "ringseg", "watch", *args], cwd=ROOT, env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _rows(path: Path) -> list[dict]:
    text = path.read_text()
    assert text == "" or text.endswith("\n")
    return [json.loads(line) for line in text.splitlines()]


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["mcap", "folder"])
def test_watch_follows_a_recording_written_by_another_process(reference, tmp_path, kind):
    rate, seconds = 4.0, 12.0
    src = tmp_path / ("grow.mcap" if kind == "mcap" else "grow")
    out = tmp_path / "segments.jsonl"
    writer = subprocess.Popen([sys.executable, "-c", WRITER, str(src), str(seconds), str(rate)], cwd=ROOT, env=ENV,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)  # makes its trace meanwhile
    watcher = _watch(str(src), "--follow", "--reference", str(reference), "--out", str(out), "--idle", "20")
    said = watcher.stderr.readline()  # ready: the reference fitted, waiting for the source to appear
    assert f"following {src}" in said and f"written {LAG_S:.2f} s of stream after its end" in said
    writer.stdin.write("\n")  # the writer starts its stream once the watcher waits for it
    writer.stdin.close()
    wall0 = float(writer.stdout.readline())
    seen: list[tuple[float, int]] = []  # (monotonic time, lines in the output)
    while watcher.poll() is None and time.monotonic() < wall0 + 60:
        n = out.read_text().count("\n") if out.exists() else 0
        if not seen or n != seen[-1][1]:
            seen.append((time.monotonic(), n))
        time.sleep(0.01)
    wall_end = float(writer.stdout.readline())
    assert writer.wait(10) == 0
    _, err = watcher.communicate(timeout=10)
    assert watcher.returncode == 0, err
    rows = _rows(out)
    assert len(rows) >= 5 and rows[-1]["end"] == pytest.approx(seconds - 0.01, abs=0.02)
    appeared = [next(t for t, n in seen if n > k) for k in range(len(rows))]
    slack = 0.05 + 0.1 / rate + 0.5  # one poll, one chunk of the writer, a busy machine
    closing = [r["decided_at"] >= seconds - 0.02 for r in rows]  # decided by the end of the stream
    for r, at, last in zip(rows, appeared, closing):
        if last:
            continue
        assert r["delay"] >= LAG_S - 0.25 - 0.01  # decided no earlier than the stated lag (less one hop)
        assert at <= wall0 + r["decided_at"] / rate + slack  # written as soon as its samples were
    assert max(appeared) <= wall_end + LAG_S / rate + slack
    assert sum(at < wall_end - 1.0 for at in appeared) >= 3  # while the writer writes
    # the same segments as the finished recording played back
    played = tmp_path / "played.jsonl"
    from ringseg.cli import main

    assert main(["watch", str(src), "--reference", str(reference), "--rate", "0", "--out", str(played)]) == 0
    assert played.read_text() == out.read_text()


def _truncated(reference: Path, tmp_path: Path, keep: float) -> Path:
    """An MCAP whose writer stopped without closing it: the first ``keep`` of a growing one's bytes."""
    from ringseg.online.grow import write_growing
    from twin.example import example_trace

    trace, _ = example_trace(seconds=12.0, seed=1, frames_hz=0.0)
    whole = write_growing(trace, tmp_path / "whole.mcap", rate=0)
    data = whole.read_bytes()
    part = tmp_path / "part.mcap"
    part.write_bytes(data[:int(len(data) * keep)])
    return part


@pytest.mark.slow
def test_watch_stops_when_the_source_is_idle_and_on_ctrl_c(reference, tmp_path):
    part = _truncated(reference, tmp_path, 0.7)
    out = tmp_path / "idle.jsonl"
    idle = _watch(str(part), "--reference", str(reference), "--out", str(out), "--idle", "0.5")  # unfinished: followed
    # without --idle it waits for more; Ctrl-C closes the stream and keeps every line whole (both run at once)
    out2 = tmp_path / "int.jsonl"
    w = _watch(str(part), "--reference", str(reference), "--out", str(out2))
    t0, lines, since = time.monotonic(), -1, time.monotonic()
    while time.monotonic() - t0 < 30 and (lines < 1 or time.monotonic() - since < 1.0):  # until it waits for more
        n = out2.read_text().count("\n") if out2.exists() else 0
        if n != lines:
            lines, since = n, time.monotonic()
        time.sleep(0.05)
    assert w.poll() is None  # still following
    w.send_signal(signal.SIGINT)
    _, err = w.communicate(timeout=30)
    assert w.returncode == 130 and "interrupted at" in err and "Traceback" not in err
    _, err = idle.communicate(timeout=60)
    assert idle.returncode == 0, err
    assert "nothing new for 0.5 s; stream closed" in err
    rows = _rows(out)
    assert rows and rows[-1]["end"] < 12.0 * 0.75
    assert [r["end"] for r in _rows(out2)] == [r["end"] for r in rows]


def _replace_message(path: Path, topic: str, index: int, new) -> float:
    """Rewrite the ``index``-th message of ``topic`` in place (same length); its stream time (s)."""
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as r:
        conns = [c for c in r.connections if c.topic == topic]
        msgs = list(r.messages(connections=conns))
        t0 = min(t for _, t, _ in r.messages())
    _, logtime, raw = msgs[index]
    data = bytearray(path.read_bytes())
    at = data.find(raw)
    assert at > 0 and data.find(raw, at + 1) < 0
    data[at:at + len(raw)] = new(bytes(raw))
    path.write_bytes(bytes(data))
    return (logtime - t0) / 1e9


def _trace_file(tmp_path: Path, name: str, gap=None) -> Path:
    from ringseg.io.writers import write_recording
    from twin.example import example_trace

    trace, _ = example_trace(seconds=12.0, seed=1, frames_hz=0.0)
    if gap is not None:  # samples between gap[0] and gap[1] s removed
        keep = (trace.time < gap[0]) | (trace.time >= gap[1])
        arms = {a: dataclasses.replace(arm, **{f: getattr(arm, f)[keep] for f in
                                               ("joints", "jaw", "position", "orientation", "local_position",
                                                "local_orientation") if getattr(arm, f) is not None})
                for a, arm in trace.arms.items()}
        trace = dataclasses.replace(trace, time=trace.time[keep], arms=arms, segments=None)
    return write_recording(trace, tmp_path / name)


def _follow(src: Path, reference: Path, out: Path, capsys) -> SimpleNamespace:
    """``watch SRC --follow`` in this process: its exit status and standard error."""
    from ringseg.cli import main

    capsys.readouterr()
    code = main(["watch", str(src), "--follow", "--reference", str(reference), "--out", str(out)])
    return SimpleNamespace(returncode=code, stderr=capsys.readouterr().err)


def test_bad_messages_mid_stream_are_named_with_their_time_and_the_stream_goes_on(reference, tmp_path, capsys):
    clean = _follow(_trace_file(tmp_path, "clean.mcap"), reference, tmp_path / "clean.jsonl", capsys)
    assert clean.returncode == 0 and "warning" not in clean.stderr
    src = _trace_file(tmp_path, "bad.mcap")
    t_bad = _replace_message(src, "/PSM1/jaw/measured_js", 500, lambda raw: raw[:4] + b"\xff" * (len(raw) - 4))

    def back(raw: bytes) -> bytes:  # header stamp (after the 4-byte CDR header) one second earlier
        sec = int.from_bytes(raw[4:8], "little")
        return raw[:4] + (sec - 1).to_bytes(4, "little") + raw[8:]

    t_back = _replace_message(src, "/PSM1/measured_js", 800, back)
    run = _follow(src, reference, tmp_path / "bad.jsonl", capsys)
    assert run.returncode == 0, run.stderr
    lines = [x for x in run.stderr.splitlines() if x.startswith("warning")]
    assert len(lines) == 2 and "Traceback" not in run.stderr
    undecodable = [x for x in lines if "/PSM1/jaw/measured_js" in x]
    backwards = [x for x in lines if "/PSM1/measured_js" in x]
    assert len(undecodable) == 1 and f"at {t_bad:.3f} s does not decode" in undecodable[0]
    assert len(backwards) == 1 and "backwards" in backwards[0] and f"{t_back - 1:.3f} s" in backwards[0]
    ours, theirs = _rows(tmp_path / "bad.jsonl"), _rows(tmp_path / "clean.jsonl")
    before = [r for r in theirs if r["decided_at"] < t_bad]
    assert len(before) >= 2 and ours[:len(before)] == before  # the same stream up to the bad message
    assert abs(len(ours) - len(theirs)) <= 1 and ours[-1]["end"] == theirs[-1]["end"]  # and it went on


def test_a_gap_or_a_damaged_record_stops_the_stream_with_exit_2_keeping_what_was_decided(reference, tmp_path, capsys):
    run = _follow(_trace_file(tmp_path, "gap.mcap", gap=(6.0, 8.5)), reference, tmp_path / "gap.jsonl", capsys)
    assert run.returncode == 2
    errors = [x for x in run.stderr.splitlines() if x.startswith("error")]
    assert len(errors) == 1 and "a gap of 2.5" in errors[0] and "before 8.500 s" in errors[0]
    rows = _rows(tmp_path / "gap.jsonl")
    assert len(rows) >= 2 and rows[-1]["end"] == pytest.approx(5.99, abs=0.02)  # the open segment closed
    # a record that is not one: nothing after it can be found
    src = _trace_file(tmp_path, "damaged.mcap")
    data = bytearray(src.read_bytes())
    at, chunks = 8, 0
    while chunks < 2:  # walk the records to the second chunk
        op, n = data[at], int.from_bytes(data[at + 1:at + 9], "little")
        chunks += op == 0x06
        if chunks < 2:
            at += 9 + n
    data[at] = 0x42
    src.write_bytes(bytes(data))
    run = _follow(src, reference, tmp_path / "damaged.jsonl", capsys)
    assert run.returncode == 2 and "is not one (kind 0x42" in run.stderr and "Traceback" not in run.stderr
    assert _rows(tmp_path / "damaged.jsonl")  # the segments of the first chunk


@pytest.mark.parametrize("frames", ["truth", "twin"])
def test_a_followed_recording_takes_no_fluents_from_the_twin(frames, tmp_path, capsys):
    from ringseg.cli import main

    out = tmp_path / "s.jsonl"
    assert main(["watch", str(tmp_path / "not_yet.mcap"), "--follow", "--reference", str(tmp_path / "ref.bag"),
                 "--frames", frames, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --frames: ") and "--frames none" in err[0], err
    assert list(tmp_path.iterdir()) == []


def test_simulate_realtime_writes_the_recording_simulate_writes(tmp_path):
    from ringseg.cli import main
    from ringseg.io.recording import read_recording

    assert main(["simulate", "--seed", "0", "--out", str(tmp_path / "rt"), "--realtime", "0"]) == 0
    assert main(["simulate", "--seed", "0", "--out", str(tmp_path / "all.mcap")]) == 0
    a, b = read_recording(tmp_path / "rt"), read_recording(tmp_path / "all.mcap")
    assert np.array_equal(a.signature().values, b.signature().values) and np.array_equal(a.time, b.time)
    assert a.segments == b.segments and (tmp_path / "rt.scene.json").read_text() == (tmp_path / "all.scene.json").read_text()
    assert main(["simulate", "--seed", "0", "--out", str(tmp_path / "rt"), "--realtime", "0"]) == 2  # no overwrite
