"""Frame sources: videos, animated GIFs, image sequences and single images.

Everything that reads pictures for an animation goes through :func:`open_source`, which returns a
:class:`FrameSource`. Processing code only sees the small protocol below and never the container format:

>>> with open_source("clip.mp4", start=10, frames=50, resize=0.5) as src:   # doctest: +SKIP
...     print(src.fps, src.size, src.n_frames)
...     for index, frame in src:          # index counts from ``start``; frame: (H, W, 3) uint8 RGB
...         ...
...     if src.truncated:
...         print(src.warning)

Every frame is a fresh, writable, C-contiguous ``uint8`` array of shape ``(H, W, 3)`` in RGB order that
the caller owns. Conversion happens here, at the boundary (:func:`lbganim.io.image.to_rgb_u8`): grey is
replicated, RGBA / grey+alpha is composited over white, 16-bit and other integer types are scaled to 8
bits, floats are taken as [0, 1] and scaled (NaN or inf is an error).

Readers
-------
* Videos (``.mp4 .m4v .mov .mkv .webm .avi .mpg .mpeg .wmv .flv .ts .mts``) stream through the ffmpeg
  binary of ``imageio-ffmpeg`` (one subprocess, frames piped as raw RGB, never the whole clip in memory).
  ``start`` is applied inside ffmpeg (``select`` filter: frames are decoded but not converted or piped),
  ``frames`` with ``-frames:v`` so ffmpeg stops early. Every decoded frame is delivered exactly once
  (``-fps_mode passthrough``: no duplication or dropping for variable-frame-rate files).
* Animated GIFs stream through Pillow (transparent pixels become white).
* Images (``.png .jpg .jpeg .tif .tiff .bmp .webp``) decode through :mod:`lbganim.io.image`, the reader
  ``lbganim image`` uses too (EXIF orientation, CMYK, 16-bit and float kept until conversion).
"""
from __future__ import annotations

import glob as _glob
import logging
import math
import numbers
import os
import re
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

from lbganim.io import image as _image
from lbganim.errors import LbganimError
from lbganim.io.ffmpeg import check_fps
from lbganim.io.image import to_rgb_u8
from lbganim.limits import ANIMATE_BYTES_PER_PIXEL, STIPPLE_BYTES_PER_PIXEL

_FRAME_WORK = STIPPLE_BYTES_PER_PIXEL + ANIMATE_BYTES_PER_PIXEL

__all__ = [
    "DEFAULT_FPS",
    "FrameSource",
    "GifSource",
    "IMAGE_EXTENSIONS",
    "ImageSequenceSource",
    "VIDEO_EXTENSIONS",
    "VideoSource",
    "natural_sort_key",
    "open_source",
    "read_image",
    "to_rgb_u8",
]

log = logging.getLogger(__name__)

VIDEO_EXTENSIONS = (".mp4", ".m4v", ".mov", ".mkv", ".webm", ".avi", ".mpg", ".mpeg", ".wmv", ".flv",
                    ".ts", ".mts")
GIF_EXTENSIONS = (".gif",)
IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".webp")
DEFAULT_FPS = 24.0
"""Frame rate reported for image sequences, single images and files that do not state one."""
MAX_SCALE = 4.0
MAX_SIDE = 32767  # cv2.remap and friends need each side < 32767

_GLOB_MAGIC = re.compile(r"[*?\[]")


# --------------------------------------------------------------------------------------------------
# conversion helpers
# --------------------------------------------------------------------------------------------------

def natural_sort_key(text: str):
    """Sort key that orders embedded numbers by value: ``frame2`` before ``frame10``.

    Parameters
    ----------
    text : str

    Returns
    -------
    list
        Alternating lower-cased text parts (str) and number parts (int), then ``text`` itself as a
        tie-breaker, so the order is total and deterministic.
    """
    parts = re.split(r"(\d+)", text)
    key = [int(p) if i % 2 else p.lower() for i, p in enumerate(parts)]
    return (key, text)


