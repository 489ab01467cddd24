"""Kernels of an animation frame's tone rule: the tone-driven split/remove decisions.

(An active set's cell statistics are :func:`lbganim.kernels.voronoi.cell_stats_cached`
with the active sites as its ``visit`` list: the cells of the whole point set, bit-identical
to the same cells of a full pass.)
"""
from ._jit import jit
from .lbg import KEEP, REMOVE, SPLIT, _hash01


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
