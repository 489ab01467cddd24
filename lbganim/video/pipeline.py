"""From frames to files: drives an :class:`~lbganim.video.animate.Animator` and the sinks.

Shared by ``lbganim video`` (through :mod:`lbganim.video.job`) and ``lbganim mandelbrot``.
Outputs:

* ``*.mp4 *.m4v *.mov *.mkv`` (H.264, yuv420p) and ``*.gif``, and the ``NAME.config.toml``
  beside them: written to temporary files and committed together when the render finishes
  (:class:`lbganim.io.transaction.Transaction`); a stop or an error leaves the old ones;
* a PNG or SVG sequence: a path with ``%06d`` or ``{frame}`` in its name, or a directory
  path ending in ``/`` (PNG); every frame is written atomically when it is finished;
* ``points_dir``: one points file per frame (``frame_000000.npz``, :mod:`lbganim.io.points`).

Folders of frames carry a run marker and are refused when they hold another run's frames,
unless replaced or resumed (:func:`lbganim.io.transaction.claim_folders`). With
``points_dir`` a render survives interruption: ``resume=True`` re-encodes the finished
frames from their points files (rendering is deterministic) and continues from the last
one with the saved state, giving the same result as an uninterrupted run.

The frame loop (:class:`_FrameLoop`) has one job per part: the resume point
(:func:`_resume_point`), the folders and single-file outputs (:func:`render_animation`),
one frame's points and density files (``frame``), the outputs (:class:`FrameWriter`), the
cleanup of a stopped frame (``remove_temporaries``).
"""
from __future__ import annotations

import functools
import queue
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import LbganimError
from ..io.atomic import write_text
from ..io.patterns import sidecar
from ..io.points import load_points, save_points
from ..io.worker import Behind
from ..render import raster, svg

VIDEO_EXT = (".mp4", ".m4v", ".mov", ".mkv", ".gif")
#: libx264 settings of video outputs, chosen by measurement on dense 1280x720 dot frames
#: (2 cores; CPU time of the encoder per frame, file size, PSNR against the frames):
#: veryfast 1.0x CPU, 1.0x size, 31.9 dB; superfast 0.61x, 0.79x, 27.5 dB; ultrafast
#: 0.34x, 1.8x, 32.6 dB at crf 18. The encoder competes with the stippler for the cores,
#: so ultrafast: the same sharpness for a third of the CPU, in larger files.
ENCODER = dict(preset="ultrafast", crf=18)
#: frames decoded, converted to density and given their flow ahead of the stippler
PREFETCH = 2
POINTS_NAME = "frame_{:06d}.npz"


#: outputs that are one file each, committed together at the end of a run
SINGLE_FILES = ("video", "still")


@dataclass
class Output:
    kind: str  # "video", "png", "svg" (sequences), "still" (one PNG file: a one-frame render)
    path: str

    def frame_path(self, index: int) -> Path:
        from ..io.patterns import FramePattern  # the one output-pattern parser

        return FramePattern.parse(self.path).path(index)


def parse_outputs(paths, *, frames: int | None = None) -> list[Output]:
    """Classify -o arguments; an unknown kind is an error before any work is done.

    A plain ``.png`` file (no frame field) is one picture: allowed when the render has
    ``frames == 1`` (a single Mandelbrot view), committed like a video."""
    from ..io.patterns import FramePattern, has_field

    out = []
    for p in paths:
        p = str(p)
        ext = Path(p).suffix.lower()
        if p.endswith("/"):
            out.append(Output("png", p))
        elif has_field(p) and ext in (".png", ".svg"):
            FramePattern.parse(p)  # one field, none in the folder: checked before any work
            out.append(Output(ext[1:], p))
        elif ext in VIDEO_EXT:
            out.append(Output("video", p))
        elif ext == ".png" and frames == 1:
            out.append(Output("still", p))
        elif ext == ".png" and frames is not None:
            raise LbganimError(f"cannot write {p}: a single PNG holds one frame, the render has "
                               f"{frames} (give a sequence pattern: frames/%06d.png)")
        else:
            raise LbganimError(
                f"cannot write {p}: use a video (.mp4 .m4v .mov .mkv .gif), a PNG/SVG sequence "
                f"pattern (frames/%06d.png, svg/{{frame:06d}}.svg) or a directory ending in /")
    return out


@dataclass
class RenderStats:
    frames: int = 0
    resumed: int = 0
    cuts: int = 0
    seconds: float = 0.0
    timings: dict = field(default_factory=dict)
    points: list = field(default_factory=list)

    def add(self, t: dict):
        for k, v in t.items():
            self.timings[k] = self.timings.get(k, 0.0) + v


