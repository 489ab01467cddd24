"""The forkserver of a local Dask cluster's workers, started before the rest is imported.

A parallel render (``--workers N``) forks its worker processes from a forkserver that has
imported Dask and lbganim's frame loop once (:data:`FORKSERVER_PRELOAD`). Importing those
takes about 1.5 s, so the forkserver is started first thing, while the command imports the
frame loop and opens its input. This module imports nothing heavy for that reason: not
Dask, numpy or numba (see :mod:`lbganim.video.distributed` for the cluster itself).
"""
from __future__ import annotations

import signal
import sys

from ..errors import LbganimError

#: what a local cluster's worker processes import once, in the forkserver they are forked
#: from (not each one on its first shot): Dask, and the modules a shot task runs. Only
#: imported, nothing run: a process that has run numba's OpenMP or OpenCV's thread pool
#: cannot be forked safely (a forked child of a process that used OpenCV's pool hangs in
#: ``cv2.setNumThreads``), so the workers are not forked from this process, which has.
#: Measured at a 2-worker start on this 2-core machine: the workers ready 1.0-1.2 s after
#: the start with spawn, then 0.8-1.2 CPU-s each importing on the first shot; 1.5 s with
#: this preload, then 0.6 CPU-s each (the numba cache); closed in 0.05 s instead of 0.6 s.
FORKSERVER_PRELOAD = ["distributed", "lbganim.video.distributed", "lbganim.video.pipeline", "lbganim.video.animate",
                      "lbganim.flow.opencv", "lbganim.warmup"]


def require_dask():
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise LbganimError("--workers and --scheduler need Dask, an optional extra: "
                           "pip install 'lbganim[distributed]'") from None


def prestart_local_workers():
    """Start the forkserver that a local cluster's workers will be forked from, now: it
    imports :data:`FORKSERVER_PRELOAD` (about 1.5 s) while this process goes on (importing
    Dask, planning the render) instead of after. Call it before Dask is imported here.
    It never sees Ctrl-C (see :func:`lbganim.video.distributed._local_cluster`)."""
    import importlib.util
    import multiprocessing
    import multiprocessing.forkserver
    import os
    from multiprocessing import resource_tracker

    if importlib.util.find_spec("distributed") is None:
        require_dask()  # its one-line error
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return
    multiprocessing.get_context("forkserver").set_forkserver_preload(FORKSERVER_PRELOAD)
    # The resource tracker unlinks the semaphores a stopped render leaves (a Ctrl-C while
    # the cluster starts); it would also warn of them on standard error, a second line
    # after the stop's one. It takes its warning filters from the interpreter's -W flags,
    # which it is started with from sys.warnoptions.
    quiet = "ignore::UserWarning:multiprocessing.resource_tracker"
    if quiet not in sys.warnoptions:
        sys.warnoptions.append(quiet)
    # (the resource tracker first: starting it unblocks SIGINT in the calling thread)
    resource_tracker.ensure_running()
    # as Dask's nanny does before it starts a worker process (its pre-spawn-environ):
    # numpy's libraries read their thread counts when the forkserver imports numpy. Set for
    # the forkserver alone: this process may not have imported numpy yet
    added = [k for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS") if k not in os.environ]
    os.environ.update(dict.fromkeys(added, "1"))
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        multiprocessing.forkserver.ensure_running()
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
        for k in added:
            del os.environ[k]
