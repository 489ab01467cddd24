"""The counts of a zoom's frames ahead, in worker processes.

A zoom is one coherent shot: frame ``k``'s dots start from frame ``k - 1``'s, so the
stippling is sequential. But a frame's smooth counts, the expensive part at depth, depend
on nothing but the frame: :func:`ahead` computes them for the frames to come in ``workers``
processes while the caller stipples the current one, and hands them over in frame order.
The workers run the same kernels on the same inputs (whose results do not depend on the
thread count), so the frames are the same bit for bit as computed in the caller.

Workers are started by the ``forkserver`` method (``spawn`` where there is none): never
forked from this process, which has run numba's thread pool. They ignore Ctrl-C; the
caller's interrupt (or any error) terminates them.
"""
from __future__ import annotations

import multiprocessing
import os
import signal
import sys

#: frames in flight per worker
LOOKAHEAD = 2


def _init(threads: int):
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import numba

    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))


def ahead(fn, jobs, workers: int):
    """Yield ``fn(*job)`` for every job of ``jobs`` in order, computed in ``workers``
    processes (``workers <= 1``, or a single job: here, one at a time). ``fn`` must be a
    module-level function and its arguments and results picklable."""
    jobs = list(jobs)
    if workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            yield fn(*job)
        return
    # the resource tracker unlinks the semaphores of a pool a Ctrl-C terminated; it would
    # also warn of them, a second line after the stop's one (it takes its warning filters
    # from the interpreter's -W flags, sys.warnoptions, when it starts)
    quiet = "ignore::UserWarning:multiprocessing.resource_tracker"
    if quiet not in sys.warnoptions:
        sys.warnoptions.append(quiet)
    method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    ctx = multiprocessing.get_context(method)
    threads = max(1, (os.cpu_count() or 1) // workers)
    pool = ctx.Pool(workers, initializer=_init, initargs=(threads,))
    finished = False
    try:
        pending = []
        nxt = 0
        for _ in range(len(jobs)):
            while nxt < len(jobs) and len(pending) < LOOKAHEAD * workers:
                pending.append(pool.apply_async(fn, jobs[nxt]))
                nxt += 1
            yield pending.pop(0).get()
        finished = True
    finally:
        if finished:
            pool.close()
        else:
            pool.terminate()
        pool.join()
