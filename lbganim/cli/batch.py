"""``lbganim video`` with several inputs, ``--workers`` or ``--scheduler``: batches and
shot-parallel rendering (:mod:`lbganim.video.distributed`).

Output names: ``{name}`` in ``-o`` or ``--points-dir`` stands for the input's file name
without extension. With several inputs an ``-o DIR/`` means ``DIR/{name}.mp4`` and
``--points-dir DIR`` means ``DIR/{name}``.
"""
from __future__ import annotations

import copy
import shutil
import sys
import time
from pathlib import Path

from ..errors import LbganimError

#: the most local worker processes --workers starts
MAX_WORKERS = 1024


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


def wanted(args) -> bool:
    """Whether this call is a batch or a parallel render (else the plain sequential one)."""
    named = any("{name}" in str(o) for o in list(args.output) + [args.points_dir or ""])
    return len(args.input) > 1 or args.workers is not None or args.scheduler is not None or named


def _name_of(path: str) -> str:
    p = Path(path.rstrip("/"))
    name = p.stem if p.suffix else p.name
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "input"


def expand(args) -> list[tuple[str, str, list[str], str | None]]:
    """(input, name, outputs, points dir) per input, ``{name}`` filled in."""
    several = len(args.input) > 1
    names = [_name_of(i) for i in args.input]
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise LbganimError(f"several inputs share the name {dup[0]!r}: outputs would collide "
                           "(rename one or render them separately)")
    out = []
    for inp, name in zip(args.input, names):
        outs = []
        for o in args.output:
            o = str(o)
            if several and "{name}" not in o:
                if not o.endswith("/"):
                    raise LbganimError(f"with several inputs, -o must be a folder ending in / or hold "
                                       f"{{name}} (got {o})")
                o = o + "{name}.mp4"
            outs.append(o.replace("{name}", name))
        pdir = args.points_dir
        if pdir is not None:
            pdir = str(pdir)
            if several and "{name}" not in pdir:
                pdir = str(Path(pdir) / "{name}")
            pdir = pdir.replace("{name}", name)
        out.append((inp, name, outs, pdir))
    return out


def prestart(args):
    """Start a local cluster's forkserver now if ``args`` asks for ``--workers N``: it imports
    Dask and lbganim (1.5 s) while this process imports the frame loop and opens the input,
    not after. Call it first (it is idempotent): measured on the 6-shot benchmark clip, the
    forkserver started 0.9 s into the process when called after the frame loop's imports."""
    if args.workers is not None and not args.scheduler and 1 <= args.workers <= MAX_WORKERS:
        from ..video.forkserver import prestart_local_workers

        prestart_local_workers()  # before Dask is imported here: both import at once


def run(args, video) -> int:
    """Run a batch or parallel render; ``video`` is the ``lbganim video`` module."""
    if args.scheduler is not None and not args.scheduler.strip():
        raise LbganimError("--scheduler needs an address such as tcp://host:8786 (got an empty one)")
    if args.workers is not None and args.scheduler:
        raise LbganimError("give --workers N or --scheduler ADDRESS, not both")
    if args.workers is not None and not 1 <= args.workers <= MAX_WORKERS:
        raise LbganimError(f"--workers must be in 1..{MAX_WORKERS} (got {args.workers})")
    if args.workers is not None:
        from ..limits import check_workers

        check_workers(args.workers)  # the cores and the memory of that many processes
    if not 1 <= args.worker_threads <= 256:
        raise LbganimError(f"--worker-threads must be in 1..256 (got {args.worker_threads})")
    if not 0 < args.connect_timeout <= 3600:
        raise LbganimError(f"--connect-timeout must be in (0, 3600] s (got {args.connect_timeout})")
    if not args.output and not args.points_dir:
        raise LbganimError("nothing to write: give -o OUT and/or --points-dir DIR")
    plan = expand(args)
    outs = [o for _, _, os_, _ in plan for o in os_] + [p for *_, p in plan if p]
    if len(set(outs)) != len(outs):
        raise LbganimError("two inputs would write the same output: use {name} in -o / --points-dir")
    parallel = args.workers is not None or bool(args.scheduler)
    if parallel:
        from ..video.forkserver import require_dask

        prestart(args)
        require_dask()  # before any work: a one-line error if the extra is missing
    from . import _common as C

    # every input opened and every output (of every input) checked against every input
    # before anything is written: one input's output must not replace another's input
    planned = [_plan(args, video, *item) for item in plan]
    inputs = [f for pl in planned for f in pl["files"]]
    for pl in planned:
        sp, rp = pl["groups"][1], pl["groups"][3]
        C.check_animation_run(pl["outputs"], pl["pdir"], pl["n_frames"], inputs + pl["extra"],
                              sp, rp, pl["size"], pl["input"], layers=video.layers(pl["groups"]))
    _refuse_feedback(planned, parallel)
    if not parallel:
        return _sequential(args, plan, video)
    jobs = [_job(args, **pl) for pl in planned]
    from ..video.distributed import background_scans, connect, render_jobs

    quiet = args.quiet
    t0 = time.perf_counter()
    try:
        scans = background_scans(jobs)  # while the cluster starts
        with connect(workers=args.workers, scheduler=args.scheduler, timeout=args.connect_timeout) as client:
            n_workers = len(client.scheduler_info(n_workers=-1).get("workers", {}))
            stats = render_jobs(client, jobs, scans=scans, resume=args.resume, threads=args.worker_threads,
                                progress=C.show_progress(args))
    except BaseException:
        # stopped or failed: the work folders (segments, and the points when there is no
        # --points-dir to resume from) go; finished points files in --points-dir stay
        for job in jobs:
            shutil.rmtree(job.work, ignore_errors=True)
        raise
    seconds = time.perf_counter() - t0
    if not quiet:
        for job, st in zip(jobs, stats):
            msg = (f"{job.input}: {st.frames} frames stippled in {st.shots} shot(s)"
                   + (f", {st.resumed} resumed" if st.resumed else "")
                   + (f", {st.skipped_shots} shot(s) already finished" if st.skipped_shots else ""))
            if job.videos:
                msg += "; video " + ", ".join("joined without re-encoding" if c else "encoded from the points"
                                              for c in st.concatenated)
            print(msg)
            where = [o.path for o in job.outputs] + ([job.points_dir] if job.keep_points else [])
            print("written: " + ", ".join(where))
        total = sum(st.frames for st in stats)
        print(f"{total} frames in {seconds:.1f} s on {n_workers} worker(s) "
              f"({total / seconds if seconds > 0 else float('nan'):.1f} frames/s)", file=sys.stderr)
    return 0


