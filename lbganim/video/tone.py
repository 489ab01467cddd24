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


def _corners(xy, sx, sy, gw, gh):
    """Bilinear weights of points on a coarse grid whose cell (i, j) is centred at
    ((j + 0.5) sx, (i + 0.5) sy): four (flat index, weight) pairs per point."""
    u = xy[:, 0] / sx - 0.5
    v = xy[:, 1] / sy - 0.5
    j0 = np.floor(u)
    i0 = np.floor(v)
    fu = u - j0
    fv = v - i0
    j0 = j0.astype(np.int64)
    i0 = i0.astype(np.int64)
    out = []
    for di, dj, wgt in ((0, 0, (1 - fu) * (1 - fv)), (0, 1, fu * (1 - fv)),
                        (1, 0, (1 - fu) * fv), (1, 1, fu * fv)):
        i = np.clip(i0 + di, 0, gh - 1)
        j = np.clip(j0 + dj, 0, gw - 1)
        out.append((i * gw + j, wgt))
    return out


def regional_ratio(xy, mass, ink, width: int, height: int, sigma: float) -> np.ndarray:
    """float64 (N,): blurred mass over blurred ink at each point.

    Parameters
    ----------
    xy : float64 (N, 2) cell sites; mass, ink : float64 (N,) each cell's mass and its
        dot's ink (pixel^2 units); sigma : the blur in pixels (a few dot spacings).
    """
    import cv2

    n = len(xy)
    if n == 0:
        return np.zeros(0)
    block = max(1.0, sigma / 3.0)  # the blur spans three grid cells: smooth enough
    gw = max(1, int(math.ceil(width / block)))
    gh = max(1, int(math.ceil(height / block)))
    sx, sy = width / gw, height / gh
    corners = _corners(np.asarray(xy, np.float64), sx, sy, gw, gh)
    grids = []
    for values in (mass, ink):
        g = np.zeros(gw * gh)
        for idx, wgt in corners:
            g += np.bincount(idx, weights=wgt * values, minlength=gw * gh)
        g = cv2.GaussianBlur(g.reshape(gh, gw), (0, 0), sigma / block,
                             borderType=cv2.BORDER_REFLECT).ravel()
        grids.append(sum(g[idx] * wgt for idx, wgt in corners))
    m, k = grids
    return m / np.maximum(k, 1e-12)
