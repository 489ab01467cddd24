"""The Dask cluster of a parallel render: a new local one (started so that Ctrl-C stops this
process at once, its workers forked from a forkserver that has imported lbganim) or a
running one's scheduler. Dask is imported only when :func:`connect` is called."""
from __future__ import annotations

import atexit
import contextlib
import logging
import signal
import threading

from ..errors import LbganimError
from .forkserver import FORKSERVER_PRELOAD, require_dask

#: Dask settings of the clusters and clients made here. Each shot task runs for many seconds,
#: so Dask's diagnostics need not poll many times a second: with its defaults an idle
#: LocalCluster(2) with its client costs 0.075 CPU-s/s of this 2-core machine (the worker's
#: 10 ms stack sampler of the running task, 20 ms event-loop ticks, 100 ms memory and
#: 500 ms system monitors), 0.018 with these (measured, 20 s idle).
DASK_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.client.scheduler-info-interval": "10s",
    # a local cluster's scheduler gives a worker its next shot when it is free, not one
    # ahead (Dask's default 1.1 rounds up to two tasks per one-thread worker): the order
    # of the shots by their work (render_jobs) is then the order they are taken in
    "distributed.scheduler.worker-saturation": 1.0,
    # no MALLOC_TRIM_THRESHOLD_ in local workers (see _set_threads)
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
}


@contextlib.contextmanager
def connect(*, workers: int | None = None, scheduler: str | None = None, timeout: float = 10.0):
    """A Dask client: a new local cluster of ``workers`` processes, or an existing
    cluster's scheduler at ``scheduler`` (e.g. ``tcp://host:8786``)."""
    require_dask()
    import dask
    import distributed

    cluster = None
    try:
        if scheduler:
            try:
                # a malformed address (unknown scheme, no port) is refused here: a Client
                # that fails in its constructor prints a traceback when it is collected
                distributed.comm.resolve_address(scheduler)
                with dask.config.set(DASK_CONFIG):
                    client = distributed.Client(scheduler, timeout=timeout, set_as_default=False)
            except (OSError, TimeoutError, ValueError, TypeError) as e:
                msg = str(e).strip().splitlines()
                raise LbganimError(f"cannot reach the Dask scheduler at {scheduler}"
                                   f"{': ' + msg[0] if msg else ''}") from None
        else:
            cluster = _local_cluster(workers)
            with dask.config.set(DASK_CONFIG):
                client = distributed.Client(cluster, set_as_default=False)
    except BaseException:
        if cluster is not None:
            cluster.close()
        raise
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _local_cluster(workers: int):
    """A LocalCluster of ``workers`` single-threaded worker processes whose processes never
    see Ctrl-C, started so that Ctrl-C stops this process at once.

    Ctrl-C reaches the terminal's whole process group: the workers must leave it to this
    process, which stops the render and closes the cluster with one line instead of a
    traceback from every worker. So the cluster is started on a thread that blocks SIGINT;
    the threads it creates (the event loop, the process starters) and the processes they
    spawn inherit the blocked mask across exec, while this thread keeps receiving it. A
    Ctrl-C during the start (a few seconds: every worker imports Dask) kills the worker
    processes started so far and raises KeyboardInterrupt here; the starting thread is
    abandoned (a daemon; its logs silenced).
    """
    from multiprocessing import resource_tracker

    import dask
    import distributed
    import psutil

    box: dict = {}

    def start():
        try:
            # one single-threaded worker process per shot in flight; the scheduler's HTTP
            # server on a free port (8787 may be another cluster's: no warning about it). Its
            # processes log nothing below CRITICAL: a failed task reaches the command as its
            # error (one line), and a worker's heartbeat that meets the closed scheduler of a
            # stopped render would add an ERROR and a traceback to the command's one line
            with dask.config.set(DASK_CONFIG | _start_method()):
                box["cluster"] = distributed.LocalCluster(
                    n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                    dashboard_address=":0", silence_logs=logging.CRITICAL)
        except BaseException as e:  # noqa: BLE001 - re-raised on the calling thread
            box["error"] = e

    # multiprocessing starts its resource tracker with SIGINT blocked, then unblocks
    # SIGINT in the calling thread: started here, it leaves the cluster's threads alone
    resource_tracker.ensure_running()
    me = psutil.Process()
    before = {p.pid for p in me.children(recursive=True)}
    known = set(distributed.SpecCluster._instances)
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        thread = threading.Thread(target=start, name="lbganim-cluster-start", daemon=True)
        thread.start()
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
    try:
        while thread.is_alive():
            thread.join(0.05)
    except BaseException:
        logging.getLogger("distributed").setLevel(logging.CRITICAL + 1)
        # the half-started cluster is not closed at exit (Dask would wait for it), and its
        # worker processes, those started so far and any the thread starts yet, are killed
        for c in list(distributed.SpecCluster._instances):
            if c not in known:
                distributed.SpecCluster._instances.discard(c)

        def kill_new():
            for p in me.children(recursive=True):
                if p.pid not in before:
                    with contextlib.suppress(psutil.Error):
                        p.kill()

        kill_new()
        atexit.register(kill_new)
        raise
    if "error" in box:
        raise box["error"]
    return box["cluster"]


def _start_method() -> dict:
    """Dask's setting for how a local cluster's nannies start their workers: forked from a
    forkserver that has imported :data:`FORKSERVER_PRELOAD` (spawned where there is none)."""
    import multiprocessing

    if "forkserver" not in multiprocessing.get_all_start_methods():
        return {}
    from distributed.utils import get_mp_context

    setting = {"distributed.worker.multiprocessing-method": "forkserver"}
    import dask

    with dask.config.set(setting):
        get_mp_context()  # Dask sets its preload once; this one replaces it
    # (no effect once this process's forkserver runs: it keeps what it imported)
    multiprocessing.get_context("forkserver").set_forkserver_preload(FORKSERVER_PRELOAD)
    return setting
