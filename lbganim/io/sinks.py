"""Raster frame sinks: H.264 video, animated GIF and PNG sequences, plus a background-thread wrapper.

All sinks follow one small protocol, :class:`FrameSink`::

    with open_sink("out.mp4", fps=24, size=(1280, 720)) as sink:
        for frame in frames:              # (H, W) grey or (H, W, 3) RGB, uint8
            sink.write(frame)
    # leaving the block normally finishes the file; an exception discards it

Files appear atomically: a video or GIF is written to a hidden temporary file in the target folder
and renamed over the target only when the sink is closed successfully, so an interrupted render
never leaves a corrupt final file (an exception inside the ``with`` block removes the temporary
file). A PNG sequence writes every frame atomically, so each finished frame survives an interruption.

:class:`BackgroundSink` wraps any sink so encoding runs on a worker thread and overlaps with the
computation of the next frame.
"""
from __future__ import annotations

import math
import numbers
import os
import queue
import subprocess
import tempfile
import threading
from fractions import Fraction
from pathlib import Path

import cv2
import numpy as np

from lbganim.errors import LbganimError
from lbganim.io.atomic import atomic_path, write_bytes
from lbganim.io.patterns import FramePattern, any_field
from lbganim.io.ffmpeg import check_fps, check_size, ffmpeg_exe, file_arg

__all__ = [
    "BackgroundSink",
    "FrameSink",
    "GifSink",
    "PngSequenceSink",
    "SUPPORTED_SINKS",
    "VideoSink",
    "open_sink",
    "write_png",
]

VIDEO_SINK_EXTENSIONS = {".mp4": "mp4", ".m4v": "mp4", ".mov": "mov", ".mkv": "matroska"}
SUPPORTED_SINKS = (".mp4 .m4v .mov .mkv (H.264), .gif (animated GIF), "
                   "a directory or a pattern with %06d or {frame} (PNG sequence)")


class _Discard(Exception):
    """Thrown into ``atomic_path`` to make it delete its temporary file."""


class _AtomicFile:
    """``atomic_path`` held open across calls: ``commit()`` renames, ``discard()`` deletes."""

    def __init__(self, path: Path):
        self._cm = atomic_path(path)
        self.tmp: Path = self._cm.__enter__()
        self.done = False

    def commit(self):
        if not self.done:
            self.done = True
            self._cm.__exit__(None, None, None)

    def discard(self):
        if not self.done:
            self.done = True
            err = _Discard()
            try:
                self._cm.__exit__(_Discard, err, None)
            except _Discard:
                pass


class FrameSink:
    """Protocol of every raster sink: ``write(frame)``, ``close()``, context manager.

    Attributes
    ----------
    path : str
        Where the output goes (file, directory or pattern).
    size : tuple of int or None
        ``(W, H)`` every frame must have; taken from the first frame when not given.
    frames_written : int
        Frames accepted so far.

    Notes
    -----
    ``write(frame)`` takes a ``numpy.ndarray`` of dtype ``uint8`` and shape ``(H, W)`` (grey) or
    ``(H, W, 3)`` (RGB). ``close()`` finishes the output (idempotent). ``abort()`` discards unfinished
    output; ``__exit__`` calls ``close()`` on success and ``abort()`` when the block raised.
    """

    path: str = ""

    def __init__(self, path, size=None):
        self.path = os.fspath(path)
        self.size = check_size(size, self.path)
        self.frames_written = 0
        self.closed = False

    def _check_frame(self, frame) -> np.ndarray:
        if self.closed:
            raise LbganimError(f"{self.path}: write to a closed sink")
        if not isinstance(frame, np.ndarray) or frame.dtype != np.uint8 or not (
                frame.ndim == 2 or (frame.ndim == 3 and frame.shape[2] == 3)):
            desc = (f"{frame.dtype} array of shape {frame.shape}" if isinstance(frame, np.ndarray)
                    else type(frame).__name__)
            raise LbganimError(f"{self.path}: frames must be uint8 arrays of shape (H, W) or (H, W, 3), "
                               f"got {desc}")
        h, w = frame.shape[:2]
        if self.size is None:
            self.size = (w, h)
        elif (w, h) != self.size:
            raise LbganimError(f"{self.path}: frame {self.frames_written} is {w}x{h}, "
                               f"expected {self.size[0]}x{self.size[1]}")
        return np.ascontiguousarray(frame)

    def write(self, frame: np.ndarray) -> None:  # pragma: no cover - abstract
        """Append one frame: ``(H, W)`` or ``(H, W, 3)`` ``uint8``."""
        raise NotImplementedError

    def close(self) -> None:  # pragma: no cover - abstract
        """Finish the output. Idempotent."""
        raise NotImplementedError

    def abort(self) -> None:
        """Stop without finishing: unfinished output is discarded. Idempotent."""
        self.close()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        else:
            self.abort()
        return False

    def __repr__(self):
        return f"{type(self).__name__}({self.path!r}, size={self.size}, frames_written={self.frames_written})"