def read_image(path) -> np.ndarray:
    """Read one image file as a ``uint8`` (H, W, 3) RGB frame: :func:`lbganim.io.image.read_image`
    (EXIF orientation, CMYK, 16-bit, float, alpha) then :func:`lbganim.io.image.to_rgb_u8`."""
    return to_rgb_u8(_image.read_image(path, work_per_pixel=_FRAME_WORK))


def _header_size(path: Path):
    """(W, H) as displayed, from the file header (nothing decoded), or None."""
    head = _image.read_header(path)
    return None if head is None else (head.width, head.height)


# --------------------------------------------------------------------------------------------------
# argument checking
# --------------------------------------------------------------------------------------------------

def _check_start_frames(start, frames, where):
    if isinstance(start, bool) or not isinstance(start, numbers.Integral) or start < 0:
        raise LbganimError(f"{where}: start must be an integer >= 0, got {start!r}")
    if frames is not None and (isinstance(frames, bool) or not isinstance(frames, numbers.Integral)
                               or frames < 1):
        raise LbganimError(f"{where}: frames must be an integer >= 1 or None, got {frames!r}")
    return int(start), (None if frames is None else int(frames))


def _check_resize(resize, where):
    """Return None, ('scale', s) or ('size', (W, H))."""
    if resize is None:
        return None
    if isinstance(resize, bool):
        raise LbganimError(f"{where}: bad resize {resize!r} (give a scale 0 < s <= {MAX_SCALE:g} "
                           "or a (width, height) pair)")
    if isinstance(resize, numbers.Real):
        s = float(resize)
        if not math.isfinite(s) or not 0.0 < s <= MAX_SCALE:
            raise LbganimError(f"{where}: bad resize scale {resize!r} (must be 0 < s <= {MAX_SCALE:g})")
        return ("scale", s)
    if isinstance(resize, (tuple, list)) and len(resize) == 2:
        w, h = resize
        ok = all(isinstance(v, numbers.Integral) and not isinstance(v, bool) and 1 <= v <= MAX_SIDE
                 for v in (w, h))
        if ok:
            return ("size", (int(w), int(h)))
    raise LbganimError(f"{where}: bad resize {resize!r} (give a scale 0 < s <= {MAX_SCALE:g} "
                       f"or a (width, height) pair of integers in 1..{MAX_SIDE})")


def _target_size(source_size, resize):
    if resize is None:
        return source_size
    kind, value = resize
    if kind == "size":
        return value
    w, h = source_size
    return (max(1, int(math.floor(w * value + 0.5))), max(1, int(math.floor(h * value + 0.5))))


# --------------------------------------------------------------------------------------------------
# the protocol
# --------------------------------------------------------------------------------------------------

