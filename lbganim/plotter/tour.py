"""Pen order: a short open path through the dots (see :mod:`lbganim.kernels.tour`)."""
from __future__ import annotations

import math

import numpy as np

from ..kernels import tour as K

#: nearest neighbours each point's 2-opt / Or-opt moves consider
NEIGHBOURS = 8
#: perturbation rounds per point after the local search (iterated local search)
KICKS_PER_POINT = 1
#: ... but at most this many in all (each costs tens of microseconds)
MAX_KICKS = 200_000
#: longest run a kick moves
SPAN = 50


def _grid(xy):
    n = len(xy)
    lo = xy.min(axis=0)
    span = np.maximum(xy.max(axis=0) - lo, 1e-9)
    cell = max(math.sqrt(span[0] * span[1] / n) * 1.5, 1e-9) if n else 1.0  # ~2 points a cell
    gw = max(min(int(span[0] / cell) + 1, 1 << 14), 1)
    gh = max(min(int(span[1] / cell) + 1, 1 << 14), 1)
    cell = max(span[0] / gw, span[1] / gh, cell) * (1 + 1e-12)
    p = np.ascontiguousarray(xy - lo)
    start = np.empty(gw * gh + 1, np.int64)
    order = np.empty(n, np.int64)
    K.build_grid(p, float(cell), gw, gh, start, order)
    return p, float(cell), gw, gh, start, order


def nearest_neighbour(xy, *, home=(0.0, 0.0)) -> np.ndarray:
    """Greedy order from the point nearest ``home``: int64 (N,), a permutation."""
    xy = np.ascontiguousarray(np.asarray(xy, np.float64).reshape(-1, 2))
    n = len(xy)
    if n == 0:
        return np.zeros(0, np.int64)
    p, cell, gw, gh, start, order = _grid(xy)
    first = int(np.argmin(np.hypot(xy[:, 0] - home[0], xy[:, 1] - home[1])))
    out = np.empty(n, np.int64)
    K.nearest_neighbour_path(p, first, cell, gw, gh, start, order, out)
    return out


def neighbour_lists(xy, k: int = NEIGHBOURS) -> np.ndarray:
    """int64 (N, k): each point's k nearest other points, nearest first (-1 padded)."""
    xy = np.ascontiguousarray(np.asarray(xy, np.float64).reshape(-1, 2))
    p, cell, gw, gh, start, order = _grid(xy)
    out = np.empty((len(xy), max(min(k, len(xy) - 1), 1)), np.int64)
    K.neighbours(p, cell, gw, gh, start, order, out)
    return out


def order(xy, *, home=(0.0, 0.0), improve=True, k: int = NEIGHBOURS, kicks: int | None = None,
          seed: int = 0, span: int = SPAN) -> np.ndarray:
    """A short open path through the points: int64 (N,), a permutation of 0..N-1.

    Nearest neighbour from the point nearest ``home``, then (``improve``) 2-opt and
    Or-opt on k-nearest-neighbour lists until no move gains, then ``kicks`` rounds of
    local double bridges each kept only if the path gets shorter (default
    KICKS_PER_POINT per point; deterministic for ``seed``); the end nearer ``home``
    comes first.
    """
    xy = np.ascontiguousarray(np.asarray(xy, np.float64).reshape(-1, 2))
    t = nearest_neighbour(xy, home=home)
    if improve and len(xy) >= 8:
        kicks = min(KICKS_PER_POINT * len(xy), MAX_KICKS) if kicks is None else kicks
        K.improve(xy, neighbour_lists(xy, k), t, int(kicks), int(seed), int(span))
        h = np.asarray(home, np.float64)
        if np.hypot(*(xy[t[-1]] - h)) < np.hypot(*(xy[t[0]] - h)):
            t = t[::-1].copy()
    return t


def travel(xy, tour=None) -> float:
    """Length of the path through ``xy`` in ``tour`` order (default: the given order)."""
    xy = np.ascontiguousarray(np.asarray(xy, np.float64).reshape(-1, 2))
    t = np.arange(len(xy), dtype=np.int64) if tour is None else np.ascontiguousarray(tour, np.int64)
    return float(K.path_length(xy, t)) if len(t) > 1 else 0.0