def finished_frames(points_dir: Path, first: int = 0) -> int:
    """How many consecutive points files (from frame ``first``) a previous run left."""
    k = 0
    while (points_dir / POINTS_NAME.format(first + k)).exists():
        k += 1
    return k


class _Ahead:
    """Iterate ``items`` on a worker thread, up to ``depth`` items ahead of the caller.

    Decoding, density and optical flow release the GIL (ffmpeg pipe reads, OpenCV), so
    they overlap the stippler's serial Python parts and the encoder's waits. ``close()``
    stops the worker and waits for it, so the source can be closed after it.
    """

    _END = object()

    def __init__(self, items, depth: int):
        self._items = items
        self._queue: queue.Queue = queue.Queue(maxsize=depth)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="lbganim-prefetch", daemon=True)
        self._thread.start()

    def _put(self, item) -> bool:
        while not self._stop.is_set():
            try:
                self._queue.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def _run(self):
        try:
            for item in self._items:
                if not self._put(("item", item)):
                    return
            self._put(("end", None))
        except BaseException as exc:  # noqa: BLE001 - re-raised in the caller's thread
            self._put(("error", exc))

    def __iter__(self):
        return self

    def __next__(self):
        kind, value = self._queue.get()
        if kind == "item":
            return value
        if kind == "error":
            raise value
        raise StopIteration

    def close(self):
        self._stop.set()
        self._thread.join()


def render_animation(frames, animator, outputs, *, fps, size, points_dir=None, resume=False,
                     render=None, config_text=None, total=None, progress=False,
                     label="frames", first=0, on_frame=None, prefetch: int = PREFETCH,
                     density_out=None, before_write=None, replace=False, own_folders=True,
                     cancel=None) -> RenderStats:
    """Stipple ``frames`` and write every output.

    Parameters
    ----------
    frames : iterable of (index, frame); the animator turns a frame into its darkness
        (an RGB/grey picture by its DensityParams, or by its own ``darkness``).
    animator : :class:`~lbganim.video.animate.Animator`, or :class:`lbganim.colour.ColourAnimator`
        (one per ink, one flow): its frames' dots carry an ``ink`` array and the outputs
        are drawn in its inks (:func:`drawing`).
    outputs : list of :class:`Output`
    fps : float; size : (W, H) of the frames.
    render : RenderParams for the raster and SVG outputs.
    config_text : TOML saved beside the outputs (and compared on resume).
    first : number of the first frame: a shot of a longer render (lbganim.video.distributed)
        writes its frames' points files and sequence files from there (with ``resume``,
        continuing after its own finished frames); its video outputs hold its frames only.
    on_frame : called with each finished frame's number (progress across processes).
    before_write : called with each stippled frame's number before its files are written
        (a shot task checks there that its render still wants it; it raises if not).
    prefetch : frames prepared ahead on a worker thread (0: in turn, on this thread).
    density_out : a PNG sequence pattern (``dir/%06d.png``): each frame's density as a grey
        image (black = full ink), the picture the dots are fitted to.
    replace : folders of frames (sequences, ``points_dir``, ``density_out``) that hold
        another run's frames are emptied of them first; without it (and without ``resume``)
        such a folder is refused before any work (:func:`lbganim.io.transaction.claim_folders`).
    own_folders : False for a shot of a parallel render: the render that runs it has claimed
        the folders and marks them finished.
    cancel : called before each frame; a true answer stops the render (:class:`Cancelled`).

    Every video and the config beside it are committed together when the render ends
    well (:class:`lbganim.io.transaction.Transaction`); an error or a stop leaves them as
    they were, and the folders of frames keep their finished frames, marked unfinished.
    """
    from ..io.transaction import Transaction
    from ..params import RenderParams

    rp = render or RenderParams()
    dens = density_output(density_out)
    pdir = Path(points_dir) if points_dir else None
    done = _resume_point(pdir, outputs, first, config_text) if resume else 0
    folders = frame_folders(pdir, outputs, dens)
    if own_folders:
        from ..io.transaction import claim_folders

        claim_folders(folders, resume=resume, replace=replace, config_text=config_text)
    if pdir is not None:
        pdir.mkdir(parents=True, exist_ok=True)
        if config_text is not None and own_folders:
            write_text(pdir / "config.toml", config_text)
    videos = [o.path for o in outputs if o.kind in SINGLE_FILES]
    sidecars = list(dict.fromkeys(sidecar(v) for v in videos)) if config_text is not None else []
    with Transaction(videos + sidecars):  # the configs after the videos they describe
        stats = _FrameLoop(frames, animator, outputs, dens, pdir, rp, size=size, fps=fps, done=done,
                           first=first, before_write=before_write, on_frame=on_frame,
                           cancel=cancel).run(progress=progress, total=total, label=label,
                                              prefetch=prefetch)
        for c in sidecars:
            write_text(c, config_text)
    if own_folders:
        from ..io.transaction import finish_folders

        finish_folders([f for f, _, _ in folders], config_text)
    return stats


