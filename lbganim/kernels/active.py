"""Kernels of an animation frame's tone rule: the regional tone's splat and gather, and the
tone-driven split/remove decisions.

(An active set's cell statistics are :func:`lbganim.kernels.voronoi.cell_stats_cached`
with the active sites as its ``visit`` list: the cells of the whole point set, bit-identical
to the same cells of a full pass.)
"""
import numpy as np

from ._jit import jit, jit_exact
from .lbg import KEEP, REMOVE, SPLIT, _hash01


@jit_exact
def _weights(x, y, sx, sy, gw, gh, idx, w):
    """The four bilinear corners of (x, y) on a grid whose cell (i, j) is centred at
    ((j + 0.5) sx, (i + 0.5) sy), written into ``idx`` (flat indices) and ``w`` (weights) in
    the order (0, 0), (0, 1), (1, 0), (1, 1) of (row, column), in the operations of
    numpy's bilinear splat (``tests/naive.py``)."""
    u = x / sx - 0.5
    v = y / sy - 0.5
    j0 = np.floor(u)
    i0 = np.floor(v)
    fu = u - j0
    fv = v - i0
    w[0] = (1 - fu) * (1 - fv)
    w[1] = fu * (1 - fv)
    w[2] = (1 - fu) * fv
    w[3] = fu * fv
    for k in range(4):
        i = min(max(int(i0) + k // 2, 0), gh - 1)
        j = min(max(int(j0) + k % 2, 0), gw - 1)
        idx[k] = i * gw + j


@jit_exact
def splat_bilinear(xy, a, b, sx, sy, gw, gh, out_a, out_b):
    """``out_a``, ``out_b`` (gh * gw,) float64, written: the points' values ``a`` and ``b``
    spread on the grid by their bilinear weights, added point by point, corner by corner
    (the order of ``numpy.add.at`` over the points' four corners in turn,
    ``tests/naive.py``). Both in one pass: the corners are found once a point."""
    for q in range(out_a.shape[0]):
        out_a[q] = 0.0
        out_b[q] = 0.0
    idx = np.empty(4, np.int64)
    w = np.empty(4)
    for p in range(xy.shape[0]):
        _weights(xy[p, 0], xy[p, 1], sx, sy, gw, gh, idx, w)
        for k in range(4):
            out_a[idx[k]] += w[k] * a[p]
            out_b[idx[k]] += w[k] * b[p]


@jit_exact
def gather_bilinear(grid_a, grid_b, xy, which, sx, sy, gw, gh, out_a, out_b):
    """``out_a[m]``, ``out_b[m]`` (float64), written: ``grid_a`` and ``grid_b`` (gh * gw,)
    read bilinearly at point ``which[m]`` of ``xy``, the corners summed in order."""
    idx = np.empty(4, np.int64)
    w = np.empty(4)
    for m in range(which.shape[0]):
        p = which[m]
        _weights(xy[p, 0], xy[p, 1], sx, sy, gw, gh, idx, w)
        acc_a = grid_a[idx[0]] * w[0]
        acc_b = grid_b[idx[0]] * w[0]
        for k in range(1, 4):
            acc_a += grid_a[idx[k]] * w[k]
            acc_b += grid_b[idx[k]] * w[k]
        out_a[m] = acc_a
        out_b[m] = acc_b


@jit
def tone_decide(decision, ratio, regional, ids, seed, counter, tolerance, gain):
    """Births and deaths where the tone of a region is off (KEEP cells only, in place).

    ``regional`` is the mass/ink ratio of each cell's neighbourhood, ``ratio`` the
    cell's own. Where the neighbourhood carries too little ink (regional > 1 +
    tolerance) the cells fuller than their neighbourhood are split, where too much
    (regional < 1 - tolerance) the emptier ones are removed, each with probability
    ``gain * 2 |regional - 1|`` (about half the cells are candidates, so gain 1 would
    correct the whole error at once) by a coin keyed on (seed, id, counter). Within
    the tolerance nothing changes: no churn where the tone is right.
    """
    for i in range(decision.shape[0]):
        if decision[i] != KEEP:
            continue
        r = regional[i]
        q = ratio[i]
        if r > 1.0 + tolerance and q > r:
            if _hash01(seed ^ 0x2545F4914F6CDD1D, ids[i], counter) < gain * 2.0 * (r - 1.0):
                decision[i] = SPLIT
        elif r < 1.0 - tolerance and q < r:
            if _hash01(seed ^ 0x2545F4914F6CDD1D, ids[i], counter) < gain * 2.0 * (1.0 - r):
                decision[i] = REMOVE
