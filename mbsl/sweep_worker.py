"""A Dask preload for the local cluster's worker processes (``mbslc sweep``).

Ctrl-C at a terminal reaches every process of its group: the client stops the
sweep and closes the cluster, and a worker interrupted on its own would print
Dask's tracebacks over the client's message. So a worker ignores SIGINT (its
nanny stops it), set up at every worker start, restarts after a crash included.
"""

from __future__ import annotations

import os
import signal


def dask_setup(worker) -> None:  # called by Dask as the worker starts
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
