"""Shot-parallel rendering on Dask distributed: every shot of every input is one task.

Frames inside a shot depend on each other (each starts from the previous frame's dots);
shots do not (a cut re-converges from one point, with ids and randomness derived from the
seed and the shot's first frame, see :mod:`lbganim.video.shots`). So a render is:

1. **scan** (per input, in this process on a thread, while the cluster starts): decode the
   input once and run the cut detector, the same one the sequential frame loop runs
   online, giving the shot list;
2. **render_shot** (one task per shot, the most work first: :func:`shot_cost`): open the
   input at the shot's first frame and run the ordinary frame loop
   (:func:`lbganim.video.pipeline.render_animation`) over the shot. It writes the points files
   and PNG/SVG frames under their final names, exactly what a sequential run writes, and
   one video segment per video output;
3. **assemble** (here, in the calling process): join the segments of each video output
   in order with ffmpeg's concat demuxer without re-encoding (every segment is H.264 from
   the same encoder settings and starts with a key frame); where that is not possible (a
   GIF, or ffmpeg refuses) the frames are rendered again from the points files and encoded
   once, as a sequential run would.

Faults: a shot task always resumes from its own finished points files, so a worker killed
in the middle of a shot loses only that shot's unfinished frames; the scheduler re-runs
the task elsewhere. ``--resume`` skips the shots that are complete. Two runs of one shot
may overlap (the scheduler re-runs the shot of a worker it took for lost while that worker
goes on): their points files are the same, each writes its own video segment, and both
stop writing when the render ends (:func:`check_lease`).

Everything a task reads or writes (inputs, points, segments, outputs) must be on a folder
that every worker sees under the same path. Dask is imported only by :func:`connect` (and
inside tasks, which run in Dask workers).
"""
from __future__ import annotations

import contextlib
import threading
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import LbganimError
from .assemble import assemble, concat_segments, count_frames, encode_from_points  # noqa: F401 - its API
from .cluster import DASK_CONFIG, connect  # noqa: F401 - its API
from .forkserver import FORKSERVER_PRELOAD, prestart_local_workers, require_dask  # noqa: F401
from .pipeline import POINTS_NAME, Output
from .job import Groups
from .shots import Shot, shots_from_cuts

#: Dask event topic on which shot tasks report finished frames
PROGRESS_TOPIC = "lbganim-frame"
SEGMENT_DIR = "segments"
_CONCAT_EXT = (".mp4", ".m4v", ".mov", ".mkv")


@dataclass(frozen=True)
class Job:
    """One input of a render and everything its tasks need (picklable).

    ``points_dir`` is where the points files go: the user's ``--points-dir`` or, without
    one, a folder inside ``work`` that is removed when the render is done. ``work`` holds
    the video segments; it must be visible to every worker.
    """

    name: str
    input: str
    start: int
    frames: int | None
    resize: object
    fps: float
    size: tuple
    outputs: tuple
    points_dir: str
    keep_points: bool
    work: str
    config_text: str
    params: Groups  # the parameter groups by name (a tuple of them is taken in their order)
    token: str = ""  # the render's id (set by render_jobs): its tasks hold its lease

    def __post_init__(self):
        if not isinstance(self.params, Groups):
            object.__setattr__(self, "params", Groups(*self.params))

    @property
    def lease(self) -> Path:
        """The file that exists while this job's render wants its shot tasks' output."""
        return Path(self.work) / f"render-{self.token}.lease"

    @property
    def videos(self) -> list[Output]:
        return [o for o in self.outputs if o.kind == "video"]

    def segment(self, k: int, shot: Shot, attempt: str) -> Path:
        """Segment file of video output ``k`` for ``shot`` written by task run ``attempt``:
        two runs of one shot (a task the scheduler re-ran while the first run went on)
        never write, or clean up, each other's segment."""
        ext = Path(self.videos[k].path).suffix.lower()
        return Path(self.work) / SEGMENT_DIR / f"{k}" / f"shot_{shot.first:06d}-{attempt}{ext}"

    def finished_segment(self, k: int, shot: Shot) -> Path | None:
        """A complete segment of video output ``k`` for ``shot`` (any run's), or None."""
        ext = Path(self.videos[k].path).suffix.lower()
        found = sorted((Path(self.work) / SEGMENT_DIR / f"{k}").glob(f"shot_{shot.first:06d}-*{ext}"))
        return found[0] if found else None

    def segmented(self, k: int) -> bool:
        """Whether video output ``k`` is made of per-shot segments (else from the points)."""
        return Path(self.videos[k].path).suffix.lower() in _CONCAT_EXT