class Cancelled(LbganimError):
    """A render stopped because its ``cancel`` callback asked for it."""


def frame_folders(pdir, outputs, dens=None) -> list:
    """(folder, match, what) of every folder of frames a render writes: the sequences, the
    density sequence, the points folder (for :func:`lbganim.io.transaction.claim_folders`)."""
    import re

    from ..io.patterns import FramePattern

    out = []
    for o in list(outputs) + ([dens] if dens is not None else []):
        if o.kind not in SINGLE_FILES:
            pat = FramePattern.parse(o.path)
            out.append((pat.folder, pat.matches, o.path))
    if pdir is not None:
        out.append((Path(pdir), re.compile(r"frame_\d+\.npz").fullmatch, f"--points-dir {pdir}"))
    return out


class _FrameLoop:
    """The frame loop of one render: each frame stippled (or, before ``done``, re-read from
    its points file), its points file, density and output files written; on an error or a
    stop, the frame under way leaves nothing behind."""

    def __init__(self, frames, animator, outputs, dens, pdir, rp, *, size, fps, done, first,
                 before_write, on_frame, cancel):
        self.frames, self.animator, self.dens, self.pdir = frames, animator, dens, pdir
        self.size, self.done, self.first = size, done, first
        self.before_write, self.on_frame, self.cancel = before_write, on_frame, cancel
        self.writer = FrameWriter(outputs, animator, fps=fps, size=size, render=rp, done=done)
        self.stats = RenderStats()
        #: the points files, written on a thread of their own (None: no points folder)
        self.points_writer = Behind(2, "lbganim-points") if pdir is not None else None

    def run(self, *, progress, total, label, prefetch) -> RenderStats:
        stats = self.stats
        bar = None
        ahead = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=total, unit="frame", desc=label, dynamic_ncols=True)
        t_start = time.perf_counter()
        from .animate import prepare_frames

        n_started = None
        try:
            # density and flow depend on the frames alone, so they are computed ahead
            frames = prepare_frames(self.frames, self.animator)
            ahead = _Ahead(frames, prefetch) if prefetch > 0 else None
            frames = ahead if ahead is not None else frames
            while True:
                if self.cancel is not None and self.cancel():
                    raise Cancelled("the render was cancelled")
                t0 = time.perf_counter()
                try:
                    index, frame = next(frames)
                except StopIteration:
                    break
                # decoding or fractal, density, flow (with prefetch: the wait for them)
                stats.add({"source": time.perf_counter() - t0})
                n = n_started = self.first + stats.frames + stats.resumed
                dots, cut = self.frame(n, index, frame)
                t0 = time.perf_counter()
                stats.points.append(len(dots["xy"]))
                self.writer.write(n, dots)
                stats.add({"render+encode": time.perf_counter() - t0})
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix_str(f"dots {len(dots['xy'])}" + ("  cut" if cut else ""))
                if self.on_frame is not None:
                    self.on_frame(n)
            if self.points_writer is not None:
                self.points_writer.close()  # every points file written (or its error raised)
            t0 = time.perf_counter()
            self.writer.close()
            stats.add({"render+encode": time.perf_counter() - t0})
        except BaseException:
            self.writer.abort()
            if self.points_writer is not None:
                self.points_writer.close(quiet=True)  # the files under way finish (atomically)
            if n_started is not None:
                self.remove_temporaries(n_started)
            raise
        finally:
            if ahead is not None:
                ahead.close()
            if bar is not None:
                bar.close()
        stats.seconds = time.perf_counter() - t_start
        if stats.frames + stats.resumed == 0:
            raise LbganimError("the source gave no frames")
        return stats

    def frame(self, n, index, frame):
        """Frame ``n``'s dots and whether it is a cut; its points and density files written."""
        stats, pdir, dens, animator = self.stats, self.pdir, self.dens, self.animator
        w, h = self.size
        if dens is not None and not (n < self.done and dens.frame_path(n).exists()):
            # black = full ink: 1 - density, quantised
            _write_png(dens.frame_path(n), np.rint((1.0 - frame.rho) * 255.0).astype(np.uint8))
        if n < self.done:
            # finished by an earlier run: re-encode from its points file
            dots = load_points(pdir / POINTS_NAME.format(n))
            if n == self.done - 1:
                animator.restore(dots, frame.grey_u8, w, h)
            stats.resumed += 1
            return dots, False
        fr = animator.frame(index, prepared=frame)
        res = fr.result
        dots = dict(xy=res.xy, diameter=res.diameter, id=res.id, ink=getattr(res, "ink", None))
        stats.frames += 1
        stats.cuts += int(fr.cut)
        stats.add(fr.timings)
        if self.before_write is not None:
            self.before_write(n)
        if pdir is not None:
            # deflating a points file cost a third of a 1280x720 frame's time on this
            # thread; on its own it overlaps the next frame (its arrays are not changed
            # after the frame: copies of the dots, the state's arrays are new each frame)
            self.points_writer.submit(functools.partial(
                save_points, pdir / POINTS_NAME.format(n), np.array(dots["xy"]), np.array(dots["diameter"]),
                np.array(dots["id"]), w, h, frame=n, **animator.state()))
        return dots, fr.cut

    def remove_temporaries(self, n):
        """A stop signal can land inside tempfile.mkstemp, before atomic_path may clean up:
        frame ``n``'s temporaries go here, once nothing writes any more."""
        from ..io.atomic import remove_leftovers

        remove_leftovers([p for p in (self.pdir / POINTS_NAME.format(n) if self.pdir else None,
                                      self.dens.frame_path(n) if self.dens is not None else None)
                          if p is not None] + [o.frame_path(n) for o in self.writer.seqs])


