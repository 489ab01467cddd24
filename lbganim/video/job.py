"""The render job: a video render's arguments as one checked record, and its run.

The public entry point, the one the command line and any other front end call::

    from lbganim.cli.video import job_from_args   # the arguments' own home
    from lbganim.video.job import run_job

    (job,) = job_from_args(["clip.mp4", "-o", "out.mp4", "--size", "3", "-q"])
    stats = run_job(job, progress=False, on_frame=lambda n: print("frame", n),
                    cancel=lambda: False)

``job_from_args`` takes the arguments of ``lbganim video`` (without the command name) and
returns one :class:`RenderJob` per input from :func:`jobs_from_namespace`, every check done:
a bad argument is an :class:`~lbganim.errors.LbganimError` before any work. :func:`run_job` renders one job in
this process (:func:`lbganim.video.pipeline.render_animation`) and returns its
:class:`~lbganim.video.pipeline.RenderStats`; ``on_frame(n)`` is called with each finished
frame's number, and a true ``cancel()`` stops the render between two frames with
:class:`~lbganim.video.pipeline.Cancelled` (what a stop leaves is what a Ctrl-C leaves: see
the outputs page of the docs). :func:`run_jobs` runs several, in turn or on a Dask cluster
(:mod:`lbganim.video.parallel`) as the jobs' :class:`Parallel` settings say.

A job carries its parameter groups by name (:class:`Groups`), its outputs, its points
folder, and whether it resumes or replaces an earlier render's frames.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

from ..errors import LbganimError

#: frame counts beyond this are typos (ffmpeg takes 32-bit counts; 10 years at 60 fps fit)
MAX_FRAMES = 2**31 - 1
#: the most local worker processes --workers starts
MAX_WORKERS = 1024


class Groups(NamedTuple):
    """A render's parameter groups by name; ``colour`` only for colour inks (None: black,
    so black renders keep their configs)."""

    animate: object
    stipple: object
    density: object
    render: object
    colour: object = None

    def present(self) -> list:
        """The groups a config file holds, in its order."""
        return [g for g in self if g is not None]

    @property
    def layers(self) -> int:
        """How many inks are stippled (1: black)."""
        return len(self.colour.inks()) if self.colour is not None else 1


@dataclass(frozen=True)
class Parallel:
    """Where a render runs: here (neither set), a local cluster of ``workers`` processes or
    the cluster at ``scheduler``."""

    workers: int | None = None
    scheduler: str | None = None
    worker_threads: int = 1
    connect_timeout: float = 10.0

    @property
    def enabled(self) -> bool:
        return self.workers is not None or bool(self.scheduler)


@dataclass(frozen=True)
class RenderJob:
    """One input's render, checked: what to read, what to write, with which parameters."""

    input: str  # a video, an image folder, a glob or an image
    name: str  # the input's name without extension ({name} in output names)
    outputs: tuple  # lbganim.video.pipeline.Output
    points_dir: str | None
    groups: Groups
    start: int = 0
    frames: int | None = None
    resize: str | None = None  # "0.5" or "640x360"
    fps: float | None = None  # None: the input's
    resume: bool = False
    replace: bool = False
    parallel: Parallel = field(default_factory=Parallel)
    config_file: str | None = None  # a --config preset read (an input of the run)

    def config_text(self, fps) -> str:
        """The TOML saved beside the outputs (compared by ``--resume``)."""
        from .. import params as P

        source = (f"lbganim video {self.input} start={self.start} frames={self.frames} "
                  f"resize={self.resize} fps={fps}")
        return P.to_toml(self.groups.present(), header=source)


# -- from the command line --------------------------------------------------------------------

def jobs_from_namespace(args) -> list[RenderJob]:
    """The one place where ``lbganim video``'s parsed arguments become checked jobs."""
    from ..io.ffmpeg import check_fps
    from .pipeline import parse_outputs

    if not args.output and not args.points_dir:
        raise LbganimError("nothing to write: give -o OUT and/or --points-dir DIR")
    if args.frames is not None and not 0 < args.frames <= MAX_FRAMES:
        raise LbganimError(f"--frames must be in 1..{MAX_FRAMES} (got {args.frames})")
    if not 0 <= args.start <= MAX_FRAMES:
        raise LbganimError(f"--start must be in 0..{MAX_FRAMES} (got {args.start})")
    if args.fps is not None:
        check_fps(args.fps, "--fps")
    groups = resolve_groups(args)
    if groups.colour is not None and groups.density.invert:
        raise LbganimError("--invert does not apply to colour stippling (inks darken white paper)")
    parallel = _parallel(args)
    if args.resume and args.replace:
        raise LbganimError("give --resume or --replace, not both")
    plan = expand(args.input, [str(o) for o in args.output], args.points_dir)
    if len(plan) > 1:
        outs = [o for _, _, os_, _ in plan for o in os_] + [p for *_, p in plan if p]
        if len(set(outs)) != len(outs):
            raise LbganimError("two inputs would write the same output: use {name} in -o / --points-dir")
    return [RenderJob(input=inp, name=name, outputs=tuple(parse_outputs(outs)), points_dir=pdir,
                      groups=groups, start=args.start, frames=args.frames, resize=args.resize,
                      fps=args.fps, resume=args.resume, replace=args.replace, parallel=parallel,
                      config_file=args.config)
            for inp, name, outs, pdir in plan]


