"""Flows known in closed form (frames not needed): the zoom about a point and a translation."""
from __future__ import annotations

import abc
import math
import numbers

import numpy as np

from ..errors import LbganimError
from . import FlowProvider, _check_size, _check_xy


class AnalyticFlow(FlowProvider):
    """A flow known in closed form; frames are not needed.

    Subclasses implement :meth:`flow_at` (exact, per point) and may set
    ``width``/``height`` so that ``provider(None, None)`` knows its grid.
    """

    needs_frames = False
    width = None
    height = None

    @abc.abstractmethod
    def flow_at(self, xy, frame_index=0):
        """Exact forward flow F(p) at points.

        Parameters
        ----------
        xy : array_like, float (N, 2)
        frame_index : int

        Returns
        -------
        ndarray, float64 (N, 2)
        """

    def dense(self, width, height, frame_index=0):
        """The flow on the pixel-centre grid of a width x height frame.

        Returns
        -------
        ndarray, float32 (height, width, 2)
            ``out[r, c] = F((c + 0.5, r + 0.5))``.
        """
        width, height = _check_size(width, height, self.name)
        xs = np.arange(width, dtype=np.float64) + 0.5
        ys = np.arange(height, dtype=np.float64) + 0.5
        gx, gy = np.meshgrid(xs, ys)
        pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
        return self.flow_at(pts, frame_index).astype(np.float32).reshape(height, width, 2)

    def __call__(self, prev=None, next=None, frame_index=0):
        if prev is not None:
            prev = np.asarray(prev)
            if prev.ndim < 2:
                raise LbganimError(f"{self.name}: prev frame must be (H, W), got {prev.shape}")
            height, width = prev.shape[:2]
            if self.width is not None and (width, height) != (self.width, self.height):
                raise LbganimError(
                    f"{self.name}: frame is {width}x{height} but the flow is for {self.width}x{self.height}"
                )
        elif self.width is not None:
            width, height = self.width, self.height
        else:
            raise LbganimError(f"{self.name}: a frame (or dense(width, height)) is needed to know the grid")
        return self.dense(width, height, frame_index)

    def move(self, xy, prev=None, next=None, frame_index=0):
        """Exact advection ``p + F(p)``; no dense field is built."""
        pts = _check_xy(xy)
        return pts + self.flow_at(pts, frame_index)


class ZoomFlow(AnalyticFlow):
    """Zoom about a fixed centre by ``s`` per frame: F(p) = (s - 1)(p - c).

    Content at p in frame t is at c + s (p - c) in frame t+1, so s > 1 zooms in.

    Parameters
    ----------
    center_xy : (float, float)
        Zoom centre c in continuous pixel coordinates (the image centre is
        (width / 2, height / 2)).
    scale_per_frame : float > 0
        s.
    width, height : int
        The frame grid, for :meth:`__call__`.
    """

    name = "zoom"

    def __init__(self, center_xy, scale_per_frame, width, height):
        c = np.asarray(center_xy, dtype=np.float64)
        if c.shape != (2,) or not np.isfinite(c).all():
            raise LbganimError(f"zoom centre must be two finite numbers, got {center_xy!r}")
        s = scale_per_frame
        if isinstance(s, bool) or not isinstance(s, numbers.Real) or not (math.isfinite(s) and s > 0):
            raise LbganimError(f"zoom scale_per_frame must be a finite number > 0, got {s!r}")
        self.center = c
        self.scale_per_frame = float(s)
        self.width, self.height = _check_size(width, height, self.name)

    def flow_at(self, xy, frame_index=0):
        pts = _check_xy(xy)
        return (self.scale_per_frame - 1.0) * (pts - self.center)

    def move(self, xy, prev=None, next=None, frame_index=0):
        # c + s (p - c): same value as p + F(p), with one rounding less.
        pts = _check_xy(xy)
        return self.center + self.scale_per_frame * (pts - self.center)


class TranslateFlow(AnalyticFlow):
    """Constant flow F(p) = (dx, dy); grid taken from the frame (or ``width``/``height``).

    Parameters
    ----------
    dx, dy : float
    width, height : int, optional
    """

    name = "translate"

    def __init__(self, dx, dy, width=None, height=None):
        d = np.asarray([dx, dy], dtype=np.float64)
        if not np.isfinite(d).all():
            raise LbganimError(f"translation must be finite, got ({dx!r}, {dy!r})")
        self.delta = d
        if width is not None or height is not None:
            self.width, self.height = _check_size(width, height, self.name)

    def flow_at(self, xy, frame_index=0):
        pts = _check_xy(xy)
        return np.broadcast_to(self.delta, pts.shape).copy()
