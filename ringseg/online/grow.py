"""A recording that grows: a trace written as an MCAP (or a ROS 2 bag folder of MCAP storage) at
the speed of the execution, so that a follower in another process reads it while it is written.

:func:`write_growing` writes the messages of :func:`ringseg.io.writers.write_recording` (the same
topics, stamps and bytes) in slices of ``slice_s`` of stream time, each slice one MCAP chunk
flushed to the file once the wall clock has reached its end (``rate`` x real time; 0: at once).
The file is not written atomically, since it is read while written: it exists from the first
slice, and is complete (with its summary, and the folder's metadata.yaml) when the function returns.
On an error or an interrupt the partial recording is removed.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time as _time
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from ringseg.core.errors import InputFileError, ParameterError
from ringseg.core.model import Trace
from ringseg.io.validate import check_trace
from ringseg.io.writers import WRITE_EPOCH_NS, connections, kinematic_topics, write_rows


def write_growing(trace: Trace, path: str | Path, rate: float = 1.0, slice_s: float = 0.1,
                  clock=_time.monotonic, sleep=_time.sleep) -> Path:
    """Write ``trace`` to ``path`` (``*.mcap``, or a folder name without a suffix: a ROS 2 bag
    folder) slice by slice at ``rate`` x the execution's speed; returns the path."""
    path = Path(path)
    if not rate >= 0:
        raise ParameterError("--realtime", f"expected a rate >= 0, got {rate}")
    folder = path.suffix == ""
    if not folder and path.suffix.lower() != ".mcap":
        raise InputFileError(path, "a growing recording is an .mcap file or a ROS 2 bag folder (no suffix)")
    if path.exists():
        raise InputFileError(path, "exists already")
    check_trace(trace, str(path))
    typestore = get_typestore(Stores.ROS2_HUMBLE)
    t = np.asarray(trace.time, dtype=float)
    stamps = WRITE_EPOCH_NS + np.round((t - t[0]) * 1e9).astype(np.int64)
    topics = kinematic_topics(trace, stamps, typestore, False)
    work = path if folder else Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}."))
    inner = work if folder else work / "bag"
    try:
        writer = Writer2(inner, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
        conns = connections(writer.add_connection, typestore, topics, [])
        mcap = writer.storage.path
        if not folder:
            os.link(mcap, path)  # the growing file under its own name (the same inode)
        ends = np.searchsorted(stamps, stamps[0] + np.arange(1, int(np.ceil((t[-1] - t[0]) / slice_s)) + 2)
                               * round(slice_s * 1e9), side="left")
        wall0, lo = clock(), 0
        for hi in ends:
            hi = int(hi)
            if hi > lo:
                write_rows(writer.write, conns, stamps, topics, lo, hi)
                if rate > 0:
                    wait = wall0 + (stamps[hi - 1] - stamps[0]) / 1e9 / rate - clock()
                    if wait > 0:
                        sleep(wait)
                writer.storage.close_chunk()  # one chunk a slice, flushed: a follower reads it now
                writer.storage.bio.flush()
            lo = hi
        writer.close()
    except BaseException:
        if folder:
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
            shutil.rmtree(work, ignore_errors=True)
        raise
    if not folder:
        shutil.rmtree(work, ignore_errors=True)  # the other name of the file
    return path