def density_output(density_out) -> Output | None:
    """The --density-out PNG sequence, checked before any work."""
    if density_out is None:
        return None
    dens = parse_outputs([density_out])[0]
    if dens.kind != "png":
        raise LbganimError(f"--density-out {density_out}: give a PNG sequence "
                           f"(dir/%06d.png, dir/{{frame:06d}}.png or a directory ending in /)")
    return dens


def _resume_point(pdir: Path | None, outputs, first: int, config_text) -> int:
    """The first frame a resumed render must stipple (the earlier ones are in ``pdir``),
    after removing what a killed run left half-written."""
    if pdir is None:
        raise LbganimError("--resume needs --points-dir (the finished frames live there)")
    done = first + finished_frames(pdir, first)
    saved = pdir / "config.toml"
    if config_text is not None and done and not saved.exists():
        raise LbganimError(f"cannot resume: {pdir} holds no config.toml, so its frames may "
                           "come from other parameters (start again without --resume)")
    if config_text is not None and saved.exists() and saved.read_text() != config_text:
        raise LbganimError(f"cannot resume: the parameters differ from those in {saved}")
    from ..io.atomic import remove_leftovers

    # what a killed run (SIGKILL, power loss) left half-written: the config, the videos
    # and the frames it was writing (its points file or sequence frames are those of
    # frame `done`, or of `done - 1` when it died after the points file), and nothing of
    # another run's (a parallel render's other shots write into the same folders)
    last = [k for k in (done - 1, done) if k >= first]
    remove_leftovers([pdir / "config.toml"] + [pdir / POINTS_NAME.format(k) for k in last]
                     + [p for o in outputs
                        for p in ([o.path, sidecar(o.path)] if o.kind in SINGLE_FILES
                                  else [o.frame_path(k) for k in last])])
    return done


