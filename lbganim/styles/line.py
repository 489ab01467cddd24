"""The ``line`` style: every dot on one closed line ("TSP art"), kept from frame to frame.

The first frame's line is the pen-order tour (:func:`lbganim.plotter.tour.order`, an open path,
without its kicks) closed and taken through 2-opt as a cycle (:mod:`lbganim.kernels.line`). Later frames
repair it: the dots that died are spliced out, the newborn inserted where they lengthen
the line least, then 2-opt only around the changes, so on a still picture nearly every
edge survives and the line does not jump.

Tone: dot i owns the half-edges on each side of it (to the midpoints of its two tour
edges) and draws them as a mitred band whose area is its ink, pi d^2 / 4: the line is
thick where dots are big and close, thin where they are sparse.
"""
from __future__ import annotations

import math

import numpy as np

from ..kernels import line as K

#: nearest neighbours that 2-opt and insertion consider
NEIGHBOURS = 8
#: widest a dot's band may be, in its own diameters (very short edges)
MAX_WIDTH = 1.5
#: longest miter at a corner, in band widths
MITER = 3.0


def neighbours(xy, k=NEIGHBOURS) -> np.ndarray:
    from ..plotter import tour

    if len(xy) < 2:
        return np.full((len(xy), 1), -1, np.int64)
    return np.ascontiguousarray(tour.neighbour_lists(xy, k), np.int64)


def two_opt(xy, t, queue=None, k=NEIGHBOURS) -> np.ndarray:
    """2-opt of the closed tour ``t`` (a copy is returned) from ``queue`` (default: all)."""
    xy = np.ascontiguousarray(np.asarray(xy, np.float64).reshape(-1, 2))
    t = np.ascontiguousarray(t, np.int64).copy()
    if len(t) < 4:
        return t
    pos = np.empty(len(t), np.int64)
    pos[t] = np.arange(len(t))
    q = np.arange(len(t), dtype=np.int64) if queue is None else np.ascontiguousarray(queue, np.int64)
    K.two_opt(xy, neighbours(xy, k), t, pos, q, -1)
    return t


def closed_tour(xy) -> np.ndarray:
    """A short closed tour through all points: int64 (N,), a permutation."""
    from ..plotter import tour

    xy = np.ascontiguousarray(np.asarray(xy, np.float64).reshape(-1, 2))
    if len(xy) < 4:
        return np.arange(len(xy), dtype=np.int64)
    # no kicks: they shorten a 20k-dot line by about 1 % for ten times the time
    t = tour.order(xy, kicks=0)
    # the open path's two ends are joined: 2-opt removes that long edge and any crossing
    return two_opt(xy, t)


class LineState:
    """The line of the last frame, by dot id, repaired for the next."""

    def __init__(self):
        self.ids = None  # int64 (N,) the tour as ids
        self.xy = None  # float64 (N, 2) their places
        self.kept = None  # share of the last frame's edges kept (None on a fresh line)

    def update(self, xy, ids=None) -> np.ndarray:
        """The tour (indices into ``xy``) of this frame's dots."""
        xy = np.ascontiguousarray(np.asarray(xy, np.float64).reshape(-1, 2))
        n = len(xy)
        if ids is None or self.ids is None or n < 8:
            t = closed_tour(xy)
            self.ids = None if ids is None else np.asarray(ids, np.int64)[t]
            self.xy = xy[t]
            self.kept = None
            return t
        ids = np.asarray(ids, np.int64)
        t = repair(xy, ids, self.ids, self.xy)
        self.kept = edge_keep_rate(self.ids, ids[t])
        self.ids = ids[t]
        self.xy = xy[t]
        return t


#: a dot that moved more than this (pixels) since the last frame is looked at by 2-opt
MOVED = 0.05