def resolve_groups(args) -> Groups:
    """The parameter groups: defaults < config file < flags; the colour group checked."""
    from .. import params as P
    from ..colour import ColourParams

    ap, sp, dp, rp, cp = P.from_namespace(args, P.AnimateParams, P.StippleParams, P.DensityParams,
                                          P.RenderParams, ColourParams)
    if cp.is_colour and cp.multiclass:
        raise LbganimError("multiclass relaxation is for still images (lbganim image): a colour "
                           "video keeps every ink's dots on the flow")
    return Groups(ap, sp, dp, rp, cp if cp.is_colour else None)


def _parallel(args) -> Parallel:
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
    return Parallel(args.workers, args.scheduler, args.worker_threads, args.connect_timeout)


def _name_of(path: str) -> str:
    p = Path(path.rstrip("/"))
    name = p.stem if p.suffix else p.name
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "input"


def expand(inputs, outputs, points_dir) -> list[tuple[str, str, list[str], str | None]]:
    """(input, name, outputs, points dir) per input, ``{name}`` filled in. With several
    inputs an ``-o DIR/`` means ``DIR/{name}.mp4`` and ``--points-dir DIR`` ``DIR/{name}``."""
    several = len(inputs) > 1
    names = [_name_of(i) for i in inputs]
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise LbganimError(f"several inputs share the name {dup[0]!r}: outputs would collide "
                           "(rename one or render them separately)")
    out = []
    for inp, name in zip(inputs, names):
        outs = []
        for o in outputs:
            if several and "{name}" not in o:
                if not o.endswith("/"):
                    raise LbganimError(f"with several inputs, -o must be a folder ending in / or hold "
                                       f"{{name}} (got {o})")
                o = o + "{name}.mp4"
            outs.append(o.replace("{name}", name))
        pdir = points_dir
        if pdir is not None:
            pdir = str(pdir)
            if several and "{name}" not in pdir:
                pdir = str(Path(pdir) / "{name}")
            pdir = pdir.replace("{name}", name)
        out.append((inp, name, outs, pdir))
    return out


# -- running ----------------------------------------------------------------------------------

def open_job(job: RenderJob):
    """The job's opened source (its frames: start, count, resize applied)."""
    from ..io.frames import open_source, parse_resize

    return open_source(job.input, start=job.start, frames=job.frames, resize=parse_resize(job.resize))


def check_job(job: RenderJob, source, inputs=()) -> None:
    """Before any work: every file the job writes against every file it reads (its input's
    files, the size map, the preset and ``inputs``), writable, not colliding; memory, dots."""
    from ..io.checks import check_animation_run

    files = getattr(source, "files", None) or [job.input]
    check_animation_run(list(job.outputs), job.points_dir, source.n_frames,
                          [*files, *inputs, job.groups.stipple.size_map, job.config_file],
                          job.groups.stipple, job.groups.render, source.size, job.input,
                          layers=job.groups.layers)


def run_job(job: RenderJob, *, progress=False, on_frame=None, cancel=None, warn=None):
    """Render ``job`` here, frame after frame; returns its RenderStats. ``warn(msg)`` gets
    the source's warnings (a truncated video) and the gamut warning of colour inks."""
    from ..flow import make_flow
    from ..warmup import warmup
    from .pipeline import make_animator, render_animation

    warn = warn or (lambda msg: None)
    source = open_job(job)
    with source:
        check_job(job, source)
        ap = job.groups.animate
        flow = make_flow(ap.flow, scale=ap.flow_scale)
        flow.check_size(*source.size)  # before frame 0 is stippled, not after
        fps = job.fps or source.fps
        animator = make_animator(job.groups, flow)
        warmup()
        frames = _warn_gamut(source, animator, warn) if job.groups.colour is not None else source
        stats = render_animation(
            frames, animator, list(job.outputs), fps=fps, size=source.size, points_dir=job.points_dir,
            resume=job.resume, replace=job.replace, render=job.groups.render,
            config_text=job.config_text(fps), total=source.n_frames, progress=progress,
            on_frame=on_frame, cancel=cancel)
        if source.truncated:
            warn(f"{source.warning or 'the video is truncated'}; rendered the "
                 f"{stats.frames + stats.resumed} frames it has")
        elif source.warning:
            warn(source.warning)
    return stats


def run_jobs(jobs, *, progress=False, warn=None, report=None):
    """Run every job: in turn here, or on the cluster their :class:`Parallel` names.

    Several jobs are all opened and checked (each one's outputs against every one's
    inputs) before any work. ``report(job, stats)`` is called after each job in turn;
    returns what :func:`lbganim.video.parallel.render_parallel` returns for a parallel
    render, else the list of RenderStats.
    """
    from . import parallel as PR

    jobs = list(jobs)
    if len(jobs) > 1 or jobs[0].parallel.enabled:
        planned = PR.plan_all(jobs)
        if jobs[0].parallel.enabled:
            return PR.render_parallel(jobs, planned, progress=progress)
    out = []
    for job in jobs:
        st = run_job(job, progress=progress, warn=warn)
        if report is not None:
            report(job, st)
        out.append(st)
    return out


def _warn_gamut(source, animator, warn):
    """The source's frames, after a warning if the inks cannot reproduce the first one."""
    import itertools

    from ..colour import gamut_warning

    frames = iter(source)
    try:
        first = next(frames)
    except StopIteration:
        return iter(())
    msg = gamut_warning(first[1], animator.cp, animator.table)
    if msg:
        warn(f"{msg} (first frame)")
    return itertools.chain([first], frames)
