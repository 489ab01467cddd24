"""k nearest neighbours of points in 3-D on a uniform grid (numba), for the surface sampler.

The sampler asks for the ~12 nearest seeds of every seed once an iteration. A grid of
cells about a point spacing wide answers it from the cells around each point; that is
about as fast as scipy's k-d tree and spares its import (0.37 s of CPU, most of it
scipy.sparse, measured on the 2-core machine), which would be a tenth of a bunny remesh.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from ..kernels._jit import jit, pjit

#: the grid has at most this many cells per point (a wider cell above it)
MAX_CELLS_PER_POINT = 8


@jit
def _build(P, lo, h, dims, start, order):
    """Counting sort of the points into the grid's cells (x fastest)."""
    n = P.shape[0]
    nx, ny, nz = dims[0], dims[1], dims[2]
    count = np.zeros(nx * ny * nz, np.int64)
    cell = np.empty(n, np.int64)
    for i in range(n):
        ix = min(max(int((P[i, 0] - lo[0]) / h), 0), nx - 1)
        iy = min(max(int((P[i, 1] - lo[1]) / h), 0), ny - 1)
        iz = min(max(int((P[i, 2] - lo[2]) / h), 0), nz - 1)
        cell[i] = (iz * ny + iy) * nx + ix
        count[cell[i]] += 1
    start[0] = 0
    for b in range(nx * ny * nz):
        start[b + 1] = start[b] + count[b]
        count[b] = start[b]
    for i in range(n):
        order[count[cell[i]]] = i
        count[cell[i]] += 1


@jit
def _scan(qx, qy, qz, P, start, order, b, k, idx, d2, cnt):
    """Offer the points of cell b to the sorted best list; returns the new count."""
    for s in range(start[b], start[b + 1]):
        j = order[s]
        dx = P[j, 0] - qx
        dy = P[j, 1] - qy
        dz = P[j, 2] - qz
        d = dx * dx + dy * dy + dz * dz
        if cnt == k and not d < d2[k - 1]:
            continue
        a = cnt if cnt < k else k - 1
        while a > 0 and d2[a - 1] > d:
            d2[a] = d2[a - 1]
            idx[a] = idx[a - 1]
            a -= 1
        d2[a] = d
        idx[a] = j
        if cnt < k:
            cnt += 1
    return cnt


@pjit
def _knn(Q, P, lo, h, dims, start, order, k, out_idx, out_d2):
    nx, ny, nz = dims[0], dims[1], dims[2]
    rmax = max(nx, max(ny, nz))
    for q in numba.prange(Q.shape[0]):
        idx = out_idx[q]
        d2 = out_d2[q]
        for a in range(k):
            idx[a] = -1
            d2[a] = np.inf
        qx, qy, qz = Q[q, 0], Q[q, 1], Q[q, 2]
        fx = (qx - lo[0]) / h
        fy = (qy - lo[1]) / h
        fz = (qz - lo[2]) / h
        cx = min(max(int(math.floor(fx)), 0), nx - 1)
        cy = min(max(int(math.floor(fy)), 0), ny - 1)
        cz = min(max(int(math.floor(fz)), 0), nz - 1)
        cnt = 0
        for r in range(rmax + 1):
            # the shell of cells at Chebyshev distance r from the query's cell
            for iz in range(max(cz - r, 0), min(cz + r, nz - 1) + 1):
                ez = iz == cz - r or iz == cz + r
                for iy in range(max(cy - r, 0), min(cy + r, ny - 1) + 1):
                    ey = ez or iy == cy - r or iy == cy + r
                    if ey:
                        for ix in range(max(cx - r, 0), min(cx + r, nx - 1) + 1):
                            cnt = _scan(qx, qy, qz, P, start, order, (iz * ny + iy) * nx + ix,
                                        k, idx, d2, cnt)
                    else:
                        for ix in (cx - r, cx + r):
                            if 0 <= ix < nx:
                                cnt = _scan(qx, qy, qz, P, start, order,
                                            (iz * ny + iy) * nx + ix, k, idx, d2, cnt)
            if cnt == k:
                # every point not seen lies outside the scanned block of cells (a side of
                # the block at the grid's edge has nothing beyond it)
                gap = np.inf
                if cx - r > 0:
                    gap = min(gap, fx - (cx - r))
                if cx + r < nx - 1:
                    gap = min(gap, cx + r + 1 - fx)
                if cy - r > 0:
                    gap = min(gap, fy - (cy - r))
                if cy + r < ny - 1:
                    gap = min(gap, cy + r + 1 - fy)
                if cz - r > 0:
                    gap = min(gap, fz - (cz - r))
                if cz + r < nz - 1:
                    gap = min(gap, cz + r + 1 - fz)
                if gap == np.inf or d2[k - 1] <= (gap * h) ** 2:
                    break


class Grid:
    """Points (float64 (N, 3)) in a grid of cells about ``h`` wide; :meth:`query` answers
    like scipy's ``cKDTree.query`` (squared distances, nearest first)."""

    def __init__(self, P, h, bounds=None):
        P = np.ascontiguousarray(P, dtype=np.float64)
        self.P = P
        if len(P):
            lo, hi = P.min(0), P.max(0)
        else:
            lo = hi = np.zeros(3)
        if bounds is not None:
            lo = np.minimum(lo, bounds[0])
            hi = np.maximum(hi, bounds[1])
        ext = np.maximum(hi - lo, 0.0)
        h = float(h) if h > 0 else 1.0
        cap = MAX_CELLS_PER_POINT * max(len(P), 1) + 8
        while np.prod(np.floor(ext / h) + 1.0) > cap:
            h *= 1.26
        self.h = h
        self.lo = lo.astype(np.float64)
        self.dims = (np.floor(ext / h) + 1).astype(np.int64)
        self.start = np.empty(int(np.prod(self.dims)) + 1, np.int64)
        self.order = np.empty(len(P), np.int64)
        _build(P, self.lo, self.h, self.dims, self.start, self.order)

    def query(self, Q, k):
        """(squared distances float64 (M, k), indices int64 (M, k)) of each query's k
        nearest points, nearest first; inf and -1 where there are fewer than k points."""
        Q = np.ascontiguousarray(Q, dtype=np.float64)
        idx = np.empty((len(Q), k), np.int64)
        d2 = np.empty((len(Q), k))
        if k > 0:
            _knn(Q, self.P, self.lo, self.h, self.dims, self.start, self.order, k, idx, d2)
        return d2, idx
