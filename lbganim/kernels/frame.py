"""Bookkeeping kernels of an animation frame: id checks and matching.

Each of these ran as a chain of NumPy calls once per frame (a hash-based ``np.unique``
of 20k ids alone took 3.5 ms, as long as the cell statistics of 2,000 cells); here each
is one pass. Serial: the arrays are small (one entry per dot or per grid cell) and the
frame's parallel kernels are the cells' statistics.
"""
import numpy as np

from ._jit import jit, jit_exact

#: an id range up to this many times the number of ids is checked with a bitmap
_DENSE = 16


@jit(inline="always")
def _id_span(ids):
    """(smallest id, largest - smallest + 1) of a non-empty int64 array."""
    lo = ids[0]
    hi = ids[0]
    for k in range(ids.shape[0]):
        lo = min(lo, ids[k])
        hi = max(hi, ids[k])
    return lo, hi - lo + 1


@jit
def ids_unique(ids):
    """Whether the int64 ids are pairwise distinct."""
    n = ids.shape[0]
    if n < 2:
        return True
    lo, span = _id_span(ids)
    if span <= _DENSE * n + 1024:
        seen = np.zeros(span, np.bool_)
        for k in range(n):
            j = ids[k] - lo
            if seen[j]:
                return False
            seen[j] = True
        return True
    s = np.sort(ids)
    for k in range(1, n):
        if s[k] == s[k - 1]:
            return False
    return True


@jit
def slots(ids0, ids1):
    """For every entry of ``ids1``, the position of the same id in ``ids0`` (-1: none),
    and for every entry of ``ids0`` whether ``ids1`` holds its id."""
    n0 = ids0.shape[0]
    n1 = ids1.shape[0]
    where = np.full(n1, -1, np.int64)
    kept = np.zeros(n0, np.bool_)
    if n0 == 0 or n1 == 0:
        return where, kept
    lo, span = _id_span(ids0)
    if span <= _DENSE * n0 + 1024:
        pos = np.full(span, -1, np.int64)
        for k in range(n0):
            pos[ids0[k] - lo] = k
        for m in range(n1):
            j = ids1[m] - lo
            if 0 <= j < span and pos[j] >= 0:
                where[m] = pos[j]
                kept[pos[j]] = True
        return where, kept
    order = np.argsort(ids0, kind="mergesort")
    sid = ids0[order]
    for m in range(n1):
        p = np.searchsorted(sid, ids1[m])
        if p < n0 and sid[p] == ids1[m]:
            where[m] = order[p]
            kept[order[p]] = True
    return where, kept


@jit_exact
def snap(xy1, ids1, xy0, ids0, threshold):
    """Move each dot of ``xy1`` (float64 (N1, 2), in place) whose id is in ``ids0`` back to
    its place in ``xy0`` where it moved by less than ``threshold`` from there (see
    ``lbganim.video.animate._snap``)."""
    where, _ = slots(ids0, ids1)
    for m in range(ids1.shape[0]):
        s = where[m]
        if s >= 0 and np.hypot(xy1[m, 0] - xy0[s, 0], xy1[m, 1] - xy0[s, 1]) < threshold:
            xy1[m, 0] = xy0[s, 0]
            xy1[m, 1] = xy0[s, 1]


@jit
def unsettled(xy0, ids0, xy1, ids1, threshold):
    """Where a frame's iterations changed something (see ``lbganim.video.animate._unsettled``):
    float64 (K, 2), the final positions of dots born or moved by more than
    ``threshold``, in their order, then the start positions of the dots removed. Ids are
    unique within each set."""
    where, kept = slots(ids0, ids1)
    n1 = ids1.shape[0]
    moved = np.zeros(n1, np.bool_)
    count = 0
    for m in range(n1):
        k = where[m]
        if k < 0:
            moved[m] = True
        else:
            moved[m] = np.hypot(xy1[m, 0] - xy0[k, 0], xy1[m, 1] - xy0[k, 1]) > threshold
        count += moved[m]
    for k in range(ids0.shape[0]):
        count += not kept[k]
    out = np.empty((count, 2))
    q = 0
    for m in range(n1):
        if moved[m]:
            out[q, 0] = xy1[m, 0]
            out[q, 1] = xy1[m, 1]
            q += 1
    for k in range(ids0.shape[0]):
        if not kept[k]:
            out[q, 0] = xy0[k, 0]
            out[q, 1] = xy0[k, 1]
            q += 1
    return out


@jit
def near_changed(neighbours, idx, changed):
    """Bool (K,): for the cells ``idx`` (int64 (K,)), whether the cell or one of its
    Voronoi neighbours (``neighbours`` int32 (N, MAX_NEIGHBOURS), the layout of
    ``lbganim.kernels.voronoi``) has ``changed`` (bool (N,)); unknown lists count as
    changed."""
    out = np.empty(idx.shape[0], np.bool_)
    for k in range(idx.shape[0]):
        i = idx[k]
        hit = changed[i] or neighbours[i, 0] < -1
        m = 0
        while not hit and m < neighbours.shape[1]:
            j = neighbours[i, m]
            if j < 0:
                break
            hit = changed[j]
            m += 1
        out[k] = hit
    return out
