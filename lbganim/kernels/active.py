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
def _corner(x, y, sx, sy, gw, gh, k):
    """Corner ``k`` (0..3: (0, 0), (0, 1), (1, 0), (1, 1) in (row, column)) of the bilinear
    weights of (x, y) on a grid whose cell (i, j) is centred at ((j + 0.5) sx, (i + 0.5) sy):
    (flat index, weight), in the operations of numpy's bilinear splat (``tests/naive.py``)."""
    u = x / sx - 0.5
    v = y / sy - 0.5
    j0 = np.floor(u)
    i0 = np.floor(v)
    fu = u - j0
    fv = v - i0
    di = k // 2
    dj = k % 2
    if k == 0:
        w = (1 - fu) * (1 - fv)
    elif k == 1:
        w = fu * (1 - fv)
    elif k == 2:
        w = (1 - fu) * fv
    else:
        w = fu * fv
    i = min(max(int(i0) + di, 0), gh - 1)
    j = min(max(int(j0) + dj, 0), gw - 1)
    return i * gw + j, w


@jit_exact
def splat_bilinear(xy, values, sx, sy, gw, gh, out):
    """``out`` (gh * gw,) float64, written: the points' ``values`` spread on the grid by
    their bilinear weights, added point by point, corner by corner (the order of
    ``numpy.add.at`` over the points' four corners in turn, ``tests/naive.py``)."""
    for q in range(out.shape[0]):
        out[q] = 0.0
    for p in range(xy.shape[0]):
        v = values[p]
        for k in range(4):
            idx, w = _corner(xy[p, 0], xy[p, 1], sx, sy, gw, gh, k)
            out[idx] += w * v


@jit_exact
def gather_bilinear(grid, xy, which, sx, sy, gw, gh, out):
    """``out[m]`` (float64), written: ``grid`` (gh * gw,) read bilinearly at point
    ``which[m]`` of ``xy``, the corners summed in order."""
    for m in range(which.shape[0]):
        p = which[m]
        acc = 0.0
        for k in range(4):
            idx, w = _corner(xy[p, 0], xy[p, 1], sx, sy, gw, gh, k)
            if k == 0:
                acc = grid[idx] * w
            else:
                acc += grid[idx] * w
        out[m] = acc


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
