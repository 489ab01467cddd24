"""Spatial measures of a point set on the unit torus (or square): exact nearest-neighbour
distances and the normalised spacings δ_min, δ_avg (see :mod:`.pointset`)."""
from __future__ import annotations

import math

import numba
import numpy as np

from lbganim.errors import LbganimError
from lbganim.kernels._jit import pjit


def _as_points(xy, name: str = "xy") -> np.ndarray:
    arr = np.asarray(xy, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise LbganimError(f"{name} must have shape (N, 2), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise LbganimError(f"{name} contains non-finite coordinates")
    return arr


@pjit
def _nn_kernel(x, y, cellx, celly, order, start, g, h, periodic, out_d2):
    """Squared nearest-neighbour distance of every point, grid searched ring by ring.

    x, y : (N,) float64 coordinates; cellx, celly : (N,) int64 cell of each
    point; order : (N,) int64 points sorted by cell ``celly * g + cellx``;
    start : (g*g + 1,) int64 offsets of each cell in ``order``; h : cell size;
    periodic : unit torus metric and wrapped cells.  out_d2 : (N,) float64.
    After rings 0..rho are searched, every point not yet seen is at least
    rho*h away, so the search stops as soon as the best distance is <= rho*h.
    """
    n = x.shape[0]
    for i in numba.prange(n):
        xi = x[i]
        yi = y[i]
        cx = cellx[i]
        cy = celly[i]
        best = np.inf
        rho = 0
        while True:
            for dy in range(-rho, rho + 1):
                step = 1 if (dy == -rho or dy == rho or rho == 0) else 2 * rho
                for dx in range(-rho, rho + 1, step):
                    qx = cx + dx
                    qy = cy + dy
                    if periodic:
                        qx %= g
                        qy %= g
                    elif qx < 0 or qx >= g or qy < 0 or qy >= g:
                        continue
                    c = qy * g + qx
                    for t in range(start[c], start[c + 1]):
                        j = order[t]
                        if j == i:
                            continue
                        ddx = abs(x[j] - xi)
                        ddy = abs(y[j] - yi)
                        if periodic:
                            if ddx > 0.5:
                                ddx = 1.0 - ddx
                            if ddy > 0.5:
                                ddy = 1.0 - ddy
                        d2 = ddx * ddx + ddy * ddy
                        if d2 < best:
                            best = d2
            reach = rho * h
            if best <= reach * reach:
                break
            if periodic:
                if 2 * rho + 1 >= g:
                    break
            elif rho >= g:
                break
            rho += 1
        out_d2[i] = best


def nn_distances(xy, periodic: bool = True) -> np.ndarray:
    """Exact nearest-neighbour distance of every point.

    Uses a uniform grid of about 2 points per bucket (with wrap-around on the
    torus) searched ring by ring until no unseen point can be closer, so the
    result is exact, in about O(N) for well-spread sets.

    Parameters
    ----------
    xy : array_like, shape (N, 2), float
        Points.  With ``periodic=True`` they live on the unit torus (coordinates
        are reduced modulo 1); otherwise any finite coordinates in the plane.
    periodic : bool, optional
        Torus metric ``|d| -> min(|d|, 1 - |d|)`` per axis (default), or the
        plain Euclidean distance.

    Returns
    -------
    ndarray, shape (N,), float64
        Distance from each point to its nearest other point (0 for duplicate
        points, ``inf`` when N = 1).
    """
    pts = _as_points(xy)
    n = pts.shape[0]
    out = np.empty(n, dtype=np.float64)
    if n == 0:
        return out
    g = max(1, int(math.sqrt(n / 2.0)))
    if periodic:
        x = np.mod(pts[:, 0], 1.0)
        y = np.mod(pts[:, 1], 1.0)
        h = 1.0 / g
        ux, uy = x, y
    else:
        x = np.ascontiguousarray(pts[:, 0])
        y = np.ascontiguousarray(pts[:, 1])
        lo_x, lo_y = x.min(), y.min()
        extent = max(x.max() - lo_x, y.max() - lo_y)
        if extent <= 0.0:  # all points coincide
            out[:] = 0.0 if n > 1 else np.inf
            return out
        h = extent / g
        ux = (x - lo_x) / extent
        uy = (y - lo_y) / extent
    cellx = np.minimum((ux * g).astype(np.int64), g - 1)
    celly = np.minimum((uy * g).astype(np.int64), g - 1)
    cell = celly * g + cellx
    order = np.argsort(cell, kind="stable").astype(np.int64)
    start = np.zeros(g * g + 1, dtype=np.int64)
    np.cumsum(np.bincount(cell, minlength=g * g), out=start[1:])
    d2 = np.empty(n, dtype=np.float64)
    _nn_kernel(x, y, cellx, celly, order, start, g, float(h), bool(periodic), d2)
    np.sqrt(d2, out=out)
    return out


def d_max(n_points: int) -> float:
    """Largest possible minimum distance of N points in unit area, ``sqrt(2/(√3 N))``.

    The nearest-neighbour distance of a hexagonal packing with N points per
    unit area (Schlömer et al. 2011); the normaliser of δ_min and δ_avg.
    """
    if n_points < 1:
        raise LbganimError("n_points must be >= 1")
    return math.sqrt(2.0 / (math.sqrt(3.0) * n_points))


def _nn_over_dmax(xy, periodic: bool, who: str) -> np.ndarray:
    """Nearest-neighbour distances in units of d_max(N), for δ_min and δ_avg."""
    pts = _as_points(xy)
    if pts.shape[0] < 2:
        raise LbganimError(f"{who} needs at least two points")
    return nn_distances(pts, periodic) / d_max(pts.shape[0])


def delta_min(xy, periodic: bool = True) -> float:
    """Global minimum distance δ_min = min_i nn_i / d_max(N) (Schlömer et al. 2011).

    Parameters
    ----------
    xy : array_like, shape (N, 2), float, N >= 2
        Points in the unit torus.
    periodic : bool, optional
        Torus metric (default).

    Returns
    -------
    float
        1 for a hexagonal lattice, ``a / d_max`` (≈ 0.93 a√N) for a square
        grid of spacing a, ≈ 0.75 for good blue noise, small for white noise.
    """
    return float(_nn_over_dmax(xy, periodic, "delta_min").min())


def delta_avg(xy, periodic: bool = True) -> float:
    """Average minimum distance δ_avg = mean_i nn_i / d_max(N) (Schlömer et al. 2011).

    Parameters
    ----------
    xy : array_like, shape (N, 2), float, N >= 2
        Points in the unit torus.
    periodic : bool, optional
        Torus metric (default).

    Returns
    -------
    float
        1 for a hexagonal lattice; ≈ 0.8-0.9 for blue noise, ≈ 0.47 for white
        noise (whose mean nn distance is ``1/(2√N)``).
    """
    return float(_nn_over_dmax(xy, periodic, "delta_avg").mean())

