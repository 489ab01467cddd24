"""Regional tone of a point set: the mass/ink ratio of each cell's neighbourhood.

A cell's own mass/ink ratio swings from cell to cell (a big cell beside a small one);
what the eye sees is the ink of a neighbourhood against its darkness. Both the cells'
masses and their dots' ink are splatted onto a coarse grid and blurred at the same
scale, so their ratio is the neighbourhood's mass over its ink, whatever the number
of dots under the blur: 1 where the tone is right, below 1 where there is too much ink
(a dark object that has left), above 1 where ink is missing.
"""
from __future__ import annotations

import math

import numpy as np


def regional_ratio(xy, mass, ink, width: int, height: int, sigma: float, which=None) -> np.ndarray:
    """float64 (N,) or (len(which),): blurred mass over blurred ink at each point (at the
    points ``which``, int indices, where given: an active set's).

    Parameters
    ----------
    xy : float64 (N, 2) cell sites; mass, ink : float64 (N,) each cell's mass and its
        dot's ink (pixel^2 units); sigma : the blur in pixels (a few dot spacings).

    The splat and the gather are kernels (:mod:`lbganim.kernels.active`) with the same
    sums as ``numpy.add.at`` of the points' corner weights; the gather reads only the points
    asked for, so an iteration over a few active cells does not read the others.
    """
    import cv2

    from ..kernels.active import gather_bilinear, splat_bilinear

    n = len(xy)
    which = np.arange(n, dtype=np.int64) if which is None else np.ascontiguousarray(which, np.int64)
    if n == 0 or len(which) == 0:
        return np.zeros(len(which))
    block = max(1.0, sigma / 3.0)  # the blur spans three grid cells: smooth enough
    gw = max(1, int(math.ceil(width / block)))
    gh = max(1, int(math.ceil(height / block)))
    sx, sy = width / gw, height / gh
    xy = np.ascontiguousarray(xy, np.float64)
    g = np.empty((2, gw * gh))
    splat_bilinear(xy, np.ascontiguousarray(mass, np.float64), np.ascontiguousarray(ink, np.float64),
                   sx, sy, gw, gh, g[0], g[1])
    # blurred in float32 (twice as fast; the ratio needs six digits, not sixteen)
    blurred = [cv2.GaussianBlur(v.reshape(gh, gw).astype(np.float32), (0, 0), sigma / block,
                                borderType=cv2.BORDER_REFLECT).ravel().astype(np.float64) for v in g]
    m, k = np.empty(len(which)), np.empty(len(which))
    gather_bilinear(blurred[0], blurred[1], xy, which, sx, sy, gw, gh, m, k)
    return m / np.maximum(k, 1e-12)
