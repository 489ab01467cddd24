"""Dense optical flow providers and point advection.

Conventions (``docs/formats.md``, "Flow" and "Coordinates"):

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

    provider = make_flow("dis-fast")                  # or analytic.ZoomFlow(...)
    xy = provider.move(xy, grey_prev, grey_next, frame_index=t)

Image providers compute a dense flow from the two frames and advect with it;
analytic providers (``needs_frames = False``) ignore the frames and move the
points by their exact per-point formula. ``provider(prev, next)`` gives the
dense flow of any provider, for metrics and tests.

Here: the conventions' checks, sampling and advection, the provider protocol and
:func:`make_flow`; :mod:`lbganim.flow.opencv` holds the estimated flows (DIS, Farneback,
TV-L1), :mod:`lbganim.flow.analytic` the exact ones (zoom, translation).
"""
from __future__ import annotations

import abc
import numbers

import numpy as np

from ..errors import LbganimError
from ..params import FLOW_METHODS  # the parameter table names the methods
from ..kernels.advect import sample_flow_bilinear


#: Method names accepted by :func:`make_flow`.


# --------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------

#: the automatic flow scale (``flow_scale`` 0) keeps the flow at least this wide
AUTO_FLOW_WIDTH = 320


def _check_scale(scale):
    """Return ``scale`` as a float in [0, 1] (0: automatic) or raise LbganimError."""
    if isinstance(scale, bool) or not isinstance(scale, numbers.Real):
        raise LbganimError(f"flow_scale must be a number in [0, 1], got {scale!r}")
    s = float(scale)
    if not (0.0 <= s <= 1.0):  # also rejects NaN
        raise LbganimError(f"flow_scale must be in [0, 1] (0: automatic), got {scale!r}")
    return s


def auto_flow_scale(width: int, height: int | None = None, min_side: int = 1) -> float:
    """``flow_scale`` 0's scale for frames ``width`` px wide: 1/k for the largest whole k
    that keeps the flow at least :data:`AUTO_FLOW_WIDTH` px wide (and, given the
    ``height``, at least ``min_side`` px high: a wide strip of a video keeps what its
    method needs).

    DIS-fast's patches are 8 flow pixels: on a coarser grid each sees more of the
    picture, and its flow is smoother where the frames show little texture. Against the
    flow at 640 px wide (``python -m lbganim.bench.tone``, tone against stills max / mean):
    a 1280x720 pan 1.12 / 1.07 -> 1.10 / 1.05 at a quarter, a dark 640x360 pan 1.07 / 1.01
    -> 1.05 / 0.99 at half, 1920x1080 the same, id survival the same; the tone flicker
    measured with one reference flow the same on static-camera walkers (1.18 -> 1.21 at
    1280x720, 1.44 at 768x432 both) and 2.21 -> 2.01 on the static 768x576 clip; and DIS
    costs about a quarter (8 ms less CPU a frame at 1280x720). Whole factors keep the
    area resampling exact."""
    k = int(width) // AUTO_FLOW_WIDTH
    if height is not None:
        k = min(k, int(height) // max(int(min_side), 1))
    return 1.0 / max(1, k)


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
                " (use lbganim.io.image.grey_u8)"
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
    _check_shape(flow)
    arr = np.ascontiguousarray(flow, dtype=np.float32)
    if not np.isfinite(arr).all():
        raise LbganimError("flow contains NaN or infinite vectors")
    return arr


def _check_shape(flow):
    """A dense flow's type and shape: a floating (H, W, 2) numpy array."""
    if not isinstance(flow, np.ndarray):
        raise LbganimError(f"flow must be a numpy array, got {type(flow).__name__}")
    if flow.ndim != 3 or flow.shape[2] != 2 or flow.shape[0] < 1 or flow.shape[1] < 1:
        raise LbganimError(f"flow must have shape (H, W, 2), got {flow.shape}")
    if not np.issubdtype(flow.dtype, np.floating):
        raise LbganimError(f"flow must be floating point (float32), got {flow.dtype}")


def _check_size(width, height, who):
    for label, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < 1:
            raise LbganimError(f"{who}: {label} must be a positive integer, got {v!r}")
    return int(width), int(height)


# --------------------------------------------------------------------------
# point operations
# --------------------------------------------------------------------------

def sample_flow(xy, flow, *, check_flow=True, size=None):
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

    ``size`` (W, H): the frames' size, for a flow on a coarser grid of the same picture
    (:meth:`FlowProvider.field`: vectors in the frames' pixels, grid pixel (r, c)
    centred at ((c + 0.5) W / w, (r + 0.5) H / h)); the points are in the frames'
    coordinates. ``check_flow`` False: the flow is not scanned for non-finite vectors,
    the sampled vectors are (a whole 1280x720 field costs 1-2 ms, for a frame's dots
    that read a few percent of it; a non-finite vector at a point still raises).
    """
    pts = _check_xy(xy)
    if check_flow:
        fl = _check_flow(flow)
    else:
        _check_shape(flow)
        fl = np.ascontiguousarray(flow, dtype=np.float32)
    if size is not None and (fl.shape[1], fl.shape[0]) != tuple(size):
        pts = pts * np.array([fl.shape[1] / size[0], fl.shape[0] / size[1]])
    out = _sample(pts, fl)
    if not check_flow and not np.isfinite(out).all():
        raise LbganimError("flow contains NaN or infinite vectors")
    return out


def _sample(pts, fl):
    """Kernel call on validated inputs (float64 (N, 2), float32 (H, W, 2))."""
    out = np.empty_like(pts)
    if len(pts):
        sample_flow_bilinear(pts, fl, out)
    return out


def field_on_frames(flow, width, height):
    """A flow on a coarser grid (:meth:`FlowProvider.field`, vectors in the frames'
    pixels) resized bilinearly to the frames' (height, width) grid; a flow on that grid
    already is returned as it is."""
    if flow.shape[:2] == (height, width):
        return flow
    import cv2

    return cv2.resize(np.ascontiguousarray(flow, np.float32), (width, height), interpolation=cv2.INTER_LINEAR)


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

    def field(self, prev, next, frame_index=0):
        """The same flow on the grid it is computed on: float32 (h, w, 2), C-contiguous,
        vectors in the frames' pixels. The grid may be coarser than the frames (a flow
        computed on resized frames, not resized back); :func:`sample_flow` with ``size``
        reads it at the frames' coordinates. By default the frames' own grid
        (:meth:`__call__`)."""
        return self(prev, next, frame_index)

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


def make_flow(method, *, scale=1.0):
    """Build the flow provider named ``method``.

    Parameters
    ----------
    method : str
        One of :data:`FLOW_METHODS`.
    scale : float in [0, 1]
        ``flow_scale``: compute on frames downscaled by this factor (0: by
        :func:`auto_flow_scale` of the frames' width).

    Returns
    -------
    FlowProvider
    """
    from .opencv import DISFlow, FarnebackFlow, TVL1Flow

    if method in ("dis-ultrafast", "dis-fast", "dis-medium"):
        return DISFlow(method[4:], scale=scale)
    if method == "farneback":
        return FarnebackFlow(scale=scale)
    if method == "tvl1":
        return TVL1Flow(scale=scale)
    raise LbganimError(f"unknown flow method {method!r}; valid: {', '.join(FLOW_METHODS)}")