@dataclass
class JobStats:
    """What a render of one job did, for the summary."""

    frames: int = 0
    resumed: int = 0
    shots: int = 0
    skipped_shots: int = 0
    points: int = 0
    concatenated: list = field(default_factory=list)  # per video output: True if joined without re-encoding
    task_seconds: float = 0.0


# --------------------------------------------------------------------------------------------------
# tasks (run in Dask workers)
# --------------------------------------------------------------------------------------------------

#: glibc mallopt parameters, and the values its dynamic thresholds settle at on 64-bit
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
_MMAP_THRESHOLD_MAX = 32 << 20


def _set_threads(threads: int):
    """One shot per core: numba and OpenCV threads of this worker process; and malloc as
    in a plain process.

    A Dask nanny starts its worker with ``MALLOC_TRIM_THRESHOLD_=65536``, which also fixes
    glibc's mmap threshold at 128 KiB: every frame-sized array is then a fresh mmap whose
    pages fault in zeroed, and every free returns them. Measured on a 6-shot 640x360 clip:
    the shot tasks' CPU time 1.6x that of a plain process (a million minor page faults per
    worker, a quarter of the CPU in the kernel). :func:`connect` starts its local workers
    without the variable; a worker of someone else's cluster gets the thresholds glibc's
    dynamic rule settles at instead (they cannot be made dynamic again).
    """
    import os

    import cv2
    import numba

    numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    cv2.setNumThreads(int(threads))
    if "MALLOC_TRIM_THRESHOLD_" in os.environ:
        with contextlib.suppress(OSError, AttributeError):
            import ctypes

            libc = ctypes.CDLL(None)
            libc.mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_MAX)
            libc.mallopt(_M_TRIM_THRESHOLD, 2 * _MMAP_THRESHOLD_MAX)


def scan(job: Job) -> tuple[list[int], int, list[float]]:
    """The input's cut frame numbers and frame count (the sequential loop's decisions), and
    each frame's ink: its darkness mass, which :func:`shot_cost` turns into work."""
    from .animate import Animator
    from ..io.frames import open_source
    from .shots import detect_cuts

    ap, sp, dp = job.params.animate, job.params.stipple, job.params.density
    anim = Animator(sp, dp, ap, flow=None)  # only for its grey conversion (colour's too)
    ink = []

    def greys(src):
        for k, (_, f) in enumerate(src):
            rho, grey = anim.density_of(f)
            ink.append(float(rho.sum(dtype=np.float64)))
            yield k, grey

    with open_source(job.input, start=job.start, frames=job.frames, resize=job.resize) as src:
        cuts, n = detect_cuts(greys(src), ap)
    return cuts, n, ink


#: extra work of a shot's first frame, which converges from one point, in frames of its
#: dots (measured on the benchmark's shots, single-threaded workers: 1.0-1.3 s against
#: 0.21-0.36 s a later frame)
FIRST_FRAME_EXTRA = 3.0
#: work of a frame's pixels (decode, flow, density, drawing) in dots per pixel: 640x360 at
#: about 29k dots, the pixels are about a tenth of a frame's time
PIXEL_WORK = 0.015


def shot_order(job: Job, shots: list[Shot], ink) -> list[tuple[Shot, float]]:
    """(shot, :func:`shot_cost`) pairs, the most work first (LPT): a render cannot end
    before its largest shot does, and the small ones taken last fill in the workers' ends."""
    costs = [shot_cost(job, s, ink) for s in shots]
    return sorted(zip(shots, costs), key=lambda sc: -sc[1])


def shot_cost(job: Job, shot: Shot, ink) -> float:
    """A shot's estimated work, in dot-frames: its frames' dots (ink over one dot's ink,
    the paper's split/remove rule), its first frame's convergence and its pixels. A frame's
    time grows with its dots (measured: 9.7-11.1 ms per thousand dots and frame over the
    benchmark's shots, whose darkness differs 1.6x), so a short dark shot can outweigh a
    long light one."""
    sp = job.params.stipple
    d = sp.size if sp.size_model == "constant" else 0.5 * (sp.size_min + sp.size_max)
    frames = np.asarray(ink[shot.first:shot.end], np.float64)
    dots = np.full(shot.count, float(sp.points)) if sp.points else frames / (np.pi * d * d / 4.0)
    pixels = float(job.size[0]) * float(job.size[1])
    return float(dots.sum() + FIRST_FRAME_EXTRA * dots[0] + PIXEL_WORK * pixels * shot.count)


class Superseded(LbganimError):
    """A shot task whose render no longer wants it (finished, failed or stopped)."""