def repair(xy, ids, prev_ids, prev_xy=None) -> np.ndarray:
    """The previous tour (``prev_ids``, a cycle of ids, at ``prev_xy``) carried to dots
    ``ids`` at ``xy``: deaths spliced out, births inserted where cheapest, 2-opt from the
    dots beside a change and those that moved (all dots without ``prev_xy``)."""
    n = len(xy)
    where = {int(v): i for i, v in enumerate(ids.tolist())}
    kept = [where[v] for v in prev_ids.tolist() if v in where]
    if len(kept) < 3:
        return closed_tour(xy)
    nxt = np.full(n, -1, np.int64)
    prv = np.full(n, -1, np.int64)
    kept_a = np.asarray(kept, np.int64)
    nxt[kept_a] = np.roll(kept_a, -1)
    prv[kept_a] = np.roll(kept_a, 1)
    alive = np.zeros(n, np.bool_)
    alive[kept_a] = True
    # the dots beside a death got a new edge
    live = np.isin(prev_ids, ids)
    beside = live & ~(np.roll(live, 1) & np.roll(live, -1))
    touched = [np.asarray([where[v] for v in prev_ids[beside].tolist()], np.int64)]
    if prev_xy is None:
        touched.append(np.arange(n, dtype=np.int64))
    else:
        step = np.hypot(*(xy[kept_a] - np.asarray(prev_xy)[live]).T)
        touched.append(kept_a[step > MOVED])
    born = np.flatnonzero(~alive)
    nbr = neighbours(xy, 2 * NEIGHBOURS)
    if len(born):
        pending = list(born.tolist())
        for _ in range(4):  # a newborn whose neighbours are all newborn waits a round
            left = []
            for p in pending:
                if not K.cheapest_insertion(xy, nbr[p], nxt, prv, alive, p):
                    left.append(p)
            if not left or len(left) == len(pending):
                pending = left
                break
            pending = left
        for p in pending:  # isolated: beside the nearest dot of the line
            a = int(np.flatnonzero(alive)[np.argmin(np.hypot(*(xy[alive] - xy[p]).T))])
            b = nxt[a]
            nxt[a], prv[p], nxt[p], prv[b] = p, a, b, p
            alive[p] = True
        touched.append(born)
        touched.append(nxt[born])
        touched.append(prv[born])
    t = np.empty(n, np.int64)
    i = int(kept_a[0])
    for s in range(n):
        t[s] = i
        i = nxt[i]
    q = np.unique(np.concatenate(touched))
    # with each touched dot's tour neighbours: their edges changed as well
    pos = np.empty(n, np.int64)
    pos[t] = np.arange(n)
    q = np.unique(np.concatenate([q, t[(pos[q] + 1) % n], t[(pos[q] - 1) % n]]))
    K.two_opt(xy, np.ascontiguousarray(nbr[:, :NEIGHBOURS]), t, pos, q, -1)
    return t


def edges(tour_ids) -> set:
    """The undirected edges of a closed tour (pairs of ids)."""
    a = np.asarray(tour_ids, np.int64)
    b = np.roll(a, -1)
    return set(zip(np.minimum(a, b).tolist(), np.maximum(a, b).tolist()))


def edge_keep_rate(prev_ids, ids) -> float:
    """Share of the previous tour's edges between dots still alive that the new tour has."""
    alive = set(np.asarray(ids).tolist())
    old = {e for e in edges(prev_ids) if e[0] in alive and e[1] in alive}
    if not old:
        return 1.0
    return len(old & edges(ids)) / len(old)


def pieces(xy, diameter, tour):
    """(verts, cstart, dstart): each dot's band along its two half-edges, of area its ink.

    A mitred band of width w along m_prev -> dot -> m_next has area w * (a + b) (a, b the
    half-edge lengths) when the miter is not clipped; the width is set to make that
    the ink, then corrected by the polygon's own area where the miter was clipped.
    """
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    d = np.asarray(diameter, np.float64)
    n = len(xy)
    ink = math.pi / 4 * d * d
    if n < 3:  # no line: a square of the dot's ink
        from .raster import place
        from .shapes import builtin

        return place(builtin("square"), xy, d, np.zeros(n))
    t = np.asarray(tour, np.int64)
    p = xy[t]
    prev = np.roll(p, 1, axis=0)
    nxt = np.roll(p, -1, axis=0)
    mp = 0.5 * (prev + p)
    mn = 0.5 * (p + nxt)
    u1 = p - mp
    u2 = mn - p
    l1 = np.hypot(*u1.T)
    l2 = np.hypot(*u2.T)
    u1 = u1 / np.maximum(l1, 1e-12)[:, None]
    u2 = u2 / np.maximum(l2, 1e-12)[:, None]
    n1 = np.column_stack([-u1[:, 1], u1[:, 0]])
    n2 = np.column_stack([-u2[:, 1], u2[:, 0]])
    bis = n1 + n2
    bl = np.hypot(*bis.T)
    # miter offset at the dot: along the bisector of the normals, 1 / cos(theta / 2) long
    cosh = np.maximum(0.5 * bl, 1.0 / MITER)
    mit = np.where(bl[:, None] > 1e-9, bis / np.maximum(bl, 1e-12)[:, None], n1) / cosh[:, None]
    inkt = ink[t]
    w = np.minimum(inkt / np.maximum(l1 + l2, 1e-12), MAX_WIDTH * d[t])
    poly = _band(mp, p, mn, n1, n2, mit, w)
    # the clipped miters change the area: one correction (area is linear in w)
    area = np.abs(_area(poly))
    w = np.minimum(w * inkt / np.maximum(area, 1e-12), MAX_WIDTH * d[t])
    poly = _band(mp, p, mn, n1, n2, mit, w)
    # dot t[s]'s band: reorder so dot i is row i
    out = np.empty_like(poly)
    out[t] = poly
    verts = np.ascontiguousarray(out.reshape(-1, 2))
    cstart = np.arange(n + 1, dtype=np.int64) * 6
    return verts, cstart, np.arange(n + 1, dtype=np.int64)


def _band(mp, p, mn, n1, n2, mit, w):
    h = 0.5 * w[:, None]
    return np.stack([mp + h * n1, p + h * mit, mn + h * n2, mn - h * n2, p - h * mit, mp - h * n1], axis=1)


def _area(poly):
    x, y = poly[..., 0], poly[..., 1]
    return 0.5 * (np.sum(x * np.roll(y, -1, axis=1), axis=1) - np.sum(np.roll(x, -1, axis=1) * y, axis=1))
