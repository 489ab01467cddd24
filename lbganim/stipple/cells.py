"""One LBG iteration over the cells: the prefix tables the cell statistics integrate, the
neighbour cache the cell search starts from, and Algorithm 1's per-cell rule
(:func:`lbg_update`: remove, keep at the centroid, or split)."""
from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from ..density import check_density
from ..kernels import frame as F
from ..kernels import lbg as K
from ..kernels import voronoi as V
from ..limits import FRAME_TABLES
from ..params import StippleParams


def lbg_update(stats, target, lower, upper, ids, next_id, width, height, seed, counter, *,
               split=True, remove=True, balance_to=None, fraction=1.0, adjust=None, balance_rest=None,
               balance_slack=0.0):
    """Algorithm 1's per-cell rule on computed cells: the next points and their ids.

    Parameters
    ----------
    stats : float64 (N, N_STATS) cell statistics; target : float64 (N,) each dot's ink.
    lower, upper : the thresholds T_l, T_u (times the ink).
    ids : int64 (N,); next_id : the first fresh id; width, height : the domain.
    seed, counter : seed the split jitter.
    split, remove : allow each kind of change (both False: a Lloyd iteration).
    balance_to : "tone" or a point count: also split the most overfull / remove the
        emptiest kept cells until the new set has that many points ("tone": the count
        at which the mean mass/ink ratio is 1).
    fraction : share of the threshold rule's candidates that do change (a seeded coin
        per cell); 1: all of them, as in Algorithm 1.
    balance_rest : (ratio sum, count), optional
        The other cells of the set being balanced, which keep their dots: the goal
        counts them ("tone": their mass/ink ratios' sum added) and this update's new
        points make up the rest.
    balance_slack : share of the balanced set's goal count (its cells here and in
        ``balance_rest``) by which the new count may stay off it: the balance makes up
        only the rest of the difference (0: all of it).
    adjust : callable(decision, stats, target, ids), optional
        Changes the decisions in place after the threshold rule and the coin, before
        balancing (an animation's tone-driven births and deaths).

    Returns
    -------
    xy float64 (M, 2), ids int64 (M,), decision int8 (N,), points out per cell int64 (N,)
    """
    n = len(stats)
    decision = np.empty(n, np.int8)
    par = n >= K.PARALLEL_FROM
    (K.decide_parallel if par else K.decide)(stats, target, float(lower), float(upper),
                                             bool(split), bool(remove), decision)
    if fraction < 1.0:
        K.thin(decision, stats, ids, int(seed), int(counter), float(fraction))
    if adjust is not None:
        adjust(decision, stats, target, ids)
    if balance_to is not None:
        ratio = stats[:, V.MASS] / target
        rest_ratio, rest_count = balance_rest if balance_rest is not None else (0.0, 0)
        goal = int(round(ratio.sum() + rest_ratio)) if balance_to == "tone" else int(balance_to)
        slack = int(balance_slack * goal)
        goal -= rest_count
        k = goal - int(decision.astype(np.int64).sum())
        k = max(k - slack, 0) if k > 0 else min(k + slack, 0)
        kept = np.flatnonzero(decision == K.KEEP)
        if k > 0:
            decision[extreme_cells(kept, ratio[kept], k, largest=True)] = K.SPLIT
        elif k < 0:
            decision[extreme_cells(kept, ratio[kept], -k, largest=False)] = K.REMOVE
    if n and not np.any(decision != K.REMOVE):
        # less ink than one dot: the fullest cell keeps its point, so a picture always
        # has at least one
        decision[int(np.argmax(stats[:, V.MASS]))] = K.KEEP
    counts = decision.astype(np.int64)  # REMOVE=0, KEEP=1, SPLIT=2 points out
    offset = np.cumsum(counts) - counts
    is_split = (decision == K.SPLIT).astype(np.int64)
    split_rank = np.cumsum(is_split) - is_split
    m = int(counts.sum())
    out_xy = np.empty((m, 2))
    out_ids = np.empty(m, np.int64)
    (K.apply_parallel if par else K.apply)(
        stats, decision, offset, split_rank, ids, int(next_id), float(width), float(height),
        int(seed), int(counter), out_xy, out_ids)
    return out_xy, out_ids, decision, counts


def extreme_cells(cells, values, k, *, largest):
    """The ``k`` of ``cells`` (ascending indices) whose ``values`` are largest (or
    smallest): the last (or first) ``k`` of a stable sort by value, ties going to the
    later (or earlier) cells. A partition, not a sort: a balancing iteration takes a
    few dozen of 20k cells, and the sort cost 2-3 ms a frame."""
    n = len(cells)
    if k >= n:
        return cells
    if k <= 0:
        return cells[:0]
    if largest:
        edge = np.partition(values, n - k)[n - k]
        beyond, ties = cells[values > edge], cells[values == edge]
        return np.concatenate([beyond, ties[len(ties) - (k - len(beyond)):]])
    edge = np.partition(values, k - 1)[k - 1]
    beyond, ties = cells[values < edge], cells[values == edge]
    return np.concatenate([beyond, ties[:k - len(beyond)]])