def _sequential(args, plan, video) -> int:
    """One input after the other, each exactly as ``lbganim video IN ...`` renders it."""
    for inp, _, outs, pdir in plan:
        one = copy.copy(args)
        one.input, one.output, one.points_dir = [inp], outs, pdir
        video.run(one)
    return 0


def _refuse_feedback(planned, parallel):
    """An input that is a folder or a glob of images is listed when its render starts (in
    a parallel render, when each shot task starts): frames written where that listing
    would find them would be stippled as input frames. Refused before any work."""
    import fnmatch
    import os

    from ..io.frames import IMAGE_EXTENSIONS

    for src in planned:
        spec = str(src["input"])
        folder = os.path.isdir(spec)
        if not folder and not any(c in spec for c in "*?["):
            continue
        for pl in planned:
            if pl is src and not parallel:  # listed before its own first frame is written
                continue
            for o in pl["outputs"]:
                if o.kind == "video":
                    continue
                f = str(o.frame_path(0))
                hit = (os.path.realpath(os.path.dirname(f)) == os.path.realpath(spec)
                       and os.path.splitext(f)[1].lower() in IMAGE_EXTENSIONS) if folder else \
                    fnmatch.fnmatch(os.path.abspath(f), os.path.abspath(spec))
                if hit:
                    raise LbganimError(f"output {o.path} of {pl['input']} would become frames of the "
                                       f"input {spec}: choose another output folder")


def _plan(args, video, inp, name, outs, pdir) -> dict:
    """Open the input (errors before any work): what :func:`_job` needs and what the
    checks before any work compare (the input's files, the other files the run reads)."""
    from ..io.frames import open_source
    from ..video.pipeline import parse_outputs
    from ..io.frames import parse_resize

    outputs = parse_outputs(outs)
    groups = video.resolve_groups(args)
    resize = parse_resize(args.resize)
    with open_source(inp, start=args.start, frames=args.frames, resize=resize) as src:
        fps, size = args.fps or src.fps, tuple(src.size)
        files = list(getattr(src, "files", None) or [inp])
        n_frames = src.n_frames
    return dict(video=video, input=inp, name=name, outputs=outputs, pdir=pdir, groups=groups,
                resize=resize, fps=fps, size=size, files=files, n_frames=n_frames,
                extra=[groups[1].size_map, args.config])


def _job(args, *, video, input, name, outputs, pdir, groups, resize, fps, size, **_):
    """Prepare an input's points folder like a sequential render does, write its configs."""
    from ..video.distributed import Job
    from ..io.atomic import write_text

    inp = input
    config = video.config_text(args, inp, fps, groups)
    base = Path(pdir) if pdir else Path(outputs[0].path.rstrip("/")).parent
    work = base / f".lbganim-{name}.work" if not pdir else Path(pdir) / ".work"
    points = Path(pdir) if pdir else work / "points"
    if args.resume:
        if pdir is None:
            raise LbganimError("--resume needs --points-dir (the finished frames live there)")
        saved = points / "config.toml"
        if saved.exists() and saved.read_text() != config:
            raise LbganimError(f"cannot resume: the parameters differ from those in {saved}")
    else:
        shutil.rmtree(work, ignore_errors=True)
        if points.exists():
            # a new render replaces an older one's points files (as a sequential render does)
            for old in points.glob("frame_*.npz"):
                old.unlink()
    points.mkdir(parents=True, exist_ok=True)
    if pdir:
        write_text(points / "config.toml", config)
    for o in outputs:
        if o.kind == "video":
            p = Path(o.path)
            write_text(p.with_name(p.stem + ".config.toml"), config)
    return Job(name=name, input=inp, start=args.start, frames=args.frames, resize=resize, fps=fps,
               size=size, outputs=tuple(outputs), points_dir=str(points), keep_points=pdir is not None,
               work=str(work), config_text=config, params=tuple(groups))