class FrameWriter:
    """Every output of an animation, fed one frame's dots at a time: video sinks (encoded
    on a background thread), PNG and SVG sequences, drawn in black or a colour animator's
    inks (:func:`drawing`).

    ``done``: frames before it come from an earlier run's points files, and sequence files
    it already wrote are kept.
    """

    def __init__(self, outputs, animator, *, fps, size, render, done: int = 0):
        from ..io.sinks import BackgroundSink, open_sink

        self.w, self.h = size
        self.rp = render
        self.done = done
        from ..styles import make

        self.draw_raster, self.draw_svg = drawing(animator)
        self.style = make(render)  # None: round dots; a line style keeps its tour here
        scaled = (int(round(self.w * render.scale)), int(round(self.h * render.scale)))
        self.sinks = []
        try:
            for o in outputs:
                if o.kind == "video":
                    opts = ENCODER if Path(o.path).suffix.lower() != ".gif" else {}
                    # every frame handed over is a fresh picture that nothing modifies
                    self.sinks.append(BackgroundSink(open_sink(o.path, fps=fps, size=scaled, **opts),
                                                     copy=False))
        except BaseException:
            self.abort()
            raise
        self.seqs = [o for o in outputs if o.kind not in SINGLE_FILES]
        self.stills = [o for o in outputs if o.kind == "still"]
        #: round black dots for one video only: drawn on its encoder thread
        self.later = (len(self.sinks) == 1 and not self.stills and self.style is None
                      and getattr(animator, "inks", None) is None
                      and not any(o.kind == "png" for o in self.seqs))

    def write(self, n: int, dots) -> None:
        """Frame ``n``'s dots (a points-file mapping: ``xy``, ``diameter``, ``ink`` optional)."""
        xy, diameter, ink = dots["xy"], dots["diameter"], dots.get("ink")
        sty = {} if self.style is None else {"style": self.style, "ids": dots.get("id")}
        img = None
        if self.later:
            # one video and nothing else drawn: its frame is drawn on its encoder thread,
            # beside the next frame's stippling (copies: nothing may change them meanwhile)
            self.sinks[0].write_later(functools.partial(
                raster, np.array(xy, np.float64), np.array(diameter, np.float64), self.w, self.h,
                scale=self.rp.scale, dot_scale=self.rp.dot_scale, serial=True))
        elif self.sinks or self.stills or any(o.kind == "png" for o in self.seqs):
            img = self.draw_raster(xy, diameter, ink, self.w, self.h, scale=self.rp.scale,
                                   dot_scale=self.rp.dot_scale, **sty)
            for s in self.sinks:
                s.write(img)
            for o in self.stills:  # staged by the run's transaction, committed at its end
                _write_png(o.path, img)
        for o in self.seqs:
            path = o.frame_path(n)
            if n < self.done and path.exists():
                continue
            if o.kind == "png":
                _write_png(path, img)
            else:
                write_text(path, self.draw_svg(xy, diameter, ink, self.w, self.h,
                                               dot_scale=self.rp.dot_scale, title=f"lbganim frame {n}",
                                               **sty))

    def close(self) -> None:
        for s in self.sinks:
            s.close()

    def abort(self) -> None:
        for s in self.sinks:
            s.abort()


def make_animator(groups, flow):
    """The animator of a render's parameter groups (:class:`lbganim.video.job.Groups`): black
    ink, or with colour inks one :class:`~lbganim.video.animate.Animator` per ink sharing one
    flow (:class:`lbganim.colour.ColourAnimator`)."""
    ap, sp, dp, cp = groups.animate, groups.stipple, groups.density, groups.colour
    if cp is not None and cp.is_colour:
        from ..colour import ColourAnimator

        return ColourAnimator(cp, sp, dp, ap, flow)
    from .animate import Animator

    return Animator(sp, dp, ap, flow)


def drawing(animator):
    """(raster, svg) of a frame's dots ``(xy, diameter, ink, width, height, **options)``:
    black dots (:mod:`lbganim.render`), or a colour animator's own (one with ``inks``,
    :class:`lbganim.colour.ColourAnimator`: each dot in the ink its ``ink`` entry names)."""
    if getattr(animator, "inks", None) is not None:
        return animator.raster, animator.svg
    return (lambda xy, d, ink, w, h, **kw: raster(xy, d, w, h, **kw),
            lambda xy, d, ink, w, h, **kw: svg(xy, d, w, h, **kw))


def _write_png(path, img):
    from ..io.sinks import write_png  # the one PNG writer

    write_png(path, img)


def print_summary(stats: RenderStats, outputs, points_dir, file=None):
    file = file or sys.stdout
    n = stats.frames
    fps = n / stats.seconds if stats.seconds > 0 else float("nan")
    msg = f"{n} frames stippled in {stats.seconds:.1f} s ({fps:.1f} frames/s)"
    if stats.resumed:
        msg += f", {stats.resumed} resumed from points files"
    if stats.cuts:
        msg += f", {stats.cuts} scene cut(s)"
    if stats.points:
        msg += f", {int(np.mean(stats.points))} dots per frame on average"
    print(msg, file=file)
    where = [o.path for o in outputs] + ([str(points_dir)] if points_dir else [])
    print("written: " + ", ".join(where), file=file)