@dataclass
class NeighbourCache:
    """Each point's likely Voronoi neighbours, to start the next cell search from.

    ``lists[k]`` holds indices into the points whose ids are ``ids`` (layout of
    :func:`lbganim.kernels.voronoi.cell_stats_cached`). Handed to
    :meth:`Stippler.set_points` with another frame's points, it is matched by id.
    """

    ids: np.ndarray
    lists: np.ndarray


def overrelax(out_xy, xy, decision, omega, width, height):
    """Move the kept points of ``out_xy`` (an update's output: KEEP cells at their
    centroids) to ``omega`` times the way from ``xy`` (where they were), in place, kept
    inside the domain as the update keeps its points (one pass: the NumPy version's
    masks and fancy indexing cost 2 ms a call on 20k cells)."""
    margin = 1e-6 * max(width, height)
    K.overrelax(out_xy, np.ascontiguousarray(xy, np.float64), decision, float(omega), float(margin),
                float(width), float(height))


def _carry_by_id(cache: NeighbourCache, ids: np.ndarray) -> np.ndarray:
    """Candidate lists for the points with ``ids`` from a cache of other points, by id."""
    old = np.ascontiguousarray(cache.ids, np.int64)
    parent, _ = F.slots(old, np.ascontiguousarray(ids, np.int64))  # one pass where ids are dense
    found = np.flatnonzero(parent >= 0)
    first = np.full(len(old), -1, np.int64)
    first[parent[found]] = found
    count = (first >= 0).astype(np.int64)
    cand = np.empty((len(ids), V.MAX_NEIGHBOURS), np.int32)
    V.carry_neighbours(np.ascontiguousarray(cache.lists, np.int32), parent, first, count, cand)
    return cand


#: more dots than this is taken for a mistaken dot size (memory grows ~100 bytes a dot)
MAX_POINTS = 10_000_000


def _tables_shape(rho, params: StippleParams) -> tuple:
    extra = params.size_model in ("variance", "map")
    return (rho.shape[0], rho.shape[1] + 1, V.N_TABLES if extra else 3)


def density_tables(rho, params: StippleParams, size_map=None, *, parallel: bool = True) -> np.ndarray:
    """float64 (H, W + 1, 3 or 5): the per-row prefix sums of a density (float32 (H, W),
    checked) that the cell statistics integrate, for ``params``' size model (the
    variance and map models read two more; ``size_map`` float32 (H, W) for the map's).
    ``parallel`` False: on the calling thread alone (a thread beside the stippler's)."""
    return _density_tables(check_density(rho), params, size_map, parallel)


def _density_tables(rho, params, size_map, parallel=True, out=None):
    if size_map is None:
        size_map = np.zeros((1, 1), np.float32)
    if out is None:
        out = np.empty(_tables_shape(rho, params))
    kernel = V.prefix_tables if parallel else V.prefix_tables_serial
    kernel(rho, np.ascontiguousarray(size_map, np.float32), out)
    return out


class TablePool:
    """Prefix tables made into memory that earlier frames' tables used, once nothing holds
    them any more.

    A frame's tables are tens of MB (22 at 1280x720, 50 at 1920x1080). An array the
    allocator maps afresh (glibc: any above 32 MB) is new pages, which the kernel's first
    writes fault in, several times the cost of the sums (measured alone: 10.6 against
    2.1 ms for 1280x720 tables; a 1920x1080 render's system time halved). The pool keeps
    ``size`` arrays and hands one out again when its own reference is the only one left
    (the frame that used it is done with it, and with every view of it). Every entry is
    written, so a reused array gives the same tables bit for bit. One thread takes from a
    pool: another thread can only drop references, which cannot make a free array busy.
    """

    def __init__(self, size: int = FRAME_TABLES):
        self.size = size
        self._arrays: list[np.ndarray] = []

    def tables(self, rho, params: StippleParams, *, parallel: bool = True) -> np.ndarray:
        """:func:`density_tables` of ``rho`` for ``params``, in a free array of the pool."""
        rho = check_density(rho)
        shape = _tables_shape(rho, params)
        out = None
        for a in self._arrays:
            # references: the list, the loop's name and getrefcount's argument
            if a.shape == shape and sys.getrefcount(a) <= 3:
                out = a
                break
        if out is None:
            out = np.empty(shape)
            same = [a for a in self._arrays if a.shape == shape]  # a new shape: a new shot size
            self._arrays = same[max(0, len(same) - self.size + 1):] + [out]
        return _density_tables(rho, params, None, parallel, out)