# --------------------------------------------------------------------------------------------------
# H.264 through the imageio-ffmpeg binary
# --------------------------------------------------------------------------------------------------

class VideoSink(FrameSink):
    """H.264 video (``libx264``, ``yuv420p``, ``+faststart``) written by an ffmpeg subprocess.

    Parameters
    ----------
    path : str or os.PathLike
        ``.mp4``, ``.m4v``, ``.mov`` or ``.mkv``.
    fps : float or fractions.Fraction
        Frame rate (passed to ffmpeg as an exact rational: 30000/1001 stays NTSC).
    size : (int, int), optional
        ``(W, H)`` of the frames; default: the first frame's.
    crf : float, default 18
        libx264 constant rate factor (0 lossless … 51 worst; 18 keeps small dots crisp).
    preset : str, default "veryfast"
        libx264 preset (ultrafast … veryslow).
    tune : str, optional
        libx264 ``-tune`` (e.g. "animation", "grain", "stillimage").
    codec : str, default "libx264"
    ffmpeg_params : list of str, optional
        Extra ffmpeg output arguments, placed before the output path.

    Notes
    -----
    * Frames are piped as raw ``gray`` (if the first frame is 2-D) or ``rgb24``; the pixel format is
      fixed by the first frame (a grey frame after RGB ones is expanded, an RGB frame after grey ones
      is an error).
    * yuv420p needs even sides: odd-sized frames are padded with white on the right / bottom (the
      video is ``ceil(W/2)·2 × ceil(H/2)·2``); frames are never rescaled (no macro-block rounding).
    * Colour conversion uses BT.709 limited range and the stream is tagged so (what browsers assume
      for HD); for black-on-white stippling it makes no difference.
    * ffmpeg's exit status is checked on ``close()``: failures raise :class:`LbganimError` with
      ffmpeg's message, and the temporary file is removed.
    """

    def __init__(self, path, *, fps, size=None, crf=18, preset="veryfast", tune=None, codec="libx264",
                 ffmpeg_params=None):
        super().__init__(path, size)
        p = Path(self.path)
        self._format = VIDEO_SINK_EXTENSIONS.get(p.suffix.lower())
        if self._format is None:
            raise LbganimError(f"{self.path}: not a video extension (use {' '.join(VIDEO_SINK_EXTENSIONS)})")
        self.fps = check_fps(fps, self.path)
        if isinstance(crf, bool) or not isinstance(crf, numbers.Real) or not 0 <= crf <= 51:
            raise LbganimError(f"{self.path}: crf must be a number in 0..51, got {crf!r}")
        for name, value in (("preset", preset), ("codec", codec)):
            if not isinstance(value, str) or not value:
                raise LbganimError(f"{self.path}: {name} must be a non-empty string, got {value!r}")
        self.crf, self.preset, self.tune, self.codec = crf, preset, tune, codec
        self._extra = [str(a) for a in (ffmpeg_params or [])]
        self._proc: subprocess.Popen | None = None
        self._stderr = None
        self._target: _AtomicFile | None = None
        self._gray = None

    # -- process handling ------------------------------------------------------------------------
    def _command(self, tmp: Path):
        w, h = self.size
        pw, ph = w + (w & 1), h + (h & 1)
        rate = self.fps if isinstance(self.fps, Fraction) else \
            Fraction(float(self.fps)).limit_denominator(100000)
        filters = []
        if (pw, ph) != (w, h):
            filters.append(f"pad={pw}:{ph}:0:0:color=white")
        # (grey has no matrix to choose; naming one for grey input costs swscale ~2 levels)
        filters.append("scale=in_range=pc:out_range=tv" if self._gray
                       else "scale=out_color_matrix=bt709:out_range=tv")
        filters.append("setparams=range=tv:color_primaries=bt709:color_trc=bt709:colorspace=bt709")
        cmd = [ffmpeg_exe(), "-hide_banner", "-nostats", "-loglevel", "error", "-y",
               "-f", "rawvideo", "-pix_fmt", "gray" if self._gray else "rgb24", "-s", f"{w}x{h}",
               "-r", str(rate), "-i", "pipe:0", "-an", "-vf", ",".join(filters),
               "-c:v", self.codec]
        if self.codec.startswith("libx264"):
            cmd += ["-preset", self.preset, "-crf", f"{self.crf:g}"]
            if self.tune:
                cmd += ["-tune", str(self.tune)]
        cmd += ["-pix_fmt", "yuv420p", "-colorspace", "bt709", "-color_primaries", "bt709",
                "-color_trc", "bt709", "-color_range", "tv"]
        if self._format in ("mp4", "mov"):
            cmd += ["-movflags", "+faststart"]
        cmd += self._extra + ["-f", self._format, file_arg(tmp)]  # never an option/protocol
        return cmd

    def _start(self, frame: np.ndarray):
        self._gray = frame.ndim == 2
        self._target = _AtomicFile(Path(self.path))
        self._stderr = tempfile.TemporaryFile()
        try:
            self._proc = subprocess.Popen(self._command(self._target.tmp), stdin=subprocess.PIPE,
                                          stdout=subprocess.DEVNULL, stderr=self._stderr)
        except OSError as exc:
            self._cleanup(discard=True)
            raise LbganimError(f"{self.path}: cannot start ffmpeg ({exc})") from None

    def _ffmpeg_message(self) -> str:
        if self._stderr is None:
            return "no message"
        try:
            self._stderr.seek(0)
            text = self._stderr.read().decode("utf-8", "replace")
        except (OSError, ValueError):
            return "no message"
        lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
        return lines[-1][:200] if lines else "no message"

    def _cleanup(self, discard: bool):
        if self._proc is not None and self._proc.poll() is None:
            self._proc.kill()
            self._proc.wait()
        if self._target is not None:
            self._target.discard() if discard else self._target.commit()
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None

    # -- protocol --------------------------------------------------------------------------------
    def write(self, frame: np.ndarray) -> None:
        """Encode one frame: ``(H, W)`` or ``(H, W, 3)`` ``uint8``."""
        frame = self._check_frame(frame)
        if self._proc is None:
            self._start(frame)
        if frame.ndim == 2 and not self._gray:
            frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2RGB)
        elif frame.ndim == 3 and self._gray:
            raise LbganimError(f"{self.path}: frame {self.frames_written} is RGB but the video was "
                               "started with grey frames")
        try:
            self._proc.stdin.write(memoryview(frame).cast("B"))
        except (BrokenPipeError, OSError, ValueError):
            self._proc.wait()
            msg = self._ffmpeg_message()
            self.abort()
            raise LbganimError(f"{self.path}: ffmpeg stopped while encoding frame {self.frames_written}: "
                               f"{msg}") from None
        self.frames_written += 1

    def close(self) -> None:
        """Finish encoding and move the video into place. Raises if ffmpeg failed or no frame came."""
        if self.closed:
            return
        self.closed = True
        if self._proc is None:
            raise LbganimError(f"{self.path}: no frames were written, so no video was saved")
        try:
            self._proc.stdin.close()
        except OSError:
            pass
        rc = self._proc.wait()
        if rc != 0:
            msg = self._ffmpeg_message()
            self._cleanup(discard=True)
            raise LbganimError(f"{self.path}: ffmpeg failed (exit status {rc}): {msg}")
        self._cleanup(discard=False)

    def abort(self) -> None:
        """Kill ffmpeg and delete the temporary file; the target path is left untouched."""
        self.closed = True
        if self._proc is not None and self._proc.stdin is not None:
            try:
                self._proc.stdin.close()
            except OSError:
                pass
        self._cleanup(discard=True)

    def __del__(self):
        try:
            if not self.closed:
                self.abort()
        except Exception:  # noqa: BLE001 - never raise from a finaliser
            pass