def check_lease(job: Job, n: int | None = None):
    """Raise :class:`Superseded` unless ``job``'s render still holds its lease.

    Dask may run a task twice at once (it re-runs the shot of a worker it took for lost,
    which may still be running): the render can end while a stale run goes on. Checked
    before anything is written (at the start and before each frame's files), so a stale
    run writes nothing after its render has ended, e.g. over frames a user then deletes
    to render them again with ``--resume``.
    """
    if not job.lease.exists():
        at = "" if n is None else f" before frame {n}"
        raise Superseded(f"{job.input}: shot task stopped{at}: {job.lease} is gone (the render "
                         "ended, or this worker does not see the work folder under that path)")


def render_shot(job: Job, shot: Shot, threads: int = 1) -> dict:
    """Render one shot into its final points/sequence files and its video segments."""
    from ..flow import make_flow
    from ..io.frames import open_source
    from .pipeline import make_animator, render_animation
    from ..warmup import warmup

    check_lease(job)
    _set_threads(threads)
    warmup()
    ap, rp = job.params.animate, job.params.render
    attempt = uuid.uuid4().hex[:12]
    segments = {k: str(job.segment(k, shot, attempt)) for k in range(len(job.videos)) if job.segmented(k)}
    outputs = [Output("video", p) for p in segments.values()]
    outputs += [o for o in job.outputs if o.kind != "video"]
    report = _reporter(job.name)
    t0 = time.perf_counter()
    with open_source(job.input, start=job.start + shot.first, frames=shot.count,
                     resize=job.resize) as src:
        if tuple(src.size) != tuple(job.size):
            raise LbganimError(f"{job.input}: frame size {src.size} at frame {shot.first} differs "
                               f"from {job.size}")
        stats = render_animation(src, make_animator(job.params, make_flow(ap.flow, scale=ap.flow_scale)),
                                 outputs, fps=job.fps, size=job.size, points_dir=job.points_dir,
                                 resume=True, own_folders=False, render=rp, first=shot.first,
                                 on_frame=report,
                                 before_write=lambda n: check_lease(job, n))
    check_lease(job)
    got = stats.frames + stats.resumed
    if got != shot.count or stats.cuts:
        # the scan and this task decode the same frames and run the same detector
        raise LbganimError(f"{job.input}: shot at frame {shot.first} gave {got} of {shot.count} frames "
                           f"and {stats.cuts} cut(s) the scan did not find: is the input changing?")
    return dict(frames=stats.frames, resumed=stats.resumed, points=int(sum(stats.points)),
                seconds=time.perf_counter() - t0, timings=dict(stats.timings), segments=segments)


def _reporter(name: str):
    """on_frame callback that tells the client about each finished frame (None outside Dask)."""
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):
        return None
    return lambda n: worker.log_event(PROGRESS_TOPIC, [name, int(n)])


# --------------------------------------------------------------------------------------------------
# the render
# --------------------------------------------------------------------------------------------------

def shot_finished(job: Job, shot: Shot) -> bool:
    """All of a shot's points files, sequence frames and video segments exist."""
    pdir = Path(job.points_dir)
    for n in range(shot.first, shot.end):
        if not (pdir / POINTS_NAME.format(n)).exists():
            return False
        if any(not o.frame_path(n).exists() for o in job.outputs if o.kind != "video"):
            return False
    return all(job.finished_segment(k, shot) is not None for k in range(len(job.videos)) if job.segmented(k))


def background_scans(jobs: list[Job]) -> dict:
    """Scan ``jobs`` one after the other on a thread of this process, starting now (e.g.
    while a cluster starts: the first shots need not wait for a worker to scan); returns
    job name -> a function that waits for that job's :func:`scan` and returns it or
    raises its error. The thread is a daemon: a render stopped meanwhile does not wait."""
    done = {j.name: threading.Event() for j in jobs}
    box: dict = {}

    def run():
        for j in jobs:
            try:
                box[j.name] = (True, scan(j))
            except BaseException as e:  # noqa: BLE001 - re-raised by the waiter
                box[j.name] = (False, e)
            done[j.name].set()

    threading.Thread(target=run, name="lbganim-scan", daemon=True).start()

    def waiter(name):
        def wait():
            done[name].wait()
            ok, value = box[name]
            if ok:
                return value
            raise value
        return wait

    return {j.name: waiter(j.name) for j in jobs}


