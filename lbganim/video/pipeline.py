"""From frames to files: drives an :class:`~lbganim.video.animate.Animator` and the sinks.

Shared by ``lbganim video`` and ``lbganim mandelbrot``. Outputs:

* ``*.mp4 *.m4v *.mov *.mkv`` (H.264, yuv420p) and ``*.gif``, written to a temporary file and
  renamed when the render finishes;
* a PNG or SVG sequence: a path with ``%06d`` or ``{frame}`` in its name, or a directory
  path ending in ``/`` (PNG); every frame is written atomically when it is finished;
* ``points_dir``: one points file per frame (``frame_000000.npz``, docs/formats.md).

With ``points_dir`` a render survives interruption: ``resume=True`` re-encodes the
finished frames from their points files (rendering is deterministic) and continues
from the last one with the saved state, giving the same result as an uninterrupted run.
"""
from __future__ import annotations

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


@dataclass
class Output:
    kind: str  # "video", "png", "svg"
    path: str

    def frame_path(self, index: int) -> Path:
        from ..io.patterns import FramePattern  # the one output-pattern parser

        return FramePattern.parse(self.path).path(index)


def parse_outputs(paths) -> list[Output]:
    """Classify -o arguments; an unknown kind is an error before any work is done."""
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
                     density_out=None, before_write=None) -> RenderStats:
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
    """
    from ..params import RenderParams

    rp = render or RenderParams()
    w, h = size
    dens = _density_output(density_out)
    pdir = Path(points_dir) if points_dir else None
    done = _resume_point(pdir, outputs, first, config_text) if resume else 0
    _start_files(pdir, outputs, resume, config_text)
    writer = FrameWriter(outputs, animator, fps=fps, size=size, render=rp, done=done)
    stats = RenderStats()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total, unit="frame", desc=label, dynamic_ncols=True)
    t_start = time.perf_counter()
    from .animate import prepare_frames

    # density and flow depend on the frames alone, so they are computed ahead
    frames = prepare_frames(frames, animator)
    ahead = _Ahead(frames, prefetch) if prefetch > 0 else None
    frames = ahead if ahead is not None else frames
    n_started = None
    try:
        while True:
            t0 = time.perf_counter()
            try:
                index, frame = next(frames)
            except StopIteration:
                break
            # decoding or fractal, density, flow (with prefetch: the wait for them)
            stats.add({"source": time.perf_counter() - t0})
            n = first + stats.frames + stats.resumed
            n_started = n
            if dens is not None and not (n < done and dens.frame_path(n).exists()):
                # black = full ink: 1 - density, quantised
                _write_png(dens.frame_path(n), np.rint((1.0 - frame.rho) * 255.0).astype(np.uint8))
            if n < done:
                # finished by an earlier run: re-encode from its points file
                dots = load_points(pdir / POINTS_NAME.format(n))
                if n == done - 1:
                    animator.restore(dots, frame.grey_u8, w, h)
                stats.resumed += 1
                cut = False
            else:
                fr = animator.frame(index, prepared=frame)
                res = fr.result
                dots = dict(xy=res.xy, diameter=res.diameter, id=res.id, ink=getattr(res, "ink", None))
                stats.frames += 1
                stats.cuts += int(fr.cut)
                stats.add(fr.timings)
                cut = fr.cut
                if before_write is not None:
                    before_write(n)
                if pdir is not None:
                    save_points(pdir / POINTS_NAME.format(n), dots["xy"], dots["diameter"], dots["id"],
                                w, h, frame=n, **animator.state())
            t0 = time.perf_counter()
            stats.points.append(len(dots["xy"]))
            writer.write(n, dots)
            stats.add({"render+encode": time.perf_counter() - t0})
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(f"dots {len(dots['xy'])}" + ("  cut" if cut else ""))
            if on_frame is not None:
                on_frame(n)
        t0 = time.perf_counter()
        writer.close()
        stats.add({"render+encode": time.perf_counter() - t0})
    except BaseException:
        writer.abort()
        if n_started is not None:
            # a stop signal can land inside tempfile.mkstemp, before atomic_path may clean up:
            # this frame's temporaries go here, once nothing writes any more
            from ..io.atomic import remove_leftovers

            remove_leftovers([p for p in (pdir / POINTS_NAME.format(n_started) if pdir else None,
                                          dens.frame_path(n_started) if dens is not None else None)
                              if p is not None] + [o.frame_path(n_started) for o in writer.seqs])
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


def _density_output(density_out) -> Output | None:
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
                        for p in ([o.path, sidecar(o.path)] if o.kind == "video"
                                  else [o.frame_path(k) for k in last])])
    return done


def _start_files(pdir: Path | None, outputs, resume: bool, config_text) -> None:
    """The points folder (a new render empties it, so it never mixes two renders) and the
    configs saved beside the points and the videos."""
    if pdir is not None:
        pdir.mkdir(parents=True, exist_ok=True)
        if not resume:
            for old in pdir.glob("frame_*.npz"):
                old.unlink()
        if config_text is not None:
            write_text(pdir / "config.toml", config_text)
    for o in outputs:
        if o.kind == "video" and config_text is not None:
            write_text(sidecar(o.path), config_text)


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
        self.draw_raster, self.draw_svg = drawing(animator)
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
        self.seqs = [o for o in outputs if o.kind != "video"]

    def write(self, n: int, dots) -> None:
        """Frame ``n``'s dots (a points-file mapping: ``xy``, ``diameter``, ``ink`` optional)."""
        xy, diameter, ink = dots["xy"], dots["diameter"], dots.get("ink")
        img = None
        if self.sinks or any(o.kind == "png" for o in self.seqs):
            img = self.draw_raster(xy, diameter, ink, self.w, self.h, scale=self.rp.scale,
                                   dot_scale=self.rp.dot_scale)
            for s in self.sinks:
                s.write(img)
        for o in self.seqs:
            path = o.frame_path(n)
            if n < self.done and path.exists():
                continue
            if o.kind == "png":
                _write_png(path, img)
            else:
                write_text(path, self.draw_svg(xy, diameter, ink, self.w, self.h,
                                               dot_scale=self.rp.dot_scale, title=f"lbganim frame {n}"))

    def close(self) -> None:
        for s in self.sinks:
            s.close()

    def abort(self) -> None:
        for s in self.sinks:
            s.abort()


def make_animator(groups, flow):
    """The animator of a render's parameter groups (AnimateParams, StippleParams,
    DensityParams[, RenderParams[, ColourParams]]): black ink, or with colour inks one
    :class:`~lbganim.video.animate.Animator` per ink sharing one flow
    (:class:`lbganim.colour.ColourAnimator`)."""
    ap, sp, dp = groups[:3]
    cp = groups[4] if len(groups) > 4 else None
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