class FrameSource:
    """A sequence of RGB frames with a frame rate; iterate it for ``(index, frame)`` pairs.

    Attributes
    ----------
    path : str
        The spec the source was opened from (file, directory or glob pattern).
    fps : float
        Frames per second: the video's rate, the GIF's (from its mean frame delay), or
        :data:`DEFAULT_FPS` (24.0) for image sequences and single images, unless overridden.
    source_size : tuple of int
        ``(W, H)`` of the decoded frames before resizing.
    size : tuple of int
        ``(W, H)`` of the frames this source yields (after ``resize``).
    start : int
        Index of the first frame yielded (frames before it are skipped).
    n_frames : int or None
        Number of frames one pass yields, or None if unknown. For videos this is an estimate from the
        container's duration × frame rate until a pass has run to the end, then the exact count.
    truncated : bool
        True once a pass stopped early because the file is truncated or partly corrupt (the frames
        that could be decoded were yielded).
    warning : str or None
        One-line description of the problem when ``truncated`` is set.

    Notes
    -----
    Iterating yields ``(index, frame)`` with ``index`` counting from ``start`` and ``frame`` a fresh,
    writable, C-contiguous ``numpy.ndarray`` of shape ``(H, W, 3)`` and dtype ``uint8`` (RGB).
    A source can be iterated more than once (each pass restarts from ``start``). Use it as a context
    manager or call :meth:`close` to release the decoder early.
    """

    kind = "frames"

    def __init__(self, path: str, *, fps: float, source_size, start: int, frames, resize, total):
        self.path = path
        self.fps = float(fps)
        self.source_size = (int(source_size[0]), int(source_size[1]))
        self.size = _target_size(self.source_size, resize)
        self.start = start
        self.truncated = False
        self.warning: str | None = None
        self._limit = frames
        self._resize = resize
        self._set_total(total)

    def _set_total(self, total):
        self._total = total
        if total is None:
            self.n_frames = None
        else:
            n = max(0, total - self.start)
            self.n_frames = n if self._limit is None else min(n, self._limit)

    def _flag_truncated(self, message: str) -> None:
        self.truncated = True
        self.warning = message
        log.info("%s", message)  # the CLI reports it, with the frame count

    def _finish_frame(self, frame: np.ndarray) -> np.ndarray:
        """Resize to ``self.size`` (INTER_AREA when shrinking, INTER_LINEAR otherwise)."""
        h, w = frame.shape[:2]
        tw, th = self.size
        if (w, h) == (tw, th):
            return frame
        interp = cv2.INTER_AREA if (tw <= w and th <= h) else cv2.INTER_LINEAR
        return np.ascontiguousarray(cv2.resize(frame, (tw, th), interpolation=interp))

    def __iter__(self) -> Iterator[tuple[int, np.ndarray]]:  # pragma: no cover - abstract
        raise NotImplementedError

    def close(self) -> None:
        """Release the decoder (if one is open). The source can still be iterated again later."""

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        self.close()
        return False

    def __repr__(self):
        return (f"{type(self).__name__}(path={self.path!r}, size={self.size}, fps={self.fps:g}, "
                f"start={self.start}, n_frames={self.n_frames})")


# --------------------------------------------------------------------------------------------------
# image sequences and single images
# --------------------------------------------------------------------------------------------------

class ImageSequenceSource(FrameSource):
    """Frames from a list of image files (a directory, a glob, or one file).

    Parameters
    ----------
    spec : str
        What the user gave (reported as ``path`` and in messages).
    files : list of pathlib.Path
        The frames, in order.
    start, frames, resize, fps
        As for :func:`open_source` (already checked).

    Notes
    -----
    All selected files must have the same size. Their headers are checked on opening (cheap: no
    decoding), and each decoded frame is checked again; a mismatch raises :class:`LbganimError`
    naming the offending file. An unreadable file in the sequence also raises, naming it.
    """

    kind = "images"

    def __init__(self, spec: str, files, *, start=0, frames=None, resize=None, fps=None):
        files = [Path(f) for f in files]
        if start >= len(files):
            raise LbganimError(f"{spec}: start={start} is beyond the end "
                               f"(the sequence has {len(files)} frame{'s' if len(files) != 1 else ''})")
        end = len(files) if frames is None else min(len(files), start + frames)
        self.files = files
        self._selected = files[start:end]
        first = read_image(self._selected[0])
        h, w = first.shape[:2]
        super().__init__(spec, fps=fps if fps is not None else DEFAULT_FPS, source_size=(w, h),
                         start=start, frames=frames, resize=resize, total=len(files))
        self._first = first
        self._check_headers()

    def _mismatch(self, path: Path, size) -> LbganimError:
        w, h = self.source_size
        return LbganimError(f"{path}: frame size {size[0]}x{size[1]} differs from {w}x{h} of "
                            f"{self._selected[0].name}, the first frame of {self.path}")

    def _check_headers(self):
        if len(self._selected) < 2:
            return
        ref = _header_size(self._selected[0])
        if ref is None:
            return
        for f in self._selected[1:]:
            s = _header_size(f)
            if s is not None and s != ref:
                raise self._mismatch(f, s)

    def __iter__(self):
        for k, path in enumerate(self._selected):
            if k == 0 and self._first is not None:
                frame, self._first = self._first, None
            else:
                frame = read_image(path)
            h, w = frame.shape[:2]
            if (w, h) != self.source_size:
                raise self._mismatch(path, (w, h))
            yield self.start + k, self._finish_frame(frame)