# --------------------------------------------------------------------------------------------------
# animated GIF through Pillow
# --------------------------------------------------------------------------------------------------

class GifSink(FrameSink):
    """Animated GIF (Pillow), looping forever by default, written atomically on ``close()``.

    Parameters
    ----------
    path : str or os.PathLike
    fps : float
        Frame rate. GIF delays are whole centiseconds: the per-frame delays are rounded so that the
        cumulative time stays within 5 ms of ``k / fps`` (12 fps gives 80, 90, 80, … ms). Players slow
        delays under 20 ms down (to ~100 ms), so keep ``fps <= 50``.
    size : (int, int), optional
    loop : int, default 0
        Number of loops, 0 = forever.

    Notes
    -----
    Grey frames (and RGB frames whose channels are equal) are stored with a grey palette, other RGB
    frames are quantised to 256 colours. Pillow writes GIFs in one go, so frames are held in memory
    until ``close()`` (W·H bytes each): GIF is meant for short clips. Pillow merges consecutive
    identical frames into one longer frame, which plays the same.
    """

    def __init__(self, path, *, fps, size=None, loop=0):
        super().__init__(path, size)
        self.fps = float(check_fps(fps, self.path))
        if isinstance(loop, bool) or not isinstance(loop, numbers.Integral) or not 0 <= loop <= 65535:
            raise LbganimError(f"{self.path}: loop must be an integer in 0..65535, got {loop!r}")
        self.loop = int(loop)
        self._images = []

    def write(self, frame: np.ndarray) -> None:
        """Add one frame: ``(H, W)`` or ``(H, W, 3)`` ``uint8``."""
        from PIL import Image

        frame = self._check_frame(frame)
        if frame.ndim == 3:
            if np.array_equal(frame[..., 0], frame[..., 1]) and np.array_equal(frame[..., 0], frame[..., 2]):
                img = Image.fromarray(np.ascontiguousarray(frame[..., 0]))
            else:
                img = Image.fromarray(frame).quantize(256)
        else:
            img = Image.fromarray(frame)
        self._images.append(img)
        self.frames_written += 1

    def durations_ms(self, n: int | None = None) -> list[int]:
        """Per-frame delays in ms (multiples of 10) for ``n`` frames at ``self.fps``."""
        n = self.frames_written if n is None else n
        ticks = [int(math.floor(k * 100.0 / self.fps + 0.5)) for k in range(n + 1)]  # centiseconds
        return [max(1, b - a) * 10 for a, b in zip(ticks, ticks[1:])]

    def close(self) -> None:
        """Write the GIF and move it into place."""
        if self.closed:
            return
        self.closed = True
        images, self._images = self._images, []
        if not images:
            raise LbganimError(f"{self.path}: no frames were written, so no GIF was saved")
        with atomic_path(self.path) as tmp:
            images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                           duration=self.durations_ms(len(images)), loop=self.loop)

    def abort(self) -> None:
        """Drop the frames; nothing is written."""
        self.closed = True
        self._images = []


