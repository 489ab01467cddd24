"""Kernels of an animation frame's active set: the cell statistics of a subset of the
sites, and the tone-driven split/remove decisions.

The cells are those of the whole point set (every site still cuts its neighbours'
cells); only the listed sites' statistics are computed, by the same per-site kernel
as :func:`lbganim.kernels.voronoi.cell_stats` (its ``visit`` list), so a subset's cells
are bit-identical to the same cells computed in a full pass. One thread per site: the result does not
depend on the thread count.
"""
import numpy as np

from ._jit import jit
from .lbg import KEEP, REMOVE, SPLIT, _hash01
from .voronoi import MAX_NEIGHBOURS, cell_stats_cached


@jit
def cell_stats_subset(xy, width, height, bucket_size, gw, gh, start, order, tables, ss, use_extra,
                      sites, n_chunks, stats):
    """Statistics of the cells of ``sites`` (int64 (K,), indices into ``xy``), each
    searched from nothing.

    Arguments as :func:`lbganim.kernels.voronoi.cell_stats`; ``stats`` is float64
    (N, N_STATS) and only its rows ``sites`` are written (the caller owns it). Give
    ``sites`` in bucket order for cache locality.
    """
    none = np.empty((0, MAX_NEIGHBOURS), np.int32)
    cell_stats_cached(xy, width, height, bucket_size, gw, gh, start, order, tables, ss, use_extra,
                      none, none, sites, n_chunks, stats)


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
