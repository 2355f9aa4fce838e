"""Sources of samples for the online identifier, and its output: a recording played back at a
rate, and JSON lines written whole.

:func:`play` yields ``(time (m,), values (m, 16))`` chunks of a trace's signature, ``chunk_s`` of
stream each, sleeping so that stream time runs at ``rate`` x the wall clock (``rate`` 0: no
sleeping). :class:`JsonLines` appends one JSON object per line with a single ``write`` and a flush,
so a reader never sees half a line.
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
