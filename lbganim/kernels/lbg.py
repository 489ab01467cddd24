"""The LBG decision and split step (paper Algorithm 1, section 3.3).

A cell is removed when its mass is below ``lower * ink``, split when above
``upper * ink``, otherwise its point is kept and moved to the centroid. The caller
turns the decisions into output offsets (a prefix sum) and this kernel writes the new
points, each cell into its own slots, so cells are independent. Each cell costs a few
flops: below about 10^5 cells starting threads costs more than the work, so both kernels
come serial and parallel (``*_parallel``) and the caller picks by size.
"""
import numba
import numpy as np

from ._jit import jit, jit_exact, pjit
from .voronoi import AREA, CX, CY, IXX, IXY, IYY, MASS, RIN

REMOVE, KEEP, SPLIT = 0, 1, 2


def _decide(stats, ink, lower, upper, allow_split, allow_remove, out):
    """Write REMOVE / KEEP / SPLIT (int8) per cell into ``out`` (N,).

    Empty cells (no area or no ink mass) are always removed: their site coincides with
    another or lies in a sliver no scanline reaches.
    """
    for i in numba.prange(stats.shape[0]):
        m = stats[i, MASS]
        if m <= 0.0 or stats[i, AREA] <= 0.0:
            out[i] = REMOVE
        elif allow_remove and m < lower * ink[i]:
            out[i] = REMOVE
        elif allow_split and m > upper * ink[i]:
            out[i] = SPLIT
        else:
            out[i] = KEEP


@jit
def _hash01(seed, a, b):
    """Counter-based uniform number in [0, 1): splitmix64 of (seed, a, b)."""
    z = np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15)
    z ^= np.uint64(a) * np.uint64(0xBF58476D1CE4E5B9)
    z ^= np.uint64(b) * np.uint64(0x94D049BB133111EB)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return np.float64(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


def _apply(stats, decision, offset, split_rank, ids, first_new_id, width, height, seed,
          iteration, out_xy, out_ids):
    """Write the next point set.

    Parameters
    ----------
    stats : float64 (N, N_STATS)
    decision : int8 (N,)
    offset : int64 (N,)
        Exclusive prefix sum of the number of points each cell emits (0, 1 or 2).
    split_rank : int64 (N,)
        Exclusive prefix sum of the split flags: a split's second child gets
        ``first_new_id + split_rank[i]``, the first child keeps the parent's id.
    ids : int64 (N,)
    out_xy : float64 (M, 2), out_ids : int64 (M,)
        Written.
    """
    margin = 1e-6 * max(width, height)
    for i in numba.prange(stats.shape[0]):
        d = decision[i]
        if d == REMOVE:
            continue
        cx = stats[i, CX]
        cy = stats[i, CY]
        o = offset[i]
        if d == KEEP:
            out_xy[o, 0] = cx
            out_xy[o, 1] = cy
            out_ids[o] = ids[i]
            continue
        # split the centroid along the cell's major axis (largest extent), by r/2 each
        # side, r the inscribed-circle radius (section 3.3)
        a = stats[i, IXX]
        b = stats[i, IXY]
        c = stats[i, IYY]
        theta = 0.5 * np.arctan2(2.0 * b, a - c)
        r = stats[i, RIN]
        if not r > 0.0:
            r = np.sqrt(stats[i, AREA] / np.pi)
        # a tiny deterministic jitter breaks the symmetry of perfectly regular cells
        theta += 0.02 * (_hash01(seed, ids[i], iteration) - 0.5)
        ux = np.cos(theta) * 0.5 * r
        uy = np.sin(theta) * 0.5 * r
        for k in range(2):
            sgn = 1.0 if k == 0 else -1.0
            out_xy[o + k, 0] = min(max(cx + sgn * ux, margin), width - margin)
            out_xy[o + k, 1] = min(max(cy + sgn * uy, margin), height - margin)
        out_ids[o] = ids[i]
        out_ids[o + 1] = first_new_id + split_rank[i]


@jit
def thin(decision, stats, ids, seed, counter, fraction):
    """Turn each SPLIT / REMOVE back into KEEP unless a coin keyed on (seed, id, counter)
    falls below ``fraction``: only some candidates change (Pelleg and Moore split half of
    them, paper 3.3), so identical neighbouring cells do not all flip together. Empty
    cells stay removed."""
    for i in range(decision.shape[0]):
        d = decision[i]
        if d == KEEP or stats[i, MASS] <= 0.0 or stats[i, AREA] <= 0.0:
            continue
        if _hash01(seed ^ 0x5DEECE66D, ids[i], counter) >= fraction:
            decision[i] = KEEP


@jit_exact
def overrelax(out_xy, xy, decision, omega, margin, width, height):
    """Move each KEEP cell's output point (at its centroid, in ``out_xy``: the update's
    layout, cells' outputs in order, REMOVE 0 / KEEP 1 / SPLIT 2 points each) to
    ``omega`` times the way from its point ``xy[i]``, kept within ``margin`` of the
    domain's sides, in place. IEEE arithmetic: the operations of
    ``numpy.clip(x0 + omega * (c - x0), margin, side - margin)``."""
    o = 0
    for i in range(decision.shape[0]):
        d = decision[i]
        if d == KEEP:
            for a in range(2):
                x0 = xy[i, a]
                v = x0 + omega * (out_xy[o, a] - x0)
                hi = (width if a == 0 else height) - margin
                out_xy[o, a] = min(max(v, margin), hi)
        o += d


decide = jit(_decide)
decide_parallel = pjit(_decide)
apply = jit(_apply)
apply_parallel = pjit(_apply)
#: cells from which the parallel versions pay off
PARALLEL_FROM = 100_000
