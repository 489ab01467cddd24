"""The protocol every raster frame sink follows (:mod:`lbganim.io.sinks`)."""
from __future__ import annotations

import os

import numpy as np

from lbganim.errors import LbganimError
from lbganim.io.ffmpeg import check_size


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