# --------------------------------------------------------------------------------------------------
# animated GIF (Pillow)
# --------------------------------------------------------------------------------------------------

class GifSource(FrameSource):
    """Frames of an animated (or still) GIF, decoded lazily by Pillow.

    ``fps`` is 1000 / (mean frame delay in ms), or :data:`DEFAULT_FPS` when the file has no
    delays (GIF delays are whole centiseconds, so 12 fps reads back as about 12.05). Transparent
    pixels are composited over white. A damaged GIF yields its readable frames and then sets
    ``truncated`` and ``warning``.
    """

    kind = "gif"

    def __init__(self, path: str, *, start=0, frames=None, resize=None, fps=None):
        from PIL import Image

        damage = None
        try:
            with Image.open(path) as im:
                size = im.size
                durations = []
                total = 0
                while True:  # count by seeking (Pillow's n_frames gives up on a damaged file)
                    try:
                        im.seek(total)
                    except EOFError:
                        break
                    except Exception as exc:  # noqa: BLE001 - Pillow raises many types on bad data
                        damage = _one_line(exc)
                        break
                    durations.append(float(im.info.get("duration") or 0.0))
                    total += 1
        except Exception as exc:  # noqa: BLE001 - idem
            raise LbganimError(f"{path}: not a readable GIF ({_one_line(exc)})") from None
        if total == 0:
            raise LbganimError(f"{path}: the GIF has no readable frames ({damage or 'empty'})")
        if start >= total:
            raise LbganimError(f"{path}: start={start} is beyond the end (the GIF has {total} frames)")
        self._damage = damage
        positive = [d for d in durations if d > 0]
        own_fps = 1000.0 * len(positive) / sum(positive) if positive else DEFAULT_FPS
        super().__init__(path, fps=fps if fps is not None else own_fps, source_size=size, start=start,
                         frames=frames, resize=resize, total=total)

    def __iter__(self):
        from PIL import Image

        end = self._total if self._limit is None else min(self._total, self.start + self._limit)
        with Image.open(self.path) as im:
            for i in range(self.start, end):
                try:
                    im.seek(i)
                    rgba = np.asarray(im.convert("RGBA"))
                except Exception as exc:  # noqa: BLE001 - Pillow raises many types on bad data
                    if i == self.start:
                        raise LbganimError(f"{self.path}: cannot decode frame {i} ({_one_line(exc)})") \
                            from None
                    self._flag_truncated(f"{self.path}: GIF is truncated or corrupt after frame {i - 1} "
                                         f"({_one_line(exc)}); yielded {i - self.start} frames")
                    self._set_total(i)
                    return
                yield i, self._finish_frame(to_rgb_u8(rgba))
        if self._damage and end == self._total:
            self._flag_truncated(f"{self.path}: GIF is truncated or corrupt after frame {end - 1} "
                                 f"({self._damage}); yielded {end - self.start} frames")



def _one_line(exc_or_text, limit=200) -> str:
    text = str(exc_or_text).strip().replace("\r", "\n")
    line = next((ln.strip() for ln in text.splitlines() if ln.strip()), type(exc_or_text).__name__)
    return line if len(line) <= limit else line[: limit - 1] + "…"


# --------------------------------------------------------------------------------------------------
# the entry point
# --------------------------------------------------------------------------------------------------

def _image_files(paths):
    return [p for p in paths
            if p.suffix.lower() in IMAGE_EXTENSIONS and not p.name.startswith(".") and p.is_file()]


