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

import numbers
import os
from pathlib import Path

import cv2
import numpy as np

from lbganim.errors import LbganimError
from lbganim.io.atomic import write_bytes
from lbganim.io.patterns import FramePattern, any_field
from lbganim.io.ffmpeg import check_fps
from lbganim.io.framesink import FrameSink
from lbganim.io.video_sinks import VIDEO_SINK_EXTENSIONS, GifSink, VideoSink
from lbganim.io.worker import Behind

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

SUPPORTED_SINKS = (".mp4 .m4v .mov .mkv (H.264), .gif (animated GIF), "
                   "a directory or a pattern with %06d or {frame} (PNG sequence)")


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
        self._jobs = Behind(maxsize, f"BackgroundSink({self.path})")
        self._thread = self._jobs.thread

    def write(self, frame: np.ndarray) -> None:
        """Queue one frame (copied unless ``copy=False``); re-raises an earlier worker exception."""
        if self.closed:
            raise LbganimError(f"{self.path}: write to a closed sink")
        frame = np.array(frame, copy=True) if self.copy else frame
        self._jobs.submit(lambda: self.sink.write(frame))
        self.frames_written += 1

    def write_later(self, make_frame) -> None:
        """Queue a frame that ``make_frame()`` draws on the worker thread (its inputs must
        not change afterwards); re-raises an earlier worker exception."""
        if self.closed:
            raise LbganimError(f"{self.path}: write to a closed sink")
        self._jobs.submit(lambda: self.sink.write(make_frame()))
        self.frames_written += 1

    def close(self) -> None:
        """Drain the queue, join the worker and close the wrapped sink (re-raising a worker error)."""
        if self.closed:
            return
        self.closed = True
        self._jobs.close(quiet=True)
        if self._jobs.error is not None:
            _abort(self.sink)
            raise self._jobs.error
        self.sink.close()
        self.size = getattr(self.sink, "size", self.size)

    def abort(self) -> None:
        """Drop queued frames, join the worker and abort the wrapped sink."""
        self.closed = True
        self._jobs.close(drop=True, quiet=True)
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
