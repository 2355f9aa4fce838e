"""Set-up of a local cluster's worker process (a Dask preload, named in ``cluster._CLUSTER_CONFIG``).

Ctrl-C on a terminal signals the whole foreground process group, the workers included. The
command that started the cluster handles it (it closes the cluster and every process it started);
a worker that took it too would die printing its event loop's traceback. So local workers ignore
SIGINT, and end when their command closes them.
"""

from __future__ import annotations

import signal
from typing import Any


def dask_setup(worker: Any) -> None:
    """Dask's preload hook: the worker process ignores SIGINT."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
