"""A periodic cell domain: LBG on the torus [0, L)^2 (the point-set measures of paper
Fig. 7 assume one), on the Stippler's own loop and kernels."""
from __future__ import annotations

import functools
import math

import numpy as np

from ..errors import LbganimError
from ..kernels import lbg as K
from ..kernels import voronoi as V
from ..params import StippleParams
from . import Stippler

#: relative tolerance of the periodic iteration's mass check (sum of the originals'
#: masses against one period's total)
MASS_TOL = 1e-9


@functools.lru_cache(maxsize=24)
def _padded_stippler(side: int, value: float, supersampling: int) -> Stippler:
    """A stippler over the constant density of the padded square (cached per size):
    the periodic iteration computes its cells through ``Stippler.compute_stats``."""
    return Stippler(np.full((side, side), value, np.float32),
                        StippleParams(supersampling=supersampling))


class TorusStippler(Stippler):
    """LBG (and Lloyd) iterations for a constant density on the periodic square [0, L)^2.

    The loop is :class:`~lbganim.stipple.Stippler`'s own (step, iterate, refine, balance,
    relax, run); only the cell domain differs. The stippler's kernels compute Voronoi
    cells clipped to a rectangle, whose border cells are cut off and pulled inwards; the
    point-set measures of Fig. 7 assume a torus. Rather than write a second, periodic
    Voronoi kernel, each pass runs the same kernel on a padded domain by ghost points:
    the constant density is tiled onto [0, L + 2m)^2, the originals are shifted by (m, m)
    and the wrapped copies (offsets of +-L in x and/or y) of every point that lands in the
    padded domain are added after them. An original's cell is then exact as long as every
    site within twice its cell's radius is present, i.e. the margin m exceeds twice the
    largest cell radius; m is a few mean dot spacings (``margin_spacings``), and with
    m = L (a full 3 x 3 tiling) the cells are always exact, since the minimal image of any
    site seen from a point of a periodic cell lies within L/2 per axis of that point.

    Every pass checks that the originals' masses sum to one period's mass L^2 * rho
    (relative tolerance :data:`MASS_TOL`); a missing ghost would make some original's cell
    too large and break that sum, so on failure the margin is doubled (up to L) and the
    pass repeated. Only the originals' statistics feed the stippler's per-cell rule; the
    new positions are wrapped modulo L.

    Scanlines sit at y = (t + 1/2) / ss of the padded domain; since L * ss is an integer
    they are periodic too, and in x the integration is exact, so the iteration commutes
    with a translation by any (dx, k / ss) modulo L up to rounding.
    """

    def __init__(self, n_target: int, *, pixels: int = 128, supersampling: int = 8,
                 params: StippleParams | None = None, margin_spacings: float = 4.0, seed: int = 0,
                 density: float = 1.0):
        if n_target < 1 or pixels < 16 or supersampling < 1:
            raise LbganimError("TorusStippler needs n_target >= 1, pixels >= 16, supersampling >= 1")
        self.L = int(pixels)
        self.ss = int(supersampling)
        self.period_rho = float(density)
        self.period_mass = self.L * self.L * self.period_rho
        size = math.sqrt(4.0 * self.period_mass / (math.pi * n_target))
        base = params or StippleParams()
        self.margin_spacings = float(margin_spacings)
        self.max_mass_error = 0.0   # worst relative mass-sum error of any accepted pass
        self.margin_retries = 0
        self.margin = 0
        self.passes = 0
        self.last_move = math.nan
        super().__init__(np.full((self.L, self.L), self.period_rho, np.float32),
                         base.replace(size=size, size_model="constant", seed=int(seed)))
        self.cache_neighbours = False  # the padded stippler keeps its own lists

    def wrap(self, xy):
        xy = np.mod(np.asarray(xy, np.float64), self.L)
        xy[xy >= self.L] = 0.0
        return np.ascontiguousarray(xy)

    def set_points(self, xy, ids=None, next_id=None, **kwargs):
        super().set_points(self.wrap(xy), ids, next_id, **kwargs)

    @property
    def spacing(self) -> float:
        return self.L / math.sqrt(max(len(self.xy), 1))

    def _margin_for(self, n: int) -> int:
        q = max(1, self.L // 16)
        need = self.margin_spacings * self.L / math.sqrt(max(n, 1))
        return int(min(self.L, q * math.ceil(need / q)))

    def padded_points(self, margin: int) -> np.ndarray:
        """Originals shifted by (m, m), then their wrapped copies inside [0, L + 2m]^2."""
        L, m = self.L, margin
        side = L + 2 * m
        base = self.xy + m
        parts = [base]
        for ox in (-L, 0, L):
            for oy in (-L, 0, L):
                if ox == 0 and oy == 0:
                    continue
                q = base + (ox, oy)
                keep = (q[:, 0] >= 0) & (q[:, 0] <= side) & (q[:, 1] >= 0) & (q[:, 1] <= side)
                parts.append(q[keep])
        return np.ascontiguousarray(np.concatenate(parts))

    def _stats_at(self, margin: int) -> np.ndarray:
        pts = self.padded_points(margin)
        st = _padded_stippler(self.L + 2 * margin, self.period_rho, self.ss)
        st.set_points(pts)
        if len(st.xy) != len(pts):  # set_points keeps the sites inside the domain: all are
            raise LbganimError("a padded point fell outside the padded domain")
        stats = st.compute_stats()
        st.stats = None
        return np.ascontiguousarray(stats[: len(self.xy)])

    def compute_stats(self, sites=None) -> np.ndarray:
        """Statistics of the originals' periodic cells (centroids in padded coordinates,
        ``self.margin`` the shift); checks mass conservation, widening the margin if needed."""
        if sites is not None:
            raise LbganimError("the periodic domain computes every cell")
        n = len(self.xy)
        if n == 0:
            raise LbganimError("no points left to stipple with")
        m = self._margin_for(n)
        while True:
            stats = self._stats_at(m)
            err = abs(float(stats[:, V.MASS].sum()) - self.period_mass) / self.period_mass
            if err <= MASS_TOL or m >= self.L:
                break
            m = min(self.L, 2 * m)
            self.margin_retries += 1
        if err > MASS_TOL:
            raise LbganimError(f"periodic cells do not add up to one period (relative error {err:.3g})")
        self.margin = m
        self.passes += 1
        self.max_mass_error = max(self.max_mass_error, err)
        self.stats = stats
        return stats

    def mass_sum(self) -> float:
        """Sum of the originals' cell masses (equals L^2 * rho, one period's mass)."""
        return float(self.compute_stats()[:, V.MASS].sum())

    def _update_domain(self) -> tuple[float, float]:
        side = float(self.L + 2 * self.margin)
        return side, side

    def _place(self, xy: np.ndarray) -> np.ndarray:
        return self.wrap(xy - self.margin)

    def step(self, *args, **kwargs):
        """One LBG iteration (Lloyd with split=remove=False); also sets ``last_move``, the
        RMS move of the kept points in dot spacings."""
        before, spacing = self.xy, self.spacing
        out = super().step(*args, **kwargs)
        kept = self.last_decision == K.KEEP
        if kept.any():
            first = np.cumsum(self.last_counts) - self.last_counts
            move = self.xy[first[kept]] - before[kept]
            move -= self.L * np.round(move / self.L)
            self.last_move = float(np.sqrt(np.mean(np.sum(move * move, axis=1)))) / spacing
        else:
            self.last_move = 0.0
        return out

    def relax(self, n: int, tolerance: float = 0.0, *, callback=None) -> tuple[int, float]:
        """Up to ``n`` Lloyd iterations; stops early when the RMS move drops below
        ``tolerance`` dot spacings. Returns (iterations, last RMS move)."""
        rms = math.nan
        for k in range(n):
            self.step(0.0, math.inf, split=False, remove=False)
            rms = self.last_move
            if callback is not None:
                callback(self)
            if rms < tolerance:
                return k + 1, rms
        return n, rms

    def unit_points(self) -> np.ndarray:
        """The points on the unit torus [0, 1)^2."""
        return self.xy / self.L
