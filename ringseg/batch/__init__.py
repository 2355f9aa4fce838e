"""Many recordings at once: each recording one independent task, in this process or on Dask.

:mod:`ringseg.batch.cluster` runs a function over items (the only module that talks to Dask);
:mod:`ringseg.batch.recordings` is a recording's segmentation as such a function. Their public
names are here.
"""

from ringseg.batch.cluster import (
    WORKERS_ENV,
    Batch,
    Failure,
    default_workers,
    local_cluster,
    mapper,
    peak_memory_mb,
    raise_failures,
    report,
    run_each,
)
from ringseg.batch.recordings import (
    Recording,
    Segmented,
    read_trace,
    recordings,
    segment_recording,
    segment_recordings,
    shipped,
    source_summary,
)

__all__ = ["WORKERS_ENV", "Batch", "Failure", "Recording", "Segmented", "default_workers", "local_cluster",
           "mapper", "peak_memory_mb", "raise_failures", "read_trace", "recordings", "report", "run_each", "segment_recording",
           "segment_recordings", "shipped", "source_summary"]
