"""Dense optical flow providers and point advection.

Conventions (see ``DESIGN.md``, "Contracts"):

* Points are in continuous pixel coordinates: (0, 0) is the top-left corner,
  x to the right, y down; pixel (row r, column c) covers [c, c+1) x [r, r+1)
  and has its centre at (c + 0.5, r + 0.5). OpenCV puts pixel centres at
  integers, so array index (r, c) <-> position (c + 0.5, r + 0.5).
* A flow is a float32 array (H, W, 2), the FORWARD flow from frame t to frame
  t+1 on frame t's grid, in OpenCV's layout: ``flow[r, c] = (dx, dy)`` of the
  pixel whose centre is (c + 0.5, r + 0.5).
* A point moves by the forward flow sampled bilinearly at its own position:
  ``p' = p + F(p)``.

The animation loop needs one call per frame::

    provider = make_flow("dis-fast")                  # or ZoomFlow(...)
    xy = provider.move(xy, grey_prev, grey_next, frame_index=t)

Image providers compute a dense flow from the two frames and advect with it;
analytic providers (``needs_frames = False``) ignore the frames and move the
points by their exact per-point formula. ``provider(prev, next)`` gives the
dense flow of any provider, for metrics and tests.
"""
from __future__ import annotations

import abc
import math
import numbers

import cv2
import numpy as np

from .errors import LbganimError
from .params import FLOW_METHODS  # the parameter table names the methods
from .kernels.advect import sample_flow_bilinear

__all__ = [
    "FLOW_METHODS",
    "FlowProvider",
    "OpenCVFlow",
    "DISFlow",
    "FarnebackFlow",
    "TVL1Flow",
    "AnalyticFlow",
    "ZoomFlow",
    "TranslateFlow",
    "make_flow",
    "advect",
    "sample_flow",
    "inside",
    "upsample_flow",
]

#: Method names accepted by :func:`make_flow`.


# --------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------

def _check_scale(scale):
    """Return ``scale`` as a float in (0, 1] or raise LbganimError."""
    if isinstance(scale, bool) or not isinstance(scale, numbers.Real):
        raise LbganimError(f"flow_scale must be a number in (0, 1], got {scale!r}")
    s = float(scale)
    if not (0.0 < s <= 1.0):  # also rejects NaN
        raise LbganimError(f"flow_scale must be in (0, 1], got {scale!r}")
    return s


def _check_frames(prev, next_, who):
    """Validate a pair of flow-provider inputs: 2-D uint8 arrays of one shape.

    Returns C-contiguous views/copies (OpenCV's DIS asserts continuity).
    """
    for label, img in (("prev", prev), ("next", next_)):
        if not isinstance(img, np.ndarray):
            raise LbganimError(f"{who}: {label} frame must be a numpy array, got {type(img).__name__}")
        if img.ndim != 2 or img.dtype != np.uint8:
            raise LbganimError(
                f"{who}: {label} frame must be 2-D uint8 (H, W) grey, got {img.dtype} {img.shape}"
                " (use lbganim.image.grey_u8)"
            )
        if img.shape[0] < 1 or img.shape[1] < 1:
            raise LbganimError(f"{who}: {label} frame is empty {img.shape}")
    if prev.shape != next_.shape:
        raise LbganimError(f"{who}: frame shapes differ: prev {prev.shape} vs next {next_.shape}")
    return np.ascontiguousarray(prev), np.ascontiguousarray(next_)


