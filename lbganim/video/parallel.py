"""Render jobs on Dask (:mod:`lbganim.video.distributed`): every input opened and checked
first, its folders claimed and its shot tasks' job prepared, then the shots farmed out.

Outputs and ``--points-dir`` must be on a folder every worker sees under the same path.
"""
from __future__ import annotations

import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import LbganimError


@dataclass
class Planned:
    """A job's opened input, read before any work: what the checks and the shot tasks need."""

    job: object  # RenderJob
    fps: float
    size: tuple
    files: list
    n_frames: int | None


def plan_all(jobs) -> list[Planned]:
    """Open every job's input and check every output of every job against every input
    before anything is written: one input's output must not replace another's input."""
    from .job import check_job, open_job

    planned = []
    for job in jobs:
        with open_job(job) as src:
            planned.append(Planned(job, job.fps or src.fps, tuple(src.size),
                                   list(getattr(src, "files", None) or [job.input]), src.n_frames))
    inputs = [f for pl in planned for f in pl.files]
    for pl in planned:
        check_job(pl.job, _Opened(pl), inputs)
    refuse_feedback(planned, jobs[0].parallel.enabled)
    return planned


class _Opened:
    """What :func:`lbganim.video.job.check_job` reads of an opened source."""

    def __init__(self, pl: Planned):
        self.files, self.n_frames, self.size = pl.files, pl.n_frames, pl.size


def refuse_feedback(planned, parallel: bool):
    """An input that is a folder or a glob of images is listed when its render starts (in
    a parallel render, when each shot task starts): frames written where that listing
    would find them would be stippled as input frames. Refused before any work."""
    import fnmatch

    from ..io.frames import IMAGE_EXTENSIONS

    for src in planned:
        spec = str(src.job.input)
        folder = os.path.isdir(spec)
        if not folder and not any(c in spec for c in "*?["):
            continue
        for pl in planned:
            if pl is src and not parallel:  # listed before its own first frame is written
                continue
            for o in pl.job.outputs:
                if o.kind == "video":
                    continue
                f = str(o.frame_path(0))
                hit = (os.path.realpath(os.path.dirname(f)) == os.path.realpath(spec)
                       and os.path.splitext(f)[1].lower() in IMAGE_EXTENSIONS) if folder else \
                    fnmatch.fnmatch(os.path.abspath(f), os.path.abspath(spec))
                if hit:
                    raise LbganimError(f"output {o.path} of {pl.job.input} would become frames of the "
                                       f"input {spec}: choose another output folder")


def shot_job(pl: Planned):
    """The shot tasks' :class:`~lbganim.video.distributed.Job` of a planned render job: its
    folders claimed as a sequential render claims them, its points folder's config written."""
    from ..io.atomic import write_text
    from ..io.frames import parse_resize
    from ..io.transaction import claim_folders
    from .distributed import Job
    from .pipeline import frame_folders

    job = pl.job
    pdir = job.points_dir
    config = job.config_text(pl.fps)
    base = Path(pdir) if pdir else Path(job.outputs[0].path.rstrip("/")).parent
    work = base / f".lbganim-{job.name}.work" if not pdir else Path(pdir) / ".work"
    points = Path(pdir) if pdir else work / "points"
    if job.resume:
        if pdir is None:
            raise LbganimError("--resume needs --points-dir (the finished frames live there)")
        saved = points / "config.toml"
        if saved.exists() and saved.read_text() != config:
            raise LbganimError(f"cannot resume: the parameters differ from those in {saved}")
    else:
        shutil.rmtree(work, ignore_errors=True)
    # the sequences and the points folder: refused if another run's, replaced if asked
    claim_folders(frame_folders(points if pdir else None, job.outputs), resume=job.resume,
                  replace=job.replace, config_text=config)
    points.mkdir(parents=True, exist_ok=True)
    if pdir:
        write_text(points / "config.toml", config)
    return Job(name=job.name, input=job.input, start=job.start, frames=job.frames,
               resize=parse_resize(job.resize), fps=pl.fps, size=pl.size, outputs=tuple(job.outputs),
               points_dir=str(points), keep_points=pdir is not None, work=str(work),
               config_text=config, params=job.groups)


@dataclass
class ParallelResult:
    jobs: list  # the shot tasks' Jobs
    stats: list  # JobStats per job
    n_workers: int
    seconds: float


def render_parallel(jobs, planned, *, progress=False) -> ParallelResult:
    """Render the planned jobs' shots on the cluster of their Parallel settings. Every video
    and its config beside it are committed together at the end; a stop or an error leaves
    them as they were, and the finished points files in ``--points-dir``."""
    from ..io.atomic import write_text
    from ..io.patterns import sidecar
    from ..io.transaction import Transaction, finish_folders
    from .distributed import background_scans, connect, render_jobs
    from .forkserver import prestart_local_workers, require_dask
    from .pipeline import frame_folders

    par = jobs[0].parallel
    if par.workers is not None and not par.scheduler:
        prestart_local_workers()
    require_dask()  # before any work: a one-line error if the extra is missing
    shot_jobs = [shot_job(pl) for pl in planned]
    videos = [o.path for j in shot_jobs for o in j.videos]
    t0 = time.perf_counter()
    try:
        with Transaction(videos + list(dict.fromkeys(sidecar(v) for v in videos))):
            scans = background_scans(shot_jobs)  # while the cluster starts
            with connect(workers=par.workers, scheduler=par.scheduler, timeout=par.connect_timeout) as client:
                n_workers = len(client.scheduler_info(n_workers=-1).get("workers", {}))
                stats = render_jobs(client, shot_jobs, scans=scans, resume=jobs[0].resume,
                                    threads=par.worker_threads, progress=progress)
            for j in shot_jobs:
                for o in j.videos:
                    write_text(sidecar(o.path), j.config_text)
    except BaseException:
        # stopped or failed: the work folders (segments, and the points when there is no
        # --points-dir to resume from) go; finished points files in --points-dir stay
        for job in shot_jobs:
            shutil.rmtree(job.work, ignore_errors=True)
        raise
    for j in shot_jobs:
        finish_folders([f for f, _, _ in frame_folders(j.points_dir if j.keep_points else None,
                                                       j.outputs)], j.config_text)
    return ParallelResult(shot_jobs, stats, n_workers, time.perf_counter() - t0)
