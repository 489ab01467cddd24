"""The stippler: its state (points, ids) and the LBG iteration loop (paper Algorithm 1).

One iteration computes every cell's statistics over the density, decides per cell to
remove, keep (move to the centroid) or split, and writes the next point set. The
hysteresis band [T_l, T_u] widens over the iterations (section 3.4); the loop stops when
an iteration neither split nor removed anything, then optional *balancing* and
relaxation-only iterations finish the set (see :meth:`Stippler.run`).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from ..density import check_density
from ..errors import LbganimError
from ..kernels import frame as F
from ..kernels import lbg as K
from ..kernels import voronoi as V
from ..params import StippleParams
from .cells import (MAX_POINTS, NeighbourCache, _carry_by_id, _density_tables, _tables_shape,  # noqa: F401
                    density_tables, lbg_update, overrelax)
from .result import History, Result  # noqa: F401
from .sizes import cell_diameters, ink



class Stippler:
    """LBG stippling state over one density.

    Parameters
    ----------
    density : float32 (H, W)
        Darkness in [0, 1] (see :mod:`lbganim.density`), C-contiguous.
    params : StippleParams
    size_map : float32 (H, W), optional
        Brightness in [0, 1] for the size model "map".
    step_counter, next_id, size_scale : where an animation's previous frame or shot left
        the split jitter's counter, the first fresh id and the dot-size scale.
    tables : float64, optional
        :func:`density_tables` of ``density`` for ``params``, if made already (an
        animation makes them ahead, beside the stippling); trusted to be of ``density``.
    """

    def __init__(self, density, params: StippleParams = StippleParams(), *, size_map=None,
                 step_counter: int = 0, next_id: int = 0, size_scale: float = 1.0, tables=None):
        self.params = params
        self.xy = np.zeros((0, 2))
        self.ids = np.zeros(0, np.int64)
        self.next_id = int(next_id)
        self.step_counter = int(step_counter)  # seeds the split jitter; part of an animation's state
        self.schedule_iteration = 0
        self.size_scale = float(size_scale)
        self.history = History()
        self.stats = None
        self.cache_neighbours = True  # False: every cell is searched from nothing
        self._cand = None  # candidate neighbour lists of the current points
        self._neighbours = None  # the neighbours the last statistics pass found
        # an animation frame may step only some cells (True) while the others keep their
        # points exactly; None: all. Maintained by step(); needs last_diameter/last_ratio.
        self.active = None
        # with an active set: a cell whose point moved less than this (pixels) in an
        # iteration, kept its point and has no neighbour that changed more leaves the
        # active set (0: active cells stay active), see _step_active
        self.freeze = 0.0
        self._pool = None  # the active set and its output so far (settled cells included)
        self.cells_computed = 0  # cell statistics computed so far (all or active cells)
        #: callables (stippler, stats, target) told of every iteration's cells and their
        #: dots' ink before the update (for measurements such as the paper's error curves)
        self.observers: list = []
        #: whether the points came from :meth:`init_dither` (its refine count applies)
        self.dithered = False
        self.set_density(density, size_map=size_map, tables=tables)

    # -- density ------------------------------------------------------------------
    def set_density(self, density, *, size_map=None, tables=None):
        """The density (and size map) the cells integrate; ``tables``: its
        :func:`density_tables`, if they were made already (ahead of time)."""
        rho = check_density(density)
        self.rho = rho
        self.height, self.width = rho.shape
        if self.params.size_model == "map":
            if size_map is None:
                raise LbganimError("size model 'map' needs a size map")
            size_map = np.ascontiguousarray(size_map, dtype=np.float32)
            if size_map.shape != rho.shape:
                raise LbganimError(f"size map shape {size_map.shape} differs from the density's {rho.shape}")
            self.size_map = size_map
        else:
            self.size_map = np.zeros((1, 1), np.float32)
        shape = _tables_shape(rho, self.params)
        if tables is None or tables.shape != shape or tables.dtype != np.float64:
            tables = _density_tables(rho, self.params, self.size_map)
        self.tables = tables
        self.total_mass = V.table_mass(self.tables)
        self.image_variance = (float(np.var(rho, dtype=np.float64))
                               if self.params.size_model == "variance" else 1.0)
        self.stats = None

    def set_params(self, params: StippleParams, *, size_map=None):
        """Change parameters; a change of the size model restarts the hysteresis (4.1)."""
        if params.size_key() != self.params.size_key():
            self.schedule_iteration = 0
        old = self.params
        self.params = params
        if params.size_model != old.size_model or size_map is not None:
            # the size models read different tables
            keep = self.size_map if self.size_map.shape == self.rho.shape else None
            self.set_density(self.rho, size_map=size_map if size_map is not None else keep)

    # -- points -------------------------------------------------------------------
    def init_random(self, n: int | None = None, seed: int | None = None, *,
                    rng: np.random.Generator | None = None):
        """Start from ``n`` uniformly random points (default: params.initial_points).

        Drawn from ``rng``, or from a generator seeded by ``seed`` (default params.seed)
        and the step counter. Their ids continue from ``next_id``.
        """
        n = self.params.initial_points if n is None else n
        if rng is None:
            seed = self.params.seed if seed is None else seed
            rng = np.random.default_rng([seed, self.step_counter])
        xy = rng.random((n, 2)) * (self.width, self.height)
        self.set_points(xy, np.arange(self.next_id, self.next_id + n, dtype=np.int64))

    def init_dither(self, seed: int | None = None):
        """Start from the error diffusion of the density (:func:`.start.dither_start`):
        about the expected dot count, reproducible from ``seed`` (default params.seed) and
        the step counter; the hysteresis begins at ``params.dither_ramp_start``."""
        from .start import dither_start

        dither_start(self, self.params.seed if seed is None else seed)

    def init_start(self):
        """The starting set ``params.start_set`` names: "dither" (:meth:`init_dither`) or
        "point" (:meth:`init_random`: ``params.initial_points`` random points)."""
        if self.params.start_set == "dither":
            self.init_dither()
        else:
            self.init_random()

    def set_points(self, xy, ids=None, next_id=None, *, neighbours: NeighbourCache | None = None,
                   diameter=None, mass_ratio=None, active=None, freeze: float = 0.0):
        """Start from a given point set; ids default to 0..N-1.

        ``neighbours`` (from :meth:`neighbour_cache`, e.g. the previous frame's) speeds up
        the first statistics pass; points are matched to it by id. ``diameter`` and
        ``mass_ratio`` (one per point: the sizes an animation's previous frame gave them)
        let :meth:`step` work on the ``active`` points only (bool, one per point); the
        others keep their points, sizes and ratios exactly. ``freeze`` (px, with an active
        set): a cell whose dot moved less, kept its dot and has no neighbour that changed
        more is not computed again until a balancing step.
        """
        xy = np.asarray(xy, dtype=np.float64)
        if xy.ndim != 2 or xy.shape[1] != 2:
            raise LbganimError(f"points must have shape (N, 2) (got {xy.shape})")
        if not np.all(np.isfinite(xy)):
            raise LbganimError("points contain NaN or infinite coordinates")
        keep = (xy[:, 0] >= 0) & (xy[:, 0] <= self.width) & (xy[:, 1] >= 0) & (xy[:, 1] <= self.height)
        if ids is None:
            ids = np.arange(len(xy), dtype=np.int64)
        ids = np.asarray(ids, dtype=np.int64)
        if ids.shape != (len(xy),):
            raise LbganimError("ids must have one entry per point")
        if not F.ids_unique(ids):
            raise LbganimError("point ids must be unique")
        self.xy = np.ascontiguousarray(xy[keep])
        self.ids = np.ascontiguousarray(ids[keep])
        self.last_diameter = self.last_ratio = self.active = None
        self._pool = None
        self.freeze = 0.0
        #: an active-set iteration moves each kept point this many times the way to its
        #: centroid (1: Lloyd's step; an animation's moving-camera frames over-relax)
        self.overrelax = 1.0
        if active is not None:
            if diameter is None or mass_ratio is None:
                raise LbganimError("an active set needs the points' diameters and mass ratios")
            known = [np.asarray(a) for a in (diameter, mass_ratio, active)]
            if any(a.shape != (len(xy),) for a in known):
                raise LbganimError("diameters, mass ratios and active flags need one entry per point")
            self.last_diameter, self.last_ratio = (np.asarray(a, np.float64)[keep] for a in known[:2])
            self.active = known[2].astype(bool)[keep]
            self.freeze = float(freeze)
        floor = int(ids.max()) + 1 if len(ids) else 0
        self.next_id = max(floor, int(next_id) if next_id is not None else 0, self.next_id)
        self.stats = None
        self._neighbours = None
        self.dithered = False  # set by init_dither after this call
        self._cand = (_carry_by_id(neighbours, self.ids)
                      if neighbours is not None and self.cache_neighbours else None)

    def neighbour_cache(self) -> NeighbourCache | None:
        """The current points' likely neighbours (None before any statistics pass)."""
        lists = self._cand if self._cand is not None else self._neighbours
        return None if lists is None else NeighbourCache(self.ids.copy(), lists)

    # -- one iteration ------------------------------------------------------------
    def compute_stats(self, sites=None) -> np.ndarray:
        """Cell statistics of the current points (float64 (N, N_STATS)).

        ``sites`` (bool (N,) mask): compute only those cells; the other rows are left
        unwritten (the cells are still those of the whole point set), and the other
        cells keep their neighbour lists for the next pass.
        """
        n = len(self.xy)
        stats = np.empty((n, V.N_STATS))
        if n == 0:
            self.stats = stats
            return stats
        grid = self._buckets()
        order = grid[4]
        known = self._cand if self._cand is not None else self._neighbours
        known = known if self.cache_neighbours else None
        empty = np.empty((0, V.MAX_NEIGHBOURS), np.int32)
        if sites is None:
            visit = order
            found = np.empty((n, V.MAX_NEIGHBOURS), np.int32) if self.cache_neighbours else empty
        else:
            visit = np.ascontiguousarray(order[sites[order]])  # bucket order: cache locality
            found = empty
            if self.cache_neighbours:
                # the cells not computed keep the lists they had (or are searched afresh);
                # a computed cell's list is read before it is written, by the same thread,
                # so the lists are rewritten in place (a copy of every list cost more than
                # a static frame's few cells)
                if known is not None:
                    found = known
                else:
                    found = np.full((n, V.MAX_NEIGHBOURS), -1, np.int32)
                    found[:, 0] = V.UNKNOWN
        if len(visit):
            V.cell_stats_cached(self.xy, float(self.width), float(self.height), grid,
                                self.tables, int(self.params.supersampling),
                                self.tables.shape[2] == V.N_TABLES,
                                known if known is not None else empty, found, visit,
                                min(len(visit), 8 * numba.get_num_threads()), stats)
        self.cells_computed += len(visit)
        self.stats = stats
        # the cells' own neighbours are the best candidates for these points from now on
        self._neighbours = found if self.cache_neighbours else None
        self._cand = None
        return stats

    def _grid(self, bucket):
        gw = int(math.ceil(self.width / bucket))
        gh = int(math.ceil(self.height / bucket))
        start = np.empty(gw * gh + 1, np.int64)
        order = np.empty(len(self.xy), np.int64)
        V.build_buckets(self.xy, bucket, gw, gh, start, order)
        return bucket, gw, gh, start, order

    def _buckets(self):
        """Bucket grid for the ring search, about one point spacing where points are dense.

        One mean spacing suits uniform sets; where the density varies a lot (a dark
        Mandelbrot interior beside light paper) dense buckets would hold dozens of sites,
        so the side shrinks until a site shares its bucket with about two others.
        """
        n = len(self.xy)
        grid = self._grid(max(math.sqrt(self.width * self.height / n), 1.0))
        counts = np.diff(grid[3])
        busy = float(counts @ counts) / n  # sites in a site's bucket, on average (~2 if uniform)
        if busy > 3.0:
            grid = self._grid(max(grid[0] / math.sqrt(busy / 2.0), 0.5))
        return grid

    def diameters(self, stats=None) -> np.ndarray:
        stats = self.stats if stats is None else stats
        return cell_diameters(stats, self.params, self.width, self.height, self.size_scale,
                              self.image_variance)

    def step(self, lower: float, upper: float, *, split=True, remove=True, balance_to=None,
             fraction=1.0, adjust=None, balance_slack=0.0):
        """One LBG iteration; returns (splits, removals, error).

        ``balance_to`` ("tone" or a point count) adds splits of the most overfull or
        removals of the emptiest kept cells until the iteration ends with that many
        points; "tone" is the count at which the mean mass/ink ratio is 1 (to within
        ``balance_slack`` of it, a share). ``adjust``: see :func:`lbg_update`. With
        ``self.active`` set only those cells are computed and updated (balancing among
        them), see :meth:`_step_active`.
        """
        if self.active is not None:
            return self._step_active(lower, upper, split=split, remove=remove,
                                     balance_to=balance_to, fraction=fraction, adjust=adjust,
                                     balance_slack=balance_slack)
        stats = self.compute_stats()
        n = len(stats)
        if n == 0:
            raise LbganimError("no points left to stipple with")
        d = self.diameters(stats)
        target = ink(d)
        for observe in self.observers:
            observe(self, stats, target)
        width, height = self._update_domain()
        out_xy, out_ids, decision, counts = lbg_update(
            stats, target, lower, upper, self.ids, self.next_id, width, height,
            self.params.seed, self.step_counter, split=split, remove=remove, balance_to=balance_to,
            fraction=fraction, adjust=adjust, balance_slack=balance_slack)
        err = float(np.mean(((stats[:, V.MASS] - target) / target) ** 2))
        self.step_counter += 1
        splits = int((decision == K.SPLIT).sum())
        removals = int((decision == K.REMOVE).sum())
        self.history.append(n, splits, removals, err, lower, upper)
        self.next_id += splits
        self.last_decision, self.last_counts = decision, counts
        self.xy, self.ids = self._place(out_xy), out_ids
        if self._neighbours is not None:
            # each new point came from one cell: its siblings and its cell's neighbours'
            # points are the next pass's candidates
            first = np.cumsum(counts) - counts
            parent = np.repeat(np.arange(n, dtype=np.int64), counts)
            self._cand = np.empty((len(out_xy), V.MAX_NEIGHBOURS), np.int32)
            V.carry_neighbours(self._neighbours, parent, first, counts, self._cand)
        else:
            self._cand = None
        self._neighbours = None
        # each new point inherits its cell's dot size and mass ratio (children: the
        # parent's), for results that skip a final statistics pass
        self.last_diameter = np.repeat(d, counts)
        self.last_ratio = np.repeat(stats[:, V.MASS] / target, counts)
        self.stats = None
        return splits, removals, err

    # -- the cell domain (a subclass may use another, e.g. the torus of analysis) -----
    def _update_domain(self) -> tuple[float, float]:
        """The rectangle [0, w] x [0, h] of the statistics' coordinates, which the
        update keeps new points in."""
        return float(self.width), float(self.height)

    def _place(self, xy: np.ndarray) -> np.ndarray:
        """The update's new points (in the statistics' coordinates) as the stippler's."""
        return xy

    def _step_active(self, lower, upper, *, split, remove, balance_to, fraction, adjust, balance_slack):
        """One iteration over the active cells only: the others keep their points, ids,
        sizes and mass ratios exactly, and their cells are not computed. The new set
        lists the inactive points first (in their order), then the active cells'
        output, all of it active unless ``self.freeze`` retires the settled cells."""
        act = self.active
        if len(act) != len(self.xy) or self.last_diameter is None or len(self.last_diameter) != len(act):
            raise LbganimError("an active set needs one flag and one known diameter per point")
        pool = self._pool if self._pool is not None and len(self._pool) == len(act) else act
        rest_of_pool = None
        if balance_to is not None:
            # a balancing iteration balances the count against the tone of every cell of
            # the set it began with: the cells settled since (not computed again) count
            # with the mass/ink ratio they had, keep their dots, and the active cells'
            # splits and removals make up the difference (recomputing the settled ones
            # cost a quarter of a frame's cells on camera motion, for the same tone)
            settled = pool & ~act
            rest_of_pool = (float(self.last_ratio[settled].sum()), int(settled.sum()))
        idx = np.flatnonzero(act)
        rest = np.flatnonzero(~act)
        stats = self.compute_stats(sites=act)[idx]
        n = len(idx)
        splits = removals = 0
        err = 0.0
        if n:
            d = self.diameters(stats)
            target = ink(d)
            for observe in self.observers:
                observe(self, stats, target)
            out_xy, out_ids, decision, counts = lbg_update(
                stats, target, lower, upper, self.ids[idx], self.next_id, self.width, self.height,
                self.params.seed, self.step_counter, split=split, remove=remove,
                balance_to=balance_to, fraction=fraction, adjust=adjust, balance_rest=rest_of_pool,
                balance_slack=balance_slack)
            if self.overrelax != 1.0:
                overrelax(out_xy, self.xy[idx], decision, self.overrelax, self.width, self.height)
            err = float(np.mean(((stats[:, V.MASS] - target) / target) ** 2))
            splits = int((decision == K.SPLIT).sum())
            removals = int((decision == K.REMOVE).sum())
            new_d = np.repeat(d, counts)
            new_r = np.repeat(stats[:, V.MASS] / target, counts)
            still_active = np.ones(len(out_xy), bool)
            if self.freeze > 0.0 and self._neighbours is not None:
                # cells that barely moved, beside none that changed more, are done for
                # this frame's iterations (but a balancing one): their next Lloyd step would
                # be smaller still
                moved = np.hypot(stats[:, V.CX] - self.xy[idx, 0], stats[:, V.CY] - self.xy[idx, 1])
                changed = np.zeros(len(act), bool)
                changed[idx] = (moved >= self.freeze) | (decision != K.KEEP)
                still_active = np.repeat(F.near_changed(self._neighbours, idx, changed), counts)
        else:
            out_xy, out_ids = np.zeros((0, 2)), np.zeros(0, np.int64)
            new_d = new_r = np.zeros(0)
            still_active = np.zeros(0, bool)
        self.step_counter += 1
        self.history.append(len(act), splits, removals, err, lower, upper)
        self.next_id += splits
        if self._neighbours is not None:
            # as in step(): the kept points first, then the active cells' new points; the
            # kept points' lists are carried too (this frame does not compute them again,
            # the next frame starts from them: neighbour_cache)
            m = len(act)
            count = np.ones(m, np.int64)
            first = np.empty(m, np.int64)
            first[rest] = np.arange(len(rest))
            parent = rest.astype(np.int64)
            if n:
                count[idx] = counts
                first[idx] = len(rest) + np.cumsum(counts) - counts
                parent = np.concatenate([parent, np.repeat(idx, counts).astype(np.int64)])
            self._cand = np.empty((len(rest) + len(out_xy), V.MAX_NEIGHBOURS), np.int32)
            V.carry_neighbours(self._neighbours, parent, first, count, self._cand)
        else:
            self._cand = None
        self._neighbours = None
        self.xy = np.concatenate([self.xy[rest], out_xy])
        self.ids = np.concatenate([self.ids[rest], out_ids])
        self.last_diameter = np.concatenate([self.last_diameter[rest], new_d])
        self.last_ratio = np.concatenate([self.last_ratio[rest], new_r])
        self.active = np.concatenate([np.zeros(len(rest), bool), still_active])
        self._pool = np.concatenate([pool[rest], np.ones(len(out_xy), bool)])
        self.stats = None
        return splits, removals, err

    # -- the loop -----------------------------------------------------------------
    def iterate(self, n: int | None = None, *, callback=None) -> int:
        """LBG iterations with the widening hysteresis until (almost) nothing changes.

        Converged when splits + removals are at most ``params.tolerance`` of the points
        (0: none at all, Algorithm 1's rule); at most ``n`` iterations (default
        params.max_iterations). Returns the count run.
        """
        n = self.params.max_iterations if n is None else n
        for k in range(n):
            lower, upper = self.params.hysteresis(self.schedule_iteration)
            points = len(self.xy)
            s, r, e = self.step(lower, upper)
            self.schedule_iteration += 1
            if callback is not None:
                callback(self)
            if s + r <= self.params.tolerance * points:
                return k + 1
        return n

    def refine(self, n: int | None = None, *, balance_to=None, callback=None):
        """LBG iterations at the narrow refine band [refine_lower, refine_upper].

        Converging under a widening band leaves each cell wherever it entered the band:
        dark cells, reached by splitting, stay above their ink and light ones below it
        (a 0.03 error in the darkest quarter of the paper's ramp). A few iterations at a
        narrow band pull every cell towards its ink; they never settle to zero changes,
        so their number is fixed. A split's children (about half the ink each) fall
        below T_l, so at this band a flat area where every cell is alike would split and
        then vanish all at once; only ``refine_fraction`` of the candidates change, by a
        seeded coin per cell (the damping Pelleg and Moore use, paper 3.3). The churn
        still leaves count fluctuations
        (low-frequency power: on a periodic constant density the effective Nyquist
        frequency fell from 0.77 to 0), which ``settle_iterations`` at the wider settle
        band [settle_lower, settle_upper] even out (0.78, the ramp's tone error
        unchanged). The last iteration balances to ``balance_to`` (see :meth:`step`).

        After the dither start (:meth:`init_dither`) no cell entered the band by splitting,
        so ``dither_refine_iterations`` (default fewer) replace ``refine_iterations``.
        """
        p = self.params
        if n is None:
            n = p.dither_refine_iterations if self.dithered else p.refine_iterations
        bands = ([(p.refine_lower, p.refine_upper)] * n
                 + [(p.settle_lower, p.settle_upper)] * p.settle_iterations)
        for k, (lower, upper) in enumerate(bands):
            self.step(lower, upper, balance_to=balance_to if k == len(bands) - 1 else None,
                      fraction=p.refine_fraction if k < n else 1.0)
            if callback is not None:
                callback(self)
        if not bands and balance_to is not None:
            self.balance(None if balance_to == "tone" else balance_to, callback=callback)

    def relax(self, n: int, *, callback=None):
        """Iterations that only move points to their centroids (Lloyd), no split/remove."""
        for _ in range(n):
            self.step(0.0, math.inf, split=False, remove=False)
            if callback is not None:
                callback(self)

    def balance(self, target: int | None = None, *, callback=None) -> int:
        """Split the most overfull or remove the emptiest cells to reach ``target`` points.

        Without a target the count is chosen so the mean mass/ink ratio becomes 1,
        removing the bias a hysteresis leaves (paper 3.5 reports 1.02-1.06). The other
        points move to their centroids. Returns the number of points added (negative:
        removed).
        """
        n = len(self.xy)
        self.step(0.0, math.inf, split=False, remove=False,
                  balance_to="tone" if target is None else target)
        if callback is not None:
            callback(self)
        return len(self.xy) - n

    def run(self, *, callback=None, final_cells: bool = True) -> Result:
        """From the current points (or the starting set ``params.start_set``,
        :meth:`init_start`) to a finished set.

        LBG iterations until converged, refine and settle iterations (:meth:`refine`);
        then, if ``params.points`` is set, the dot size is rescaled towards that count and
        the count is made exact; otherwise with ``params.balance`` the count is balanced
        against the tone; finally ``params.relax_iterations`` relaxation-only iterations,
        so no split pair is left unrelaxed.

        ``final_cells`` False: for a caller that needs only the points, ids and diameters,
        skip the statistics pass of the final points where it cannot change them (see
        :meth:`_final_cells_needed`); the result's ``mass_ratio`` is then that of the
        cells of the last relaxation iteration, before its move.
        """
        p = self.params
        if not p.points:
            smallest = p.size if p.size_model == "constant" else p.size_min
            expected = self.total_mass / float(ink(np.float64(smallest * self.size_scale)))
            if expected > MAX_POINTS:
                raise LbganimError(
                    f"dot size {smallest:g} px would need about {expected:.3g} dots on this "
                    f"{self.width}x{self.height} image (at most {MAX_POINTS:,}): use a larger size")
        if len(self.xy) == 0:
            self.init_start()
        if p.points:
            self._reach_count(p.points, callback)
        else:
            self.iterate(callback=callback)
            self.refine(callback=callback)
            if p.balance:
                self.balance(callback=callback)
        self.relax(p.relax_iterations, callback=callback)
        return self.result(fresh=final_cells or self._final_cells_needed())

    def _final_cells_needed(self) -> bool:
        """Whether the final points' cells can change the result's points or diameters.

        They cannot when the last iteration only moved points (a relaxation: no split
        child inherited its parent's cell), dots have one size (the constant model: the
        size is not read from the cell) and the density is positive everywhere (every
        cell has ink, so the final pass would drop no point)."""
        h = self.history
        return not (len(h) and h.lower[-1] == 0.0 and math.isinf(h.upper[-1])
                    and h.splits[-1] == 0 and h.removals[-1] == 0
                    and self.params.size_model == "constant" and self.active is None
                    and getattr(self, "last_diameter", None) is not None
                    and len(self.last_diameter) == len(self.xy)
                    and float(self.rho.min()) > 0.0)

    def _reach_count(self, target: int, callback):
        """Scale the dot size until LBG lands near ``target``, then make it exact (4.1)."""
        p = self.params
        if p.size_model == "constant":
            guess = math.sqrt(4.0 * self.total_mass / (math.pi * target)) / p.size
        else:
            guess = math.sqrt(4.0 * self.total_mass / (math.pi * target)) / (0.5 * (p.size_min + p.size_max))
        self.size_scale = guess
        for _ in range(6):
            self.iterate(callback=callback)
            n = len(self.xy)
            if abs(n - target) <= 0.02 * target:
                break
            self.size_scale *= math.sqrt(n / target)
            self.schedule_iteration = 0  # new sizes: restart the hysteresis (4.1)
        self.refine(balance_to=target, callback=callback)
        for _ in range(3):
            if len(self.xy) == target:
                break
            self.balance(target, callback=callback)
        # dot sizes that carry the ink of the cells the count produced
        stats = self.compute_stats()
        ratio = stats[:, V.MASS] / ink(self.diameters(stats))
        self.size_scale *= math.sqrt(float(np.mean(ratio)))

    def result(self, fresh: bool = True) -> Result:
        """The current points with the diameters of their cells.

        ``fresh`` computes the cells of the final points (one more statistics pass);
        otherwise sizes and mass ratios are those of the cells before the last move,
        which an animation frame can use since the next frame recomputes them anyway.
        """
        if not fresh and getattr(self, "last_diameter", None) is not None \
                and len(self.last_diameter) == len(self.xy):
            return Result(xy=self.xy.copy(), diameter=self.last_diameter, id=self.ids.copy(),
                          width=self.width, height=self.height, history=self.history,
                          mass_ratio=self.last_ratio, next_id=self.next_id)
        stats = self.compute_stats()
        keep = stats[:, V.MASS] > 0
        d = self.diameters(stats)
        ratio = stats[:, V.MASS] / ink(d)
        return Result(xy=self.xy[keep].copy(), diameter=d[keep], id=self.ids[keep].copy(),
                      width=self.width, height=self.height, history=self.history,
                      mass_ratio=ratio[keep], next_id=self.next_id)


def stipple_image(image, params: StippleParams | None = None, *, density=None, points=None, ids=None,
            size_map=None, callback=None, **overrides) -> Result:
    """Stipple an image in one call.

    Parameters
    ----------
    image : path, array, or None
        An image file or array (any dtype, grey/RGB/RGBA), converted with
        :class:`~lbganim.params.DensityParams` ``density`` (defaults), or None when
        ``density`` is an array already.
    params : StippleParams, optional; keyword ``overrides`` replace its fields.
    points : float (N, 2), optional
        Initial points (default: params.initial_points random points); ``ids`` theirs.

    Returns
    -------
    Result with xy float64 (N, 2), diameter float64 (N,), id int64 (N,), history.
    """
    from .. import density as D
    from ..params import DensityParams

    params = (params or StippleParams()).replace(**overrides) if overrides else (params or StippleParams())
    if image is None:
        if density is None or isinstance(density, DensityParams):
            raise LbganimError("give an image or a density array")
        rho = density
    else:
        rho = D.load_density(image, density if isinstance(density, DensityParams) else DensityParams())
    smap = None
    if params.size_model == "map":
        smap = D.load_map(size_map if size_map is not None else params.size_map, np.shape(rho))
    st = Stippler(rho, params, size_map=smap)
    if points is not None:
        st.set_points(points, ids)
    return st.run(callback=callback)
