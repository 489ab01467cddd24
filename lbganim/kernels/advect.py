"""Bilinear sampling of a dense flow field at sub-pixel point positions.

Validation (shapes, dtypes, finiteness) lives in :mod:`lbganim.flow`; this
module only computes.
"""
import numpy as np

from ._jit import jit


@jit
def sample_flow_bilinear(xy, flow, out):
    """Sample ``flow`` bilinearly at each point, clamping at the borders.

    Parameters
    ----------
    xy : float64 (N, 2)
        Finite point positions in continuous pixel coordinates: (0, 0) is the
        top-left corner of the image and pixel (r, c) has its centre at
        (c + 0.5, r + 0.5).
    flow : float32 (H, W, 2)
        Dense flow in OpenCV layout: ``flow[r, c]`` is the (dx, dy) vector of
        the pixel whose centre is (c + 0.5, r + 0.5). H, W >= 1.
    out : float64 (N, 2)
        Written with the sampled (dx, dy) of every point. Allocated by the
        caller; may not alias ``xy``.

    Notes
    -----
    Samples live on pixel centres, so in array-index terms the sample position
    is (x - 0.5, y - 0.5). Clamping that position to [0, W-1] x [0, H-1] is the
    same as bilinear interpolation with edge replication: points in the outer
    half pixel (or outside the image) get the nearest edge value instead of an
    extrapolation. Serial: a few loads a point, less than the cost of starting
    threads (a frame's dots are sampled once, beside the prefetch thread).
    """
    n = xy.shape[0]
    h = flow.shape[0]
    w = flow.shape[1]
    umax = w - 1.0
    vmax = h - 1.0
    for i in range(n):
        u = xy[i, 0] - 0.5
        v = xy[i, 1] - 0.5
        u = min(max(u, 0.0), umax)
        v = min(max(v, 0.0), vmax)
        # Lower corner; pinned one short of the last column/row so the upper
        # corner exists (the weight of the upper corner is then 1 at the edge).
        c0 = min(int(np.floor(u)), max(w - 2, 0))
        r0 = min(int(np.floor(v)), max(h - 2, 0))
        c1 = min(c0 + 1, w - 1)
        r1 = min(r0 + 1, h - 1)
        fu = u - c0
        fv = v - r0
        for k in range(2):
            top = (1.0 - fu) * flow[r0, c0, k] + fu * flow[r0, c1, k]
            bot = (1.0 - fu) * flow[r1, c0, k] + fu * flow[r1, c1, k]
            out[i, k] = (1.0 - fv) * top + fv * bot