# --------------------------------------------------------------------------------------------------
# PNG sequence
# --------------------------------------------------------------------------------------------------

def write_png(path, frame: np.ndarray, compression: int = 1) -> None:
    """Write one ``(H, W)`` grey or ``(H, W, 3)`` RGB ``uint8`` picture as PNG, atomically.

    The one PNG writer: stills, PNG sequences and the sequence sink all use it.
    """
    if frame.ndim == 3:
        frame = cv2.cvtColor(frame, cv2.COLOR_RGB2BGR)
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(frame), [cv2.IMWRITE_PNG_COMPRESSION, int(compression)])
    if not ok:  # pragma: no cover - OpenCV does not fail on uint8 input
        raise LbganimError(f"{path}: PNG encoding failed")
    write_bytes(path, buf.tobytes())


class PngSequenceSink(FrameSink):
    """One PNG per frame, each written atomically (a finished frame survives an interruption).

    Parameters
    ----------
    directory : str or os.PathLike
        Created if missing.
    pattern : str, default "frame_{:06d}.png"
        File name for frame number ``i``: ``pattern.format(i, frame=i)`` (so ``{:06d}`` and
        ``{frame:06d}`` both work). Must end in ``.png``.
    start_index : int, default 0
        Number of the first frame written (continue a resumed render's numbering).
    size : (int, int), optional
    compression : int, default 1
        zlib level 0..9 (1 is fast and already small for dot images).

    Notes
    -----
    Grey frames are stored as 8-bit grey PNGs, RGB frames as 8-bit RGB.
    """

    def __init__(self, directory, pattern="frame_{:06d}.png", *, start_index=0, size=None, compression=1):
        super().__init__(directory, size)
        self.directory = Path(self.path)
        if not isinstance(pattern, str) or not pattern.lower().endswith(".png"):
            raise LbganimError(f"{self.path}: PNG sequence pattern must end in .png, got {pattern!r}")
        try:
            a, b = pattern.format(0, frame=0), pattern.format(1, frame=1)
        except (IndexError, KeyError, ValueError) as exc:
            raise LbganimError(f"{self.path}: bad file name pattern {pattern!r} ({exc})") from None
        if a == b or "/" in a or os.sep in a:
            raise LbganimError(f"{self.path}: file name pattern {pattern!r} must contain the frame "
                               "number (e.g. frame_{:06d}.png) and no folder")
        if isinstance(start_index, bool) or not isinstance(start_index, numbers.Integral) or start_index < 0:
            raise LbganimError(f"{self.path}: start_index must be an integer >= 0, got {start_index!r}")
        if isinstance(compression, bool) or not isinstance(compression, numbers.Integral) \
                or not 0 <= compression <= 9:
            raise LbganimError(f"{self.path}: compression must be an integer in 0..9, got {compression!r}")
        self.pattern = pattern
        self.start_index = int(start_index)
        self.next_index = int(start_index)
        self._compression = int(compression)
        self.directory.mkdir(parents=True, exist_ok=True)

    def path_for(self, index: int) -> Path:
        """File path of frame number ``index``."""
        return self.directory / self.pattern.format(index, frame=index)

    def write(self, frame: np.ndarray) -> None:
        """Write the next frame as ``path_for(next_index)``: ``(H, W)`` or ``(H, W, 3)`` ``uint8``."""
        frame = self._check_frame(frame)
        write_png(self.path_for(self.next_index), frame, self._compression)
        self.next_index += 1
        self.frames_written += 1

    def close(self) -> None:
        """Nothing to finish: every frame is complete once written."""
        self.closed = True

    def abort(self) -> None:
        """Frames already written are kept (they are complete)."""
        self.closed = True


