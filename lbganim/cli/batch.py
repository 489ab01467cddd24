"""``lbganim video`` with several inputs, ``--workers`` or ``--scheduler``: the flags of
batches and shot-parallel rendering (:mod:`lbganim.video.parallel`) and its summary.

Output names: ``{name}`` in ``-o`` or ``--points-dir`` stands for the input's file name
without extension. With several inputs an ``-o DIR/`` means ``DIR/{name}.mp4`` and
``--points-dir DIR`` means ``DIR/{name}``.
"""
from __future__ import annotations

import sys

from ..video.job import MAX_WORKERS


def add_args(p):
    g = p.add_argument_group(
        "parallel rendering (needs pip install 'lbganim[distributed]')",
        "Shots (the frames between scene cuts) are independent: each one is a Dask task, the "
        "result is the same as a sequential render's. Inputs, outputs and --points-dir must be "
        "on a folder every worker sees under the same path.")
    g.add_argument("--workers", type=int, metavar="N",
                   help="start a local Dask cluster of N worker processes (one shot each at a time)")
    g.add_argument("--scheduler", metavar="ADDRESS",
                   help="use a running Dask cluster (tcp://host:8786, see 'dask scheduler')")
    g.add_argument("--worker-threads", type=int, default=1, metavar="T",
                   help="numba/OpenCV threads of each shot task")
    g.add_argument("--connect-timeout", type=float, default=10.0, metavar="S",
                   help="seconds to wait for --scheduler")


def prestart(args):
    """Start a local cluster's forkserver now if ``args`` asks for ``--workers N``: it imports
    Dask and lbganim (1.5 s) while this process imports the frame loop and opens the input,
    not after. Call it first (it is idempotent): measured on the 6-shot benchmark clip, the
    forkserver started 0.9 s into the process when called after the frame loop's imports."""
    if args.workers is not None and not args.scheduler and 1 <= args.workers <= MAX_WORKERS:
        from ..video.forkserver import prestart_local_workers

        prestart_local_workers()  # before Dask is imported here: both import at once


def report(result, quiet: bool) -> None:
    """The summary of a parallel render (:class:`lbganim.video.parallel.ParallelResult`)."""
    if quiet:
        return
    for job, st in zip(result.jobs, result.stats):
        msg = (f"{job.input}: {st.frames} frames stippled in {st.shots} shot(s)"
               + (f", {st.resumed} resumed" if st.resumed else "")
               + (f", {st.skipped_shots} shot(s) already finished" if st.skipped_shots else ""))
        if job.videos:
            msg += "; video " + ", ".join("joined without re-encoding" if c else "encoded from the points"
                                          for c in st.concatenated)
        print(msg)
        where = [o.path for o in job.outputs] + ([job.points_dir] if job.keep_points else [])
        print("written: " + ", ".join(where))
    total = sum(st.frames for st in result.stats)
    seconds = result.seconds
    print(f"{total} frames in {seconds:.1f} s on {result.n_workers} worker(s) "
          f"({total / seconds if seconds > 0 else float('nan'):.1f} frames/s)", file=sys.stderr)
