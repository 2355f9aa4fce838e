"""Sources of samples for the online identifier, and its output: a recording played back at a
rate, a recording followed while another process writes it, and JSON lines written whole.

:func:`play` yields ``(time (m,), values (m, 16))`` chunks of a trace's signature, ``chunk_s`` of
stream each, sleeping so that stream time runs at ``rate`` x the wall clock (``rate`` 0: no
sleeping). :func:`follow` yields the same from an MCAP file or ROS 2 bag folder being written
(:mod:`ringseg.online.tail`, :mod:`ringseg.online.samples`), every ``poll_s``, until the writer
closes it or nothing new came for ``idle_s``. :class:`JsonLines` appends one JSON object per line
with a single ``write`` and a flush, so a reader never sees half a line.
"""

from __future__ import annotations

import json
import os
import time as _time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ringseg.core.errors import ParameterError
from ringseg.core.model import Trace
from ringseg.online.samples import SampleStream
from ringseg.online.tail import McapTail


def play(trace: Trace, rate: float = 1.0, chunk_s: float = 0.1,
         clock=_time.monotonic, sleep=_time.sleep) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """The trace's signature rows in chunks of ``chunk_s`` s, each released when the wall clock has
    run ``(chunk end - start) / rate`` s since the first (``rate`` 0: at once)."""
    if not rate >= 0:
        raise ParameterError("--rate", f"expected a rate >= 0 (0: as fast as possible), got {rate}")
    sig = trace.signature(allow_missing=True)
    t = np.asarray(sig.time, dtype=float)
    edges = np.searchsorted(t, np.arange(t[0], t[-1] + chunk_s, chunk_s), side="right")
    wall0 = clock()
    lo = 0
    for hi in edges:
        if hi <= lo:
            continue
        if rate > 0:
            wait = wall0 + (t[hi - 1] - t[0]) / rate - clock()
            if wait > 0:
                sleep(wait)
        yield t[lo:hi], sig.values[lo:hi]
        lo = hi


def follow(path: str | Path, idle_s: float | None = None, poll_s: float = 0.05, warn=print,
           clock=_time.monotonic, sleep=_time.sleep, stopped: list | None = None) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """The signature rows of the recording at ``path`` as they are written, in chunks of what each
    poll settled; ends when the writer closes the file or, with ``idle_s``, when no byte came for
    ``idle_s`` s (then the samples still unsettled are released). ``stopped``: a list the reason
    is appended to (``"closed"`` or ``"idle"``)."""
    if idle_s is not None and not idle_s > 0:
        raise ParameterError("--idle", f"expected a number of seconds > 0, got {idle_s}")
    tail = McapTail(path)
    samples = SampleStream(str(path), warn)
    heard = clock()
    while True:
        before = tail.bytes_read
        msgs = tail.poll()
        samples.add(msgs, tail.channels)
        if tail.bytes_read != before:
            heard = clock()
        idle = idle_s is not None and clock() - heard >= idle_s
        t, v = samples.ready(final=tail.ended or idle)
        if len(t):
            yield t, v
        if tail.ended or idle:
            if stopped is not None:
                stopped.append("closed" if tail.ended else "idle")
            return
        if not msgs:
            sleep(poll_s)


class JsonLines:
    """One JSON object per line to ``path`` (or stdout when None), each line one ``write`` call and
    flushed at once (a reader following the file never sees half a line)."""

    def __init__(self, path: str | Path | None):
        self.path = path
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_APPEND, 0o644) if path else 1
        self.lines = 0

    def write(self, obj: dict) -> None:
        data = (json.dumps(obj, separators=(", ", ": ")) + "\n").encode()
        os.write(self._fd, data)
        self.lines += 1

    def close(self) -> None:
        if self.path and self._fd > 2:
            os.fsync(self._fd)
            os.close(self._fd)
            self._fd = -1