# --------------------------------------------------------------------------------------------------
# background encoding
# --------------------------------------------------------------------------------------------------

_STOP = object()


class BackgroundSink(FrameSink):
    """Run another sink's ``write`` on a worker thread, so encoding overlaps the next frame's work.

    Parameters
    ----------
    sink : FrameSink
        The sink that does the work (owned: closed or aborted by this wrapper).
    maxsize : int, default 4
        Frames that may wait in the queue; ``write`` blocks when it is full (back-pressure).
    copy : bool, default True
        Copy each frame on ``write`` so the caller may reuse its buffer at once. Pass False only if
        every frame handed over is a fresh array that is never modified afterwards.

    Notes
    -----
    An exception raised by the wrapped sink on the worker thread is re-raised (the same exception
    object) in the caller by the next ``write`` or by ``close``; frames queued after the failure are
    dropped and the wrapped sink is aborted. ``close()`` waits for the queue to drain, joins the
    thread and closes the wrapped sink; ``abort()`` drops queued frames, joins and aborts it.
    """

    def __init__(self, sink: FrameSink, maxsize: int = 4, *, copy: bool = True):
        if isinstance(maxsize, bool) or not isinstance(maxsize, numbers.Integral) or maxsize < 1:
            raise LbganimError(f"{getattr(sink, 'path', sink)}: maxsize must be an integer >= 1, "
                               f"got {maxsize!r}")
        super().__init__(getattr(sink, "path", ""), getattr(sink, "size", None))
        self.sink = sink
        self.copy = bool(copy)
        self._queue: queue.Queue = queue.Queue(maxsize=int(maxsize))
        self._error: BaseException | None = None
        self._dropping = False
        self._thread = threading.Thread(target=self._run, name=f"BackgroundSink({self.path})", daemon=True)
        self._thread.start()

    def _run(self):
        while True:
            item = self._queue.get()
            if item is _STOP:
                return
            if self._error is not None or self._dropping:
                continue
            try:
                self.sink.write(item)
            except BaseException as exc:  # noqa: BLE001 - handed to the caller's thread
                self._error = exc

    def _raise_pending(self):
        if self._error is not None:
            raise self._error

    def write(self, frame: np.ndarray) -> None:
        """Queue one frame (copied unless ``copy=False``); re-raises an earlier worker exception."""
        if self.closed:
            raise LbganimError(f"{self.path}: write to a closed sink")
        self._raise_pending()
        self._queue.put(np.array(frame, copy=True) if self.copy else frame)
        self.frames_written += 1

    def _join(self):
        self._queue.put(_STOP)
        self._thread.join()

    def close(self) -> None:
        """Drain the queue, join the worker and close the wrapped sink (re-raising a worker error)."""
        if self.closed:
            return
        self.closed = True
        self._join()
        if self._error is not None:
            _abort(self.sink)
            raise self._error
        self.sink.close()
        self.size = getattr(self.sink, "size", self.size)

    def abort(self) -> None:
        """Drop queued frames, join the worker and abort the wrapped sink."""
        if self.closed and not self._thread.is_alive():
            _abort(self.sink)
            return
        self.closed = True
        self._dropping = True
        self._join()
        _abort(self.sink)


