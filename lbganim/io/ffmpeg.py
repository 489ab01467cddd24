"""What the ffmpeg sources and sinks share: the binary, argument checks, safe file names.

The binary is imageio-ffmpeg's. Its ``read_frames`` / ``write_frames`` generators are not
used for the streams themselves: they neither return ffmpeg's exit status nor hand back
its log (``write_frames`` lets ffmpeg print to the terminal), and a truncated file, a
full disk or a failed encoder must end in one line naming the cause.
"""
from __future__ import annotations

import math
import numbers
import os
import re
from fractions import Fraction
from functools import lru_cache

from lbganim.errors import LbganimError


@lru_cache(maxsize=1)
def ffmpeg_exe() -> str:
    """The ffmpeg binary of imageio-ffmpeg."""
    import imageio_ffmpeg

    return imageio_ffmpeg.get_ffmpeg_exe()


@lru_cache(maxsize=1)
def ffmpeg_is_modern() -> bool:
    """ffmpeg >= 5.1: ``-fps_mode`` and ``-loglevel level+info`` exist."""
    import imageio_ffmpeg

    try:
        m = re.search(r"(\d+)\.(\d+)", imageio_ffmpeg.get_ffmpeg_version())
    except Exception:  # noqa: BLE001
        m = None
    return not (m and (int(m.group(1)), int(m.group(2))) < (5, 1))


def file_arg(path) -> str:
    """A file name ffmpeg cannot mistake for an option (``-x.mp4``) or a protocol (``a:b.mp4``)."""
    return "file:" + os.fspath(path)


#: frame rates the encoders take (a GIF frame lasts at most 655.35 s; ffmpeg wants rates
#: that are exact fractions with denominators it can store)
FPS_RANGE = (0.01, 1000.0)


def check_fps(fps, where, *, optional=False):
    """A frame rate in :data:`FPS_RANGE` (a number or a Fraction); None passes when ``optional``."""
    if fps is None and optional:
        return None
    lo, hi = FPS_RANGE
    if isinstance(fps, bool) or not isinstance(fps, (numbers.Real, Fraction)) \
            or not math.isfinite(float(fps)) or not lo <= float(fps) <= hi:
        raise LbganimError(f"{where}: fps must be a number in [{lo:g}, {hi:g}], got {fps!r}")
    return fps


def check_size(size, where):
    """None, or a (width, height) pair of positive integers."""
    if size is None:
        return None
    if (isinstance(size, (tuple, list)) and len(size) == 2
            and all(isinstance(v, numbers.Integral) and not isinstance(v, bool) and v >= 1 for v in size)):
        return int(size[0]), int(size[1])
    raise LbganimError(f"{where}: size must be a (width, height) pair of positive integers, got {size!r}")
