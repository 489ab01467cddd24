"""Video sinks: H.264 through an ffmpeg subprocess, animated GIF through Pillow. Each file
appears atomically when its sink is closed (:mod:`lbganim.io.atomic`; inside a run's
:class:`~lbganim.io.transaction.Transaction`, when the run commits)."""
from __future__ import annotations

import math
import numbers
import subprocess
import tempfile
from fractions import Fraction
from pathlib import Path

import cv2
import numpy as np

from lbganim.errors import LbganimError
from lbganim.io.atomic import atomic_path
from lbganim.io.ffmpeg import check_fps, ffmpeg_exe, file_arg
from lbganim.io.framesink import FrameSink

VIDEO_SINK_EXTENSIONS = {".mp4": "mp4", ".m4v": "mp4", ".mov": "mov", ".mkv": "matroska"}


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