def _abort(sink):
    stop = getattr(sink, "abort", None)
    if stop is not None:
        stop()
    else:  # a bare protocol object: the best it offers
        sink.close()


# --------------------------------------------------------------------------------------------------
# the entry point
# --------------------------------------------------------------------------------------------------

_OPTS = {
    "video": {"crf", "preset", "tune", "codec", "ffmpeg_params"},
    "gif": {"loop"},
    "png": {"start_index", "compression"},
}


def _check_opts(kind, path, opts):
    unknown = sorted(set(opts) - _OPTS[kind])
    if unknown:
        raise LbganimError(f"{path}: unknown option{'s' if len(unknown) > 1 else ''} "
                           f"{', '.join(unknown)} for a {kind} sink "
                           f"(allowed: {', '.join(sorted(_OPTS[kind]))})")


def open_sink(path, *, fps, size=None, **opts) -> FrameSink:
    """Open a raster sink chosen by the path's form and extension.

    Parameters
    ----------
    path : str or os.PathLike
        * ``*.mp4``, ``*.m4v``, ``*.mov``, ``*.mkv``: H.264 video (:class:`VideoSink`);
        * ``*.gif``: animated GIF (:class:`GifSink`);
        * an existing directory, a path ending in a separator, or a path without extension: PNG
          sequence ``frame_000000.png``, … in that directory (:class:`PngSequenceSink`);
        * a path whose file name holds a printf field (``out/f_%06d.png``) or ``{frame}``
          (``out/f_{frame:04d}.png``): PNG sequence with that naming.
    fps : float
        Frame rate (must be positive; PNG sequences ignore it).
    size : (int, int), optional
        ``(W, H)`` every frame must have (default: the first frame's).
    **opts
        Video: ``crf`` (18), ``preset`` ("veryfast"), ``tune``, ``codec`` ("libx264"),
        ``ffmpeg_params``. GIF: ``loop`` (0). PNG: ``start_index`` (0), ``compression`` (1).

    Returns
    -------
    FrameSink

    Raises
    ------
    LbganimError
        Unknown extension (the message lists the supported ones), unknown option, bad values.
    """
    text = os.fspath(path)
    if not isinstance(text, str):
        text = os.fsdecode(text)
    check_fps(fps, text)
    if any_field(text):
        pattern = FramePattern.parse(text)  # the one output-pattern parser
        _check_opts("png", text, opts)
        return PngSequenceSink(pattern.folder, pattern.name_format, size=size, **opts)
    p = Path(text)
    if p.is_dir() or text.endswith(("/", os.sep)) or p.suffix == "":
        _check_opts("png", text, opts)
        return PngSequenceSink(text, size=size, **opts)
    ext = p.suffix.lower()
    if ext in VIDEO_SINK_EXTENSIONS:
        _check_opts("video", text, opts)
        return VideoSink(text, fps=fps, size=size, **opts)
    if ext == ".gif":
        _check_opts("gif", text, opts)
        return GifSink(text, fps=fps, size=size, **opts)
    raise LbganimError(f"{text}: unsupported output extension {ext!r} (supported: {SUPPORTED_SINKS})")