def _check_xy(xy):
    """Points as a C-contiguous float64 (N, 2) array of finite values."""
    try:
        arr = np.ascontiguousarray(xy, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise LbganimError(f"points must be a numeric (N, 2) array: {exc}") from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise LbganimError(f"points must have shape (N, 2), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise LbganimError("points contain NaN or infinite coordinates")
    return arr


def _check_flow(flow):
    """A dense flow as a C-contiguous float32 (H, W, 2) array of finite values."""
    if not isinstance(flow, np.ndarray):
        raise LbganimError(f"flow must be a numpy array, got {type(flow).__name__}")
    if flow.ndim != 3 or flow.shape[2] != 2 or flow.shape[0] < 1 or flow.shape[1] < 1:
        raise LbganimError(f"flow must have shape (H, W, 2), got {flow.shape}")
    if not np.issubdtype(flow.dtype, np.floating):
        raise LbganimError(f"flow must be floating point (float32), got {flow.dtype}")
    arr = np.ascontiguousarray(flow, dtype=np.float32)
    if not np.isfinite(arr).all():
        raise LbganimError("flow contains NaN or infinite vectors")
    return arr


def _check_size(width, height, who):
    for label, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < 1:
            raise LbganimError(f"{who}: {label} must be a positive integer, got {v!r}")
    return int(width), int(height)


# --------------------------------------------------------------------------
# point operations
# --------------------------------------------------------------------------

def sample_flow(xy, flow):
    """Sample a dense flow bilinearly at point positions.

    Parameters
    ----------
    xy : array_like, float (N, 2)
        Points in continuous pixel coordinates (pixel centres at +0.5).
    flow : ndarray, float32 (H, W, 2)
        Dense flow in OpenCV layout (``flow[r, c]`` belongs to the point
        (c + 0.5, r + 0.5)).

    Returns
    -------
    ndarray, float64 (N, 2)
        The (dx, dy) at each point. Outside the ring of pixel centres the
        nearest edge value is used (edge replication), so points in the outer
        half pixel or beyond the image get a finite, bounded vector.
    """
    return _sample(_check_xy(xy), _check_flow(flow))


def _sample(pts, fl):
    """Kernel call on validated inputs (float64 (N, 2), float32 (H, W, 2))."""
    out = np.empty_like(pts)
    if len(pts):
        sample_flow_bilinear(pts, fl, out)
    return out


def advect(xy, flow):
    """Move points by a forward dense flow: ``p' = p + F(p)``.

    Parameters
    ----------
    xy : array_like, float (N, 2)
        Points at frame t, continuous pixel coordinates.
    flow : ndarray, float32 (H, W, 2)
        Forward flow from frame t to frame t+1 on frame t's grid.

    Returns
    -------
    ndarray, float64 (N, 2)
        Points at frame t+1. They may leave the image; see :func:`inside`.
    """
    pts = _check_xy(xy)
    return pts + _sample(pts, _check_flow(flow))


def inside(xy, width, height):
    """Mask of points inside the image, [0, width) x [0, height).

    Parameters
    ----------
    xy : array_like, float (N, 2)
    width, height : int
        Image size in pixels.

    Returns
    -------
    ndarray, bool (N,)
    """
    pts = np.asarray(xy, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise LbganimError(f"points must have shape (N, 2), got {pts.shape}")
    x = pts[:, 0]
    y = pts[:, 1]
    # NaN compares False, so a NaN point is "outside".
    return (x >= 0.0) & (x < width) & (y >= 0.0) & (y < height)


# --------------------------------------------------------------------------
# provider interface
# --------------------------------------------------------------------------

class FlowProvider(abc.ABC):
    """A source of forward flow between consecutive frames.

    Attributes
    ----------
    name : str
        Short name, e.g. ``"dis-fast"`` or ``"zoom"``.
    needs_frames : bool
        False for analytic flows: :meth:`move` may then be called with
        ``prev = next = None`` so the caller can skip making grey frames.
    """

    name: str = "flow"
    needs_frames: bool = True

    @abc.abstractmethod
    def __call__(self, prev, next, frame_index=0):
        """Dense forward flow from ``prev`` (frame t) to ``next`` (frame t+1).

        Parameters
        ----------
        prev, next : ndarray, uint8 (H, W)
            Grey frames t and t+1 (analytic providers may accept None).
        frame_index : int
            t; used by time-dependent analytic flows, ignored otherwise.

        Returns
        -------
        ndarray, float32 (H, W, 2), C-contiguous
        """

    def move(self, xy, prev, next, frame_index=0):
        """Advect points from frame t to frame t+1: ``p + F(p)``.

        Parameters
        ----------
        xy : array_like, float (N, 2)
        prev, next : ndarray, uint8 (H, W) or None (analytic providers)
        frame_index : int

        Returns
        -------
        ndarray, float64 (N, 2)
        """
        return advect(xy, self(prev, next, frame_index))

    def __repr__(self):
        return f"<{type(self).__name__} {self.name}>"


class OpenCVFlow(FlowProvider):
    """Base for providers that estimate flow from two grey frames with OpenCV.

    Parameters
    ----------
    scale : float in (0, 1]
        ``flow_scale``: the flow is computed on frames resized by this factor
        and resized back to full resolution, vectors multiplied by 1/scale.
    """

    #: smallest frame side (after ``scale``) the method accepts
    min_side = 1

    def __init__(self, scale=1.0):
        self.scale = _check_scale(scale)

    @abc.abstractmethod
    def _compute(self, prev, next):
        """Flow on already validated, possibly downscaled, uint8 frames."""

    def check_size(self, w: int, h: int) -> tuple[int, int]:
        """The (W, H) the flow is computed at for w x h frames; an error if too small
        (callers check before any work)."""
        sw, sh = w, h
        if self.scale < 1.0:
            sw = max(1, int(round(w * self.scale)))
            sh = max(1, int(round(h * self.scale)))
        if min(sw, sh) < self.min_side:
            raise LbganimError(
                f"{self.name}: frames must be at least {self.min_side} px on each side after "
                f"flow_scale {self.scale:g}, got {sw}x{sh}"
            )
        return sw, sh

    def __call__(self, prev, next, frame_index=0):
        prev, next = _check_frames(prev, next, self.name)
        h, w = prev.shape
        sw, sh = self.check_size(w, h)
        if (sw, sh) != (w, h):
            # INTER_AREA: proper low-pass for downscaling, so the small frames
            # do not alias (aliasing makes flow estimation fail on fine texture).
            prev = cv2.resize(prev, (sw, sh), interpolation=cv2.INTER_AREA)
            next = cv2.resize(next, (sw, sh), interpolation=cv2.INTER_AREA)
        try:
            flow = self._compute(prev, next)
        except cv2.error as exc:
            msg = str(exc).strip().splitlines()
            raise LbganimError(f"{self.name}: OpenCV failed on {sw}x{sh} frames: {msg[-1] if msg else exc}") from None
        if (sw, sh) != (w, h):
            flow = upsample_flow(flow, w, h)
        return np.ascontiguousarray(flow, dtype=np.float32)

    def __repr__(self):
        return f"<{type(self).__name__} {self.name} scale={self.scale:g}>"


def upsample_flow(flow, width, height):
    """Resize a flow field computed on a smaller grid to (height, width).

    Parameters
    ----------
    flow : ndarray, float32 (h, w, 2)
        Flow on the small grid, vectors in small-grid pixels.
    width, height : int
        Target size.

    Returns
    -------
    ndarray, float32 (height, width, 2)
        Vectors in target pixels.

    Notes
    -----
    ``cv2.resize`` maps destination centre (c + 0.5) to source position
    (c + 0.5) * w / width, i.e. it aligns pixel *corners* of the two grids, which
    is exactly our continuous-coordinate convention scaled by w / width. So a
    bilinear resize samples the small flow at the right place (edge replicated
    at the borders) and only the vector lengths need rescaling, per axis since
    rounding can make the two axis factors differ slightly.
    """
    h, w = flow.shape[:2]
    up = cv2.resize(flow, (width, height), interpolation=cv2.INTER_LINEAR)
    up[:, :, 0] *= np.float32(width / w)
    up[:, :, 1] *= np.float32(height / h)
    return up


_DIS_PRESETS = {
    "ultrafast": cv2.DISOpticalFlow_PRESET_ULTRAFAST,
    "fast": cv2.DISOpticalFlow_PRESET_FAST,
    "medium": cv2.DISOpticalFlow_PRESET_MEDIUM,
}


def _dis_coarsest_scale(w, h, patch):
    """OpenCV's own choice of DIS coarsest pyramid level for a w x h frame.

    Same expression as ``dis_flow.cpp`` (C ``(int)`` truncates toward zero,
    as Python's ``int`` does).
    """
    a = int(math.log(max(w, h) / (4.0 * patch)) / math.log(2.0) + 0.5)
    b = int(math.log(min(w, h) / patch) / math.log(2.0))
    return min(a, b)


class DISFlow(OpenCVFlow):
    """OpenCV's Dense Inverse Search flow (Kroeger et al. 2016).

    Parameters
    ----------
    preset : {"ultrafast", "fast", "medium"}
    scale : float in (0, 1]
        ``flow_scale``, see :class:`OpenCVFlow`.
    """

    def __init__(self, preset="fast", scale=1.0):
        super().__init__(scale)
        if preset not in _DIS_PRESETS:
            raise LbganimError(f"unknown DIS preset {preset!r}; valid: {', '.join(_DIS_PRESETS)}")
        self.preset = preset
        self.name = f"dis-{preset}"
        self._dis = cv2.DISOpticalFlow_create(_DIS_PRESETS[preset])
        self._patch = self._dis.getPatchSize()
        self._finest = self._dis.getFinestScale()
        # OpenCV raises for frames whose sides are both < 12 and needs a patch to fit.
        self.min_side = max(12, self._patch)

    def _compute(self, prev, next):
        h, w = prev.shape
        coarsest = _dis_coarsest_scale(w, h, self._patch)
        if coarsest < 0:
            raise LbganimError(f"{self.name}: frames of {w}x{h} are too small for DIS")
        # When the frame is so small that OpenCV's coarsest level is finer than
        # the preset's finest, OpenCV 5.1 re-picks the levels from the width
        # alone, which reads out of bounds (segfault) on wide, short frames and
        # silently changes this object's settings. Lowering the finest level
        # for such frames keeps OpenCV on its safe path.
        finest = min(self._finest, coarsest)
        if self._dis.getFinestScale() != finest:
            self._dis.setFinestScale(finest)
        return self._dis.calc(prev, next, None)


class FarnebackFlow(OpenCVFlow):
    """OpenCV's Farneback polynomial-expansion flow.

    Five pyramid levels at ratio 0.5 (large motions), a 15 px averaging
    window, 3 iterations per level, polyN 5 with polySigma 1.1 (OpenCV's
    recommended pair). Known weakness: near-zero flow in flat regions.
    """

    name = "farneback"

    def __init__(self, scale=1.0):
        super().__init__(scale)
        self._fb = cv2.FarnebackOpticalFlow_create(
            numLevels=5, pyrScale=0.5, fastPyramids=False, winSize=15,
            numIters=3, polyN=5, polySigma=1.1, flags=0,
        )

    def _compute(self, prev, next):
        return self._fb.calc(prev, next, None)


class TVL1Flow(OpenCVFlow):
    """Dual TV-L1 flow from opencv-contrib (``cv2.optflow``); accurate, slow."""

    name = "tvl1"

    def __init__(self, scale=1.0):
        super().__init__(scale)
        optflow = getattr(cv2, "optflow", None)
        create = getattr(optflow, "DualTVL1OpticalFlow_create", None)
        if create is None:
            raise LbganimError(
                "tvl1 flow needs cv2.optflow.DualTVL1OpticalFlow_create from "
                "opencv-contrib-python(-headless); it is not available in this OpenCV"
            )
        self._tvl1 = create()

    def _compute(self, prev, next):
        return self._tvl1.calc(prev, next, None)


def make_flow(method, *, scale=1.0):
    """Build the flow provider named ``method``.

    Parameters
    ----------
    method : str
        One of :data:`FLOW_METHODS`.
    scale : float in (0, 1]
        ``flow_scale``: compute on frames downscaled by this factor.

    Returns
    -------
    FlowProvider
    """
    if method in ("dis-ultrafast", "dis-fast", "dis-medium"):
        return DISFlow(method[4:], scale=scale)
    if method == "farneback":
        return FarnebackFlow(scale=scale)
    if method == "tvl1":
        return TVL1Flow(scale=scale)
    raise LbganimError(f"unknown flow method {method!r}; valid: {', '.join(FLOW_METHODS)}")


# --------------------------------------------------------------------------
# analytic flows
# --------------------------------------------------------------------------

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
