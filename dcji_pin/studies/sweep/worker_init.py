"""A Dask worker preload for the local cluster: the worker ignores Ctrl-C.

A terminal's Ctrl-C goes to every process of the foreground group, the LocalCluster's
worker processes too; the client handles it (writes the finished rows, closes the cluster),
so a worker must not die of it with a traceback of its own.
"""

from __future__ import annotations

import signal
import threading


def dask_setup(worker) -> None:
    """Ignore SIGINT in this worker process (only the main thread may set handlers)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