def open_source(spec, *, start: int = 0, frames: int | None = None, resize=None,
                fps: float | None = None) -> FrameSource:
    """Open a video, animated GIF, image directory, glob pattern or single image as frames.

    Parameters
    ----------
    spec : str or os.PathLike
        * a video file (``.mp4 .m4v .mov .mkv .webm .avi .mpg .mpeg .wmv .flv .ts .mts``);
        * a ``.gif`` (animated or still);
        * a directory: its image files (``.png .jpg .jpeg .tif .tiff .bmp .webp``, hidden files
          ignored) in natural order (``frame2`` before ``frame10``);
        * a glob pattern (``frames/*.png``; ``**`` recurses) matching image files, natural order;
        * a single image file (a one-frame source).
    start : int, default 0
        Index of the first frame to yield; earlier frames are skipped.
    frames : int or None, default None
        Yield at most this many frames (None: to the end).
    resize : float or (int, int) or None, default None
        A scale factor ``0 < s <= 4`` (each side rounded, at least 1 px) or a target ``(W, H)``.
        Shrinking uses ``cv2.INTER_AREA``, enlarging ``cv2.INTER_LINEAR``.
    fps : float or None, default None
        Override the frame rate (image sequences otherwise report :data:`DEFAULT_FPS`).

    Returns
    -------
    FrameSource
        Iterate for ``(index, frame)``, ``frame`` a ``(H, W, 3)`` ``uint8`` RGB array.

    Raises
    ------
    LbganimError
        One-line message naming the path: missing path, directory without images, glob matching
        nothing, unsupported extension, unreadable or corrupt file, video without frames, images of
        different sizes in one sequence (names the file), ``start`` beyond the end, bad ``start`` /
        ``frames`` / ``resize`` / ``fps``.
    """
    text = os.fspath(spec)
    if not isinstance(text, str):
        text = os.fsdecode(text)
    start, frames = _check_start_frames(start, frames, text)
    resize = _check_resize(resize, text)
    fps = check_fps(fps, text, optional=True)
    fps = None if fps is None else float(fps)
    p = Path(text)

    if p.is_dir():
        files = sorted(_image_files(p.iterdir()), key=lambda q: natural_sort_key(q.name))
        if not files:
            raise LbganimError(f"{text}: the directory has no image files "
                               f"(looked for {' '.join(IMAGE_EXTENSIONS)})")
        return ImageSequenceSource(text, files, start=start, frames=frames, resize=resize, fps=fps)

    if p.is_file():
        ext = p.suffix.lower()
        if ext in VIDEO_EXTENSIONS:
            from .video_source import VideoSource

            return VideoSource(text, start=start, frames=frames, resize=resize, fps=fps)
        if ext in GIF_EXTENSIONS:
            return GifSource(text, start=start, frames=frames, resize=resize, fps=fps)
        if ext in IMAGE_EXTENSIONS:
            return ImageSequenceSource(text, [p], start=start, frames=frames, resize=resize, fps=fps)
        raise LbganimError(f"{text}: unsupported file type {ext or '(no extension)'!r} (videos: "
                           f"{' '.join(VIDEO_EXTENSIONS)}; .gif; images: {' '.join(IMAGE_EXTENSIONS)})")

    if _GLOB_MAGIC.search(text):
        matches = [Path(m) for m in _glob.glob(text, recursive=True)]
        files = sorted(_image_files(matches), key=lambda q: natural_sort_key(str(q)))
        if not files:
            other = f" (it matched {len(matches)} non-image paths)" if matches else ""
            raise LbganimError(f"{text}: the glob pattern matches no image files{other}")
        return ImageSequenceSource(text, files, start=start, frames=frames, resize=resize, fps=fps)

    if p.exists():
        raise LbganimError(f"{text}: not a regular file or directory")
    raise LbganimError(f"{text}: no such file or directory")


def parse_resize(text):
    """A --resize value: a factor in (0, 4] or (W, H) from "WIDTHxHEIGHT"; None stays None."""
    if text is None:
        return None
    t = text.lower().strip()
    try:
        if "x" in t:
            w, h = (int(v) for v in t.split("x"))
            if w <= 0 or h <= 0:
                raise ValueError
            return (w, h)
        s = float(t)
        if not 0 < s <= 4:
            raise ValueError
        return s
    except ValueError:
        raise LbganimError(f"--resize must be a factor in (0, 4] or WIDTHxHEIGHT (got {text!r})") from None


def __getattr__(name):
    # the video reader (lbganim.io.video_source) builds on FrameSource, so it is imported
    # from there on first use rather than at the top
    if name == "VideoSource":
        from .video_source import VideoSource

        return VideoSource
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