def render_jobs(client, jobs: list[Job], *, scans: dict | None = None, resume=False, threads=1,
                progress=False, retries=1) -> list[JobStats]:
    """Render every job's shots on the cluster behind ``client``, then assemble the videos.

    ``scans``: what :func:`background_scans` returned for ``jobs`` (started before the
    cluster, to overlap); by default the scans start here. They run in this process,
    which has opened every input already. ``retries``: re-runs of a task that raised (a
    shared folder's hiccup); a task whose worker died is re-run by the scheduler anyway
    (Dask's ``allowed-failures``).

    Points directories must have been prepared (cleared, or checked for ``resume``) and
    the configs written by the caller.
    """
    from dataclasses import replace

    from distributed import as_completed

    from ..io.atomic import write_text

    token = uuid.uuid4().hex[:8]
    scans = background_scans(jobs) if scans is None else scans
    jobs = [replace(j, token=token) for j in jobs]
    for j in jobs:  # the shot tasks write while their lease exists (check_lease)
        write_text(j.lease, token + "\n")
    stats = {j.name: JobStats() for j in jobs}
    by_name = {j.name: j for j in jobs}
    bar = _Progress(progress)
    client.subscribe_topic(PROGRESS_TOPIC, bar.event)
    try:
        pending = as_completed(loop=client.loop)
        kinds = {}
        shots = {j.name: [] for j in jobs}
        segments = {j.name: {} for j in jobs}  # (video output, shot's first frame) -> file
        for job in jobs:
            cuts, n, ink = _scanned(scans[job.name], job)
            if n == 0:
                raise LbganimError(f"{job.input}: the source gave no frames")
            st = stats[job.name]
            shots[job.name] = shots_from_cuts(cuts, n)
            st.shots = len(shots[job.name])
            bar.add_total(n, st.shots)
            for s, cost in shot_order(job, shots[job.name], ink):
                if resume and shot_finished(job, s):
                    segments[job.name].update({(k, s.first): job.finished_segment(k, s)
                                               for k in range(len(job.videos)) if job.segmented(k)})
                    st.skipped_shots += 1
                    st.resumed += s.count
                    bar.shot_done(job.name, s)
                    continue
                f = client.submit(render_shot, job, s, threads, priority=cost, retries=retries,
                                  pure=False, key=f"lbganim-shot-{job.name}-{s.first}-{token}")
                kinds[f.key] = (job, s)
                pending.add(f)
        for fut in pending:
            job, shot = kinds.pop(fut.key)
            result = _result(fut, job, shot)
            st = stats[job.name]
            st.frames += result["frames"]
            st.resumed += result["resumed"]
            st.points += result["points"]
            st.task_seconds += result["seconds"]
            segments[job.name].update({(int(k), shot.first): Path(p) for k, p in result["segments"].items()})
            bar.shot_done(job.name, shot)
    finally:
        # from here on, a run of a shot task still going (one Dask re-ran) writes nothing
        for j in jobs:
            with contextlib.suppress(OSError):
                j.lease.unlink()
        with contextlib.suppress(Exception):
            client.unsubscribe_topic(PROGRESS_TOPIC)
        bar.close()
    for name, job in by_name.items():
        stats[name].concatenated = assemble(job, shots[name], segments[name])
    return [stats[j.name] for j in jobs]


def _scanned(wait, job):
    try:
        return wait()
    except LbganimError:
        raise
    except Exception as e:  # a failed decode, ...
        msg = str(e).strip().splitlines()
        raise LbganimError(f"{job.input}: scan failed: {type(e).__name__}"
                           f"{': ' + msg[0][:200] if msg else ''}") from None


def _result(fut, job, shot):
    try:
        return fut.result()
    except LbganimError:
        raise
    except Exception as e:  # a worker lost too often (KilledWorker), a failed decode, ...
        msg = str(e).strip().splitlines()
        raise LbganimError(f"{job.input}: shot at frame {shot.first} failed: {type(e).__name__}"
                           f"{': ' + msg[0][:200] if msg else ''}") from None


class _Progress:
    """Frames and shots done across workers (frames from the tasks' events, each counted once)."""

    def __init__(self, enabled: bool):
        self.bar = None
        self.seen = set()
        self.shots = self.shots_done = 0
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=0, unit="frame", desc="frames", dynamic_ncols=True)

    def add_total(self, frames, shots):
        self.shots += shots
        if self.bar is not None:
            self.bar.total += frames
            self._postfix()

    def event(self, event):
        _, (name, n) = event
        self._count(name, n)

    def _count(self, name, n):
        if (name, n) not in self.seen:
            self.seen.add((name, n))
            if self.bar is not None:
                self.bar.update(1)

    def shot_done(self, name, shot):
        self.shots_done += 1
        for n in range(shot.first, shot.end):  # events may trail the result
            self._count(name, n)
        self._postfix()

    def _postfix(self):
        if self.bar is not None:
            self.bar.set_postfix_str(f"shots {self.shots_done}/{self.shots}")

    def close(self):
        if self.bar is not None:
            self.bar.close()
