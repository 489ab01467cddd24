"""The paper's evaluation (Deussen et al. 2017, sections 3.3-3.5, Figs. 4-7 and 9), as computations.

Everything here is importable without matplotlib (the plots live in :mod:`lbganim.plots`)
and reproducible from one seed: every random draw comes from a generator seeded with
``(seed, section, run)``. :func:`run_analysis` runs all sections and returns an
:class:`Analysis` (``results``: plain JSON-able numbers; ``arrays``: the curves and point
sets the plots need); :func:`write_report` writes ``report.md`` and ``results.json``.

Sections
--------
tone ramp (Fig. 6, 3.5)
    The quadratic ramp rho(x) = max((x / W)^2, eps), a constant dot size for about 1000
    dots, the share of all ink that falls in each quarter, averaged over many runs, against
    the exact share of the density, for the pipelines of :data:`PIPELINES`: the library's
    ``Stippler.run`` with and without the balance step, and the paper's algorithm alone.
bias (3.5)
    Mean ratio of cell mass to dot ink for symmetric hysteresis bands
    ``T_l = 1 - a/2, T_u = 1 + a/2`` held fixed, and for the widening schedule of
    :class:`~lbganim.params.StippleParams`, for the same pipelines.
convergence (Figs. 4, 5a)
    The approximation error per iteration of LBG from one point, LBG from random points
    and weighted Lloyd (Secord) from the same random points, from rejection sampling and
    from Floyd-Steinberg error diffusion.
hysteresis (Fig. 5b)
    Iterations to converge and point count per iteration for fixed band widths a.
Lloyd baseline (Fig. 9)
    Floyd-Steinberg, ten weighted Lloyd steps, and LBG at about 2500 points.
point-set quality (Fig. 7)
    On a constant density over a periodic square (:class:`TorusStippler`): mean
    periodogram, radial power, anisotropy, delta_min, delta_avg, nu_eff and Omega of LBG,
    converged Lloyd and white noise.

The approximation error
-----------------------
The paper's error (3.4) is the mean squared difference between each cell's mass (its
integral of the density) and its dot's ink, ``mean((m_i - ink_i)^2)`` in pixel^4; the
stippler's ``history.error`` is the relative version ``mean(((m_i - ink_i) / ink_i)^2)``.
:class:`RecordingStippler` records both at every iteration from the same statistics
pass. With a constant dot size the two differ only by the factor ``ink^2``; the report
gives both.
"""
from __future__ import annotations

import dataclasses
import functools
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np

from .errors import LbganimError
from .kernels import lbg as K
from .kernels import voronoi as V
from .kernels._jit import jit
from .params import DensityParams, StippleParams
from .stipple import History, Stippler, cell_diameters, ink, lbg_update


#: relative tolerance of the periodic iteration's mass check (sum of the originals'
#: masses against one period's total)
MASS_TOL = 1e-9


# ---------------------------------------------------------------------------------------
# configuration
# ---------------------------------------------------------------------------------------
#: more tone-ramp runs than this would take days (about 0.6 s a run)
MAX_RUNS = 10_000


@dataclass(frozen=True)
class AnalysisConfig:
    """Sizes and counts of every section; :meth:`quick_config` is the under-a-minute version."""

    # tone ramp (Fig. 6)
    ramp_width: int = 512
    ramp_height: int = 128
    ramp_points: int = 1000
    ramp_runs: int = 100
    epsilon: float = DensityParams().epsilon
    # bias (3.5)
    bias_widths: tuple = (0.2, 0.4, 0.6, 0.8, 1.0, 1.2)
    bias_runs: int = 10
    bias_image_width: int = 256
    bias_image_points: int = 4000
    max_iterations: int = 100
    # convergence (Figs. 4, 5a)
    conv_image_width: int = 512
    conv_points: int = 8000
    conv_iterations: int = 50
    # hysteresis (Fig. 5b)
    hyst_widths: tuple = (0.2, 0.4, 0.6, 0.8, 1.0)
    hyst_image_width: int = 256
    hyst_points: int = 4000
    # Lloyd baseline (Fig. 9)
    fig9_image_width: int = 256
    fig9_points: int = 2500
    fig9_lloyd_iterations: int = 10
    # point-set quality (Fig. 7)
    torus_points: int = 1024
    torus_pixels: int = 128
    torus_supersampling: int = 8
    torus_realisations: int = 10
    torus_initial_points: int = 100
    torus_lower: float = 0.9   # a = 0.2 at the start (Fig. 7), widening to the defaults' end band
    torus_upper: float = 1.1
    lloyd_iterations: int = 1000
    lloyd_tolerance: float = 1e-4  # stop when the RMS move is below this many dot spacings
    quick: bool = False

    @classmethod
    def quick_config(cls, **changes) -> "AnalysisConfig":
        base = cls(ramp_runs=10, bias_widths=(0.2, 0.6, 1.0), bias_runs=3, bias_image_width=128,
                   bias_image_points=1000, max_iterations=60, conv_image_width=192, conv_points=1500,
                   conv_iterations=30, hyst_widths=(0.2, 0.6, 1.0), hyst_image_width=160,
                   hyst_points=1500, fig9_image_width=160, fig9_points=1000, torus_points=512,
                   torus_pixels=96, torus_realisations=3, lloyd_iterations=200, quick=True)
        return dataclasses.replace(base, **changes)

    def with_runs(self, runs: int) -> "AnalysisConfig":
        """``runs`` ramp runs; the bias seeds and torus realisations are capped at it too."""
        if not 1 <= runs <= MAX_RUNS:
            raise LbganimError(f"--runs must be in 1..{MAX_RUNS} (got {runs}; 100 runs take about a minute)")
        return dataclasses.replace(self, ramp_runs=runs, bias_runs=min(self.bias_runs, runs),
                                   torus_realisations=max(2, min(self.torus_realisations, runs)))


def _seed(base: int, *keys: int) -> int:
    """A 63-bit seed for (base, section, run, ...), independent across keys."""
    return int(np.random.SeedSequence([int(base), *map(int, keys)]).generate_state(2, np.uint64)[0]
               >> np.uint64(1))


def _rng(base: int, *keys: int) -> np.random.Generator:
    return np.random.default_rng([int(base), *map(int, keys)])


SECTION_IDS = {"ramp": 1, "bias": 2, "convergence": 3, "hysteresis": 4, "fig9": 5, "torus": 6,
               "periodic": 7}


def fixed_band(a: float, base: StippleParams | None = None, **changes) -> StippleParams:
    """Symmetric hysteresis held fixed: T_l = 1 - a/2, T_u = 1 + a/2 at every iteration."""
    lo, hi = 1.0 - 0.5 * a, 1.0 + 0.5 * a
    return (base or StippleParams()).replace(lower=lo, upper=hi, lower_end=lo, upper_end=hi, **changes)


# ---------------------------------------------------------------------------------------
# densities
# ---------------------------------------------------------------------------------------
def quadratic_ramp(width: int, height: int, epsilon: float = 0.01) -> np.ndarray:
    """The paper's ramp (Fig. 6): rho(x) = (x / W)^2 at pixel centres, floored at epsilon."""
    x = (np.arange(width) + 0.5) / width
    return np.ascontiguousarray(np.maximum(np.tile(x * x, (height, 1)), epsilon), dtype=np.float32)


def ramp_quarter_shares(rho: np.ndarray, q: int = 4) -> np.ndarray:
    """Exact share of the density's total mass in each of ``q`` vertical strips."""
    w = rho.shape[1]
    edges = [k * w // q for k in range(q + 1)]
    s = np.array([rho[:, edges[k]:edges[k + 1]].sum(dtype=np.float64) for k in range(q)])
    return s / s.sum()


def ink_shares(xy: np.ndarray, diameter: np.ndarray, width: int, q: int = 4) -> np.ndarray:
    """Share of all dots' ink whose centre lies in each of ``q`` vertical strips."""
    k = np.clip((xy[:, 0] * q / width).astype(np.int64), 0, q - 1)
    s = np.bincount(k, weights=ink(diameter), minlength=q)
    return s / s.sum()


def dot_size_for(rho: np.ndarray, n: int) -> float:
    """The constant dot diameter whose ink, ``n`` times, equals the density's total mass."""
    return math.sqrt(4.0 * float(rho.sum(dtype=np.float64)) / (math.pi * n))


def sample_density(width: int) -> tuple[np.ndarray, str]:
    """A photograph's darkness map ``width`` pixels wide: the shipped samples/hopper.jpg
    (returned with its name)."""
    import cv2

    from . import density as D
    from .image import sample

    g = D.to_grey(D.read_image(sample()))
    name = "samples/hopper.jpg"
    h, w = g.shape
    if width != w:
        g = cv2.resize(g, (width, max(1, round(width * h / w))), interpolation=cv2.INTER_AREA)
    return D.darkness(g, DensityParams()), name


# ---------------------------------------------------------------------------------------
# initial point sets for weighted Voronoi stippling (Secord 2002; paper Fig. 9)
# ---------------------------------------------------------------------------------------
def rejection_sample(rho: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points distributed by the density: uniform candidates kept with prob rho/max."""
    h, w = rho.shape
    top = float(rho.max())
    if not top > 0:
        raise LbganimError("the density is zero everywhere")
    out = []
    got = 0
    while got < n:
        m = max(64, int(1.3 * (n - got) * top / max(float(rho.mean()), 1e-12)))
        c = rng.random((m, 2)) * (w, h)
        v = rho[np.minimum(c[:, 1].astype(np.int64), h - 1), np.minimum(c[:, 0].astype(np.int64), w - 1)]
        keep = c[rng.random(m) * top < v]
        out.append(keep)
        got += len(keep)
    return np.ascontiguousarray(np.concatenate(out)[:n])


@jit
def _floyd_steinberg(v, out):
    """Classic Floyd-Steinberg error diffusion of ``v`` (modified) at threshold 1/2."""
    h, w = v.shape
    for r in range(h):
        for c in range(w):
            old = v[r, c]
            new = 1.0 if old >= 0.5 else 0.0
            out[r, c] = new > 0.0
            e = old - new
            if c + 1 < w:
                v[r, c + 1] += e * (7.0 / 16.0)
            if r + 1 < h:
                if c > 0:
                    v[r + 1, c - 1] += e * (3.0 / 16.0)
                v[r + 1, c] += e * (5.0 / 16.0)
                if c + 1 < w:
                    v[r + 1, c + 1] += e * (1.0 / 16.0)


def floyd_steinberg(rho: np.ndarray, n: int) -> np.ndarray:
    """About ``n`` points by error diffusion of the density scaled to ``n`` dots (Fig. 9a).

    Each pixel holds rho * n / sum(rho) dots; where that exceeds one, the density is first
    averaged over b x b blocks (dot positions are the centres of the chosen pixels).
    """
    import cv2

    h, w = rho.shape
    v = rho.astype(np.float64) * (n / float(rho.sum(dtype=np.float64)))
    b = max(1, int(math.ceil(math.sqrt(float(v.max())))))
    if b > 1:
        v = cv2.resize(v, (max(1, w // b), max(1, h // b)), interpolation=cv2.INTER_AREA) * (b * b)
    v = np.ascontiguousarray(v)
    out = np.zeros(v.shape, np.bool_)
    _floyd_steinberg(v, out)
    r, c = np.nonzero(out)
    sx, sy = w / v.shape[1], h / v.shape[0]
    return np.ascontiguousarray(np.column_stack([(c + 0.5) * sx, (r + 0.5) * sy]), dtype=np.float64)


# ---------------------------------------------------------------------------------------
# a stippler that also records the paper's absolute error
# ---------------------------------------------------------------------------------------
class RecordingStippler(Stippler):
    """:class:`~lbganim.stipple.Stippler` that records, per iteration, the paper's error.

    ``abs_error[k]`` is ``mean((m_i - ink_i)^2)`` (pixel^4) of the set at the start of
    iteration ``k``, told by the stippler's observer hook from the statistics pass each
    iteration makes anyway (so it pairs with ``history.error[k]``, the relative version).
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.abs_error: list[float] = []
        self.observers.append(self._record)

    def _record(self, st, stats, target):
        self.abs_error.append(float(np.mean((stats[:, V.MASS] - target) ** 2)))

    def current_error(self) -> tuple[float, float]:
        """(relative, absolute) error of the current set (one more statistics pass)."""
        stats = self.compute_stats()
        target = ink(self.diameters(stats))
        return (float(np.mean(((stats[:, V.MASS] - target) / target) ** 2)),
                float(np.mean((stats[:, V.MASS] - target) ** 2)))

    def curves(self) -> dict:
        """Per iteration k = 0..K: points, relative and absolute error of the set after k
        iterations (the last entry is the final set)."""
        rel, ab = self.current_error()
        h = self.history
        return {"points": h.points + [len(self.xy)], "error": h.error + [rel],
                "abs_error": self.abs_error + [ab], "splits": h.splits, "removals": h.removals}


def weighted_lloyd(rho: np.ndarray, xy: np.ndarray, iterations: int, size: float) -> RecordingStippler:
    """Weighted Voronoi stippling (Secord 2002): Lloyd iterations on the same kernels."""
    st = RecordingStippler(rho, StippleParams(size=size))
    st.set_points(xy)
    st.relax(iterations)
    return st


# ---------------------------------------------------------------------------------------
# LBG and Lloyd on the periodic square (Fig. 7)
# ---------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=24)
def _padded_stippler(side: int, value: float, supersampling: int) -> Stippler:
    """A stippler over the constant density of the padded square (cached per size):
    the periodic iteration computes its cells through ``Stippler.compute_stats``."""
    return Stippler(np.full((side, side), value, np.float32),
                        StippleParams(supersampling=supersampling))


class _TorusCells(Stippler):
    """The periodic cell domain: statistics of the originals' cells on the torus, and
    updated points wrapped back onto it (see :class:`TorusStippler`)."""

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


class TorusStippler(RecordingStippler, _TorusCells):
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


# ---------------------------------------------------------------------------------------
# sections
# ---------------------------------------------------------------------------------------
def _stats_of(values) -> dict:
    v = np.asarray(values, np.float64)
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if len(v) > 1 else 0.0,
            "min": float(v.min()), "max": float(v.max())}


def paper_lbg(st: Stippler, tolerance: float = 0.0):
    """The paper's algorithm on ``st``: LBG iterations (Algorithm 1, the params' schedule)
    until nothing splits or is removed (``tolerance`` 0) or ``max_iterations``, then the
    params' relaxation iterations; no refine iterations, no balancing.

    Returns (iterations, converged).
    """
    if len(st.xy) == 0:
        st.init_random()
    base = st.params
    # through the stippler's own setter, and back: the caller's parameters stay its own
    st.set_params(base.replace(tolerance=tolerance))
    try:
        its = st.iterate()
        h = st.history
        converged = h.splits[-1] + h.removals[-1] <= tolerance * h.points[-1]
        st.relax(base.relax_iterations)
    finally:
        st.set_params(base)
    return its, bool(converged)


#: the pipelines the tone ramp and the bias compare
PIPELINES = {
    "balance": "Stippler.run(): LBG (converged to the params' tolerance), refine iterations at the narrow "
               "band, balancing, relaxation (the library's default)",
    "no_balance": "Stippler.run() with balance=False: LBG, refine iterations, relaxation",
    "paper": "the paper's algorithm: LBG until nothing splits or is removed, then the relaxation "
             "iterations (no refine, no balancing)",
}


def _run_pipeline(rho, params: StippleParams, mode: str):
    """(Result, LBG iterations of the first phase or None) of one pipeline of PIPELINES."""
    st = Stippler(rho, params.replace(balance=(mode == "balance")))
    st.init_random(1)
    if mode == "paper":
        its, _ = paper_lbg(st)
        return st.result(), its
    return st.run(), None


def section_tone_ramp(cfg: AnalysisConfig, seed: int) -> tuple[dict, dict]:
    """Fig. 6: ink share per quarter of the quadratic ramp, averaged over runs."""
    rho = quadratic_ramp(cfg.ramp_width, cfg.ramp_height, cfg.epsilon)
    want = ramp_quarter_shares(rho)
    size = dot_size_for(rho, cfg.ramp_points)
    out = {"width": cfg.ramp_width, "height": cfg.ramp_height, "epsilon": cfg.epsilon,
           "dot_size": size, "target_points": cfg.ramp_points, "runs": cfg.ramp_runs,
           "exact_shares": want.tolist(), "goal": 0.005, "modes": {}}
    arrays = {"exact": want}
    for mode in PIPELINES:
        shares, counts, iters, ratios, qratio = [], [], [], [], []
        example = None
        for r in range(cfg.ramp_runs):
            p = StippleParams(size=size, seed=_seed(seed, SECTION_IDS["ramp"], r))
            res, _ = _run_pipeline(rho, p, mode)
            shares.append(ink_shares(res.xy, res.diameter, cfg.ramp_width))
            qk = np.clip((res.xy[:, 0] * 4 / cfg.ramp_width).astype(np.int64), 0, 3)
            qratio.append([float(np.mean(res.mass_ratio[qk == k])) if np.any(qk == k) else math.nan
                           for k in range(4)])
            counts.append(len(res))
            iters.append(len(res.history))
            ratios.append(float(np.mean(res.mass_ratio)))
            if example is None:
                example = (res.xy, res.diameter)
        s = np.array(shares)
        mean = s.mean(0)
        err = np.abs(mean - want)
        std = s.std(0, ddof=1) if len(s) > 1 else np.zeros(4)
        out["modes"][mode] = {
            "pipeline": PIPELINES[mode], "shares": mean.tolist(), "share_std": std.tolist(),
            "abs_error": err.tolist(), "max_abs_error": float(err.max()),
            "meets_goal": bool(err.max() <= 0.005), "points": _stats_of(counts),
            "iterations": _stats_of(iters), "mass_ratio": _stats_of(ratios),
            "quarter_mass_ratio": np.nanmean(np.array(qratio), axis=0).tolist()}
        arrays[mode] = {"shares": mean, "std": std, "example_xy": example[0], "example_d": example[1]}
    arrays["rho_shape"] = rho.shape
    return out, arrays


def _bias_runs(rho, size, params: StippleParams, runs: int, seed: int, key: int) -> dict:
    """Mean mass ratio over ``runs`` runs from one random point, for every pipeline.

    The runs of one index share a seed, so all pipelines start with the same LBG phase.
    """
    rows = {}
    for mode in ("paper", "no_balance", "balance"):
        v = []
        for r in range(runs):
            p = params.replace(size=size, seed=_seed(seed, SECTION_IDS["bias"], key, r))
            res, its = _run_pipeline(rho, p, mode)
            if mode == "paper":
                h = res.history
                last = its - 1
                conv = h.splits[last] + h.removals[last] == 0
            else:
                conv = math.nan
                its = len(res.history)
            v.append((float(np.mean(res.mass_ratio)), len(res), its, conv))
        a = np.array(v, dtype=np.float64)
        rows[mode] = {"mass_ratio": _stats_of(a[:, 0]), "points": _stats_of(a[:, 1]),
                      "iterations": _stats_of(a[:, 2]),
                      "converged": None if mode != "paper" else float(a[:, 3].mean()),
                      "per_run": a[:, 0].tolist()}
    return rows


def section_bias(cfg: AnalysisConfig, seed: int) -> tuple[dict, dict]:
    """3.5: mean mass/ink ratio for fixed symmetric bands, with and without balancing."""
    img, name = sample_density(cfg.bias_image_width)
    ramp = quadratic_ramp(cfg.ramp_width, cfg.ramp_height, cfg.epsilon)
    cases = {"ramp": (ramp, dot_size_for(ramp, cfg.ramp_points), cfg.ramp_points),
             "image": (img, dot_size_for(img, cfg.bias_image_points), cfg.bias_image_points)}
    out = {"image": name, "widths": list(cfg.bias_widths), "runs": cfg.bias_runs,
           "max_iterations": cfg.max_iterations, "goal": [0.98, 1.02], "paper": [1.02, 1.06], "cases": {}}
    base = StippleParams(max_iterations=cfg.max_iterations)
    for ci, (cname, (rho, size, n)) in enumerate(cases.items()):
        rows = {}
        for wi, a in enumerate(cfg.bias_widths):
            rows[f"{a:g}"] = _bias_runs(rho, size, fixed_band(a, base), cfg.bias_runs, seed, 100 * ci + wi)
            rows[f"{a:g}"]["a"] = a
            rows[f"{a:g}"]["band"] = [1 - a / 2, 1 + a / 2]
        sched = base
        rows["widening"] = _bias_runs(rho, size, sched, cfg.bias_runs, seed, 100 * ci + 99)
        rows["widening"]["band"] = [sched.lower, sched.upper, sched.lower_end, sched.upper_end,
                                    sched.ramp_iterations]
        out["cases"][cname] = {"size": size, "target_points": n, "shape": list(rho.shape), "rows": rows}
    return out, {}


def section_convergence(cfg: AnalysisConfig, seed: int) -> tuple[dict, dict]:
    """Figs. 4 / 5a: error and point count per iteration for LBG and weighted Lloyd."""
    rho, name = sample_density(cfg.conv_image_width)
    size = dot_size_for(rho, cfg.conv_points)
    K_ = cfg.conv_iterations
    p = StippleParams(size=size, seed=_seed(seed, SECTION_IDS["convergence"], 0), max_iterations=K_)
    h, w = rho.shape
    curves, info = {}, {}

    def lbg(start_xy, library=False):
        # paper: LBG until nothing splits or is removed (Algorithm 1); library:
        # Stippler.run() (tolerance, refine, balance, relaxation); both continue with
        # relaxation-only iterations so the curves span the same number of iterations
        st = RecordingStippler(rho, p if library else p.replace(tolerance=0.0))
        if start_xy is None:
            st.init_random(1)
        else:
            st.set_points(start_xy)
        if library:
            st.run()
            k = next((i + 1 for i in range(len(st.history))
                      if st.history.splits[i] + st.history.removals[i] <= p.tolerance * st.history.points[i]),
                     None)
            converged = k is not None
        else:
            k = st.iterate(K_)
            h = st.history
            converged = h.splits[-1] + h.removals[-1] == 0
        st.relax(max(K_ - len(st.history), 0))
        return st, k, bool(converged)

    n = cfg.conv_points
    rng = _rng(seed, SECTION_IDS["convergence"], 1)
    rand = rng.random((n, 2)) * (w, h)
    for key, start, library in (("lbg_one_point", None, False), ("lbg_random", rand, False),
                                ("library_one_point", None, True)):
        t = time.perf_counter()
        st, k, c = lbg(start, library)
        curves[key] = st.curves()
        info[key] = {"lbg_iterations": k, "converged": c, "seconds": time.perf_counter() - t}
    starts = {"lloyd_random": rand,
              "lloyd_rejection": rejection_sample(rho, n, _rng(seed, SECTION_IDS["convergence"], 2)),
              "lloyd_floyd_steinberg": floyd_steinberg(rho, n)}
    for key, xy in starts.items():
        t = time.perf_counter()
        st = weighted_lloyd(rho, xy, K_, size)
        curves[key] = st.curves()
        info[key] = {"seconds": time.perf_counter() - t}
    for key, c in curves.items():
        e = c["error"]
        info[key].update({
            "initial_points": c["points"][0], "final_points": c["points"][-1],
            "error_at": {str(i): e[i] for i in (0, 5, 10, 15, 20, K_) if i < len(e)},
            "abs_error_at": {str(i): c["abs_error"][i] for i in (0, 5, 10, 15, 20, K_) if i < len(e)},
            "final_error": e[-1], "final_abs_error": c["abs_error"][-1]})
    best_lloyd = min(curves["lloyd_random"]["error"])
    for key, c in curves.items():
        e = np.asarray(c["error"])
        hit = np.flatnonzero(e <= best_lloyd)
        info[key]["iterations_to_lloyd50_error"] = int(hit[0]) if hit.size else None
    out = {"image": name, "shape": [h, w], "dot_size": size, "target_points": n, "iterations": K_,
           "ink": float(ink(np.array([size]))[0]), "schedule": [p.lower, p.upper, p.lower_end, p.upper_end,
                                                                p.ramp_iterations],
           "runs": info, "curves": curves}
    return out, {"curves": curves}


def section_hysteresis(cfg: AnalysisConfig, seed: int) -> tuple[dict, dict]:
    """Fig. 5b: iterations to converge and points per iteration for band widths a.

    Converged by the paper's rule (an iteration without splits or removals); the
    iteration at which the library's ``tolerance`` would have stopped is given too.
    """
    rho, name = sample_density(cfg.hyst_image_width)
    size = dot_size_for(rho, cfg.hyst_points)
    base = StippleParams(size=size, max_iterations=cfg.max_iterations, tolerance=0.0)
    tol = StippleParams().tolerance
    rows = {}
    variants = [(f"{a:g}", fixed_band(a, base)) for a in cfg.hyst_widths] + [("widening", base)]
    for vi, (key, p) in enumerate(variants):
        st = Stippler(rho, p.replace(seed=_seed(seed, SECTION_IDS["hysteresis"], vi)))
        st.init_random(1)
        its = st.iterate()
        h = st.history
        converged = h.splits[-1] == 0 and h.removals[-1] == 0
        changes = np.array(h.splits) + np.array(h.removals)
        hit = np.flatnonzero(changes <= tol * np.array(h.points))
        tail = (h.points + [len(st.xy)])[-max(3, its // 4) - 1:]
        rows[key] = {"band": [p.lower, p.upper, p.lower_end, p.upper_end], "iterations": its,
                     "converged": bool(converged),
                     "iterations_library_tolerance": int(hit[0]) + 1 if hit.size else None,
                     "final_points": len(st.xy),
                     "points": h.points + [len(st.xy)], "error": h.error,
                     "tail_range": [min(tail), max(tail)],
                     "final_mass_ratio": float(st.total_mass / (len(st.xy) * ink(np.array([size]))[0]))}
    return {"image": name, "shape": list(rho.shape), "dot_size": size, "target_points": cfg.hyst_points,
            "max_iterations": cfg.max_iterations, "library_tolerance": tol, "rows": rows}, {}


def section_fig9(cfg: AnalysisConfig, seed: int) -> tuple[dict, dict]:
    """Fig. 9: Floyd-Steinberg, + ten weighted Lloyd steps, and LBG, at ~2500 points."""
    rho, name = sample_density(cfg.fig9_image_width)
    size = dot_size_for(rho, cfg.fig9_points)
    sets, info = {}, {}
    t = time.perf_counter()
    fs = floyd_steinberg(rho, cfg.fig9_points)
    t_fs = time.perf_counter() - t
    st0 = RecordingStippler(rho, StippleParams(size=size))
    st0.set_points(fs)
    rel, ab = st0.current_error()
    sets["floyd_steinberg"] = fs
    info["floyd_steinberg"] = {"points": len(fs), "error": rel, "abs_error": ab, "seconds": t_fs}
    t = time.perf_counter()
    st = weighted_lloyd(rho, fs, cfg.fig9_lloyd_iterations, size)
    dt = time.perf_counter() - t
    rel, ab = st.current_error()
    sets["floyd_steinberg_lloyd"] = st.xy.copy()
    info["floyd_steinberg_lloyd"] = {"points": len(st.xy), "error": rel, "abs_error": ab, "seconds": t_fs + dt,
                                     "iterations": cfg.fig9_lloyd_iterations}
    t = time.perf_counter()
    lb = RecordingStippler(rho, StippleParams(size=size, seed=_seed(seed, SECTION_IDS["fig9"], 0)))
    res = lb.run()
    dt = time.perf_counter() - t
    rel, ab = lb.current_error()
    sets["lbg"] = res.xy
    info["lbg"] = {"points": len(res), "error": rel, "abs_error": ab, "seconds": dt,
                   "iterations": len(res.history)}
    for key, xy in sets.items():
        nn = _nn_local(xy, rho, size)
        info[key]["nn_ratio"] = nn
    return ({"image": name, "shape": list(rho.shape), "dot_size": size, "target_points": cfg.fig9_points,
             "sets": info},
            {"sets": sets, "shape": rho.shape, "size": size})


def _nn_local(xy, rho, size) -> dict:
    """Nearest-neighbour distance over the local expected spacing sqrt(ink / rho(x)):
    min / mean / 5th percentile (a density-adapted delta_min / delta_avg, borders included)."""
    from .metrics.pointset import nn_distances

    h, w = rho.shape
    scale = max(w, h)
    nn = nn_distances(xy / scale, periodic=False) * scale
    r = rho[np.clip(xy[:, 1].astype(np.int64), 0, h - 1), np.clip(xy[:, 0].astype(np.int64), 0, w - 1)]
    ref = np.sqrt(float(ink(np.array([size]))[0]) / np.maximum(r, 1e-6))
    q = nn / ref
    return {"min": float(q.min()), "p5": float(np.percentile(q, 5)), "mean": float(q.mean())}


def section_point_quality(cfg: AnalysisConfig, seed: int) -> tuple[dict, dict]:
    """Fig. 7: spectral and spatial measures on the torus for LBG, Lloyd and white noise."""
    from .metrics import pointset as M

    n = cfg.torus_points
    R = cfg.torus_realisations
    kmax = int(math.ceil(2.5 * math.sqrt(n)))
    lbg_params = StippleParams(lower=cfg.torus_lower, upper=cfg.torus_upper, max_iterations=cfg.max_iterations)
    sets = {"lbg": [], "lbg_paper": [], "lloyd": [], "white": []}
    info = {k: [] for k in sets}
    mass_err = 0.0
    retries = 0
    for r in range(R):
        key = SECTION_IDS["torus"]
        # LBG from 100 random points (as in Fig. 5c): the library's pipeline (converge to
        # its tolerance, refine iterations, relaxation) and the paper's (until nothing
        # changes, relaxation), from the same start
        for variant in ("lbg", "lbg_paper"):
            t = time.perf_counter()
            p = lbg_params if variant == "lbg" else lbg_params.replace(tolerance=0.0)
            ts = TorusStippler(n, pixels=cfg.torus_pixels, supersampling=cfg.torus_supersampling,
                               params=p, seed=_seed(seed, key, r, 0))
            ts.init_random(cfg.torus_initial_points, rng=_rng(seed, key, r, 1))
            if variant == "lbg":
                ts.run()
                its = next((i + 1 for i in range(len(ts.history)) if ts.history.splits[i] +
                            ts.history.removals[i] <= p.tolerance * ts.history.points[i]), None)
                conv = its is not None
            else:
                its = ts.iterate()
                h = ts.history
                conv = h.splits[-1] + h.removals[-1] == 0
                ts.relax(ts.params.relax_iterations)
            sets[variant].append(ts.unit_points())
            info[variant].append({"iterations": its, "converged": bool(conv), "points": len(ts.xy),
                                  "seconds": time.perf_counter() - t})
            mass_err = max(mass_err, ts.max_mass_error)
            retries += ts.margin_retries
        # Lloyd from n random points, until converged
        t = time.perf_counter()
        tl = TorusStippler(n, pixels=cfg.torus_pixels, supersampling=cfg.torus_supersampling,
                           seed=_seed(seed, key, r, 2))
        tl.init_random(n, rng=_rng(seed, key, r, 3))
        its, rms = tl.relax(cfg.lloyd_iterations, cfg.lloyd_tolerance)
        sets["lloyd"].append(tl.unit_points())
        info["lloyd"].append({"iterations": its, "final_rms_move": rms, "points": n,
                              "seconds": time.perf_counter() - t})
        mass_err = max(mass_err, tl.max_mass_error)
        retries += tl.margin_retries
        sets["white"].append(_rng(seed, key, r, 4).random((n, 2)))
        info["white"].append({"points": n})
    out = {"points": n, "realisations": R, "kmax": kmax, "pixels": cfg.torus_pixels,
           "supersampling": cfg.torus_supersampling, "lbg_schedule": [lbg_params.lower, lbg_params.upper,
                                                                       lbg_params.lower_end, lbg_params.upper_end,
                                                                       lbg_params.ramp_iterations],
           "lbg_initial_points": cfg.torus_initial_points, "lloyd_max_iterations": cfg.lloyd_iterations,
           "lloyd_tolerance": cfg.lloyd_tolerance, "max_mass_error": mass_err, "margin_retries": retries,
           "white_noise_anisotropy_db": M.white_noise_anisotropy_db(R), "methods": {}}
    arrays = {"examples": {}, "periodogram": {}, "radial": {}, "anisotropy": {}}
    for key, pts in sets.items():
        summ = [M.summary(p, kmax=kmax) for p in pts]
        P = M.mean_periodogram(pts, kmax)
        f, power = M.radial_power(P)
        _, aniso = M.anisotropy(P)
        n_mean = float(np.mean([len(p) for p in pts]))
        nu = M.normalized_frequencies(f, int(round(n_mean)))
        nu_eff = M.effective_nyquist(nu, power)
        omega = M.oscillation(nu, power, nu_eff=nu_eff, nu_max=2.5)
        m = {"summary": {k: _stats_of([s[k] for s in summ]) for k in ("N", "delta_min", "delta_avg",
                                                                       "nu_eff", "omega")},
             "mean_spectrum": {"nu_eff": nu_eff, "omega": omega,
                               "peak_power": float(np.nanmax(power)),
                               "peak_nu": float(nu[int(np.nanargmax(power))]),
                               "anisotropy_db_mean": float(np.nanmean(aniso[np.isfinite(aniso)])),
                               "anisotropy_db_low": float(np.nanmean(aniso[(nu <= 1.0) & np.isfinite(aniso)]))},
             "runs": info[key],
             "curves": {"nu": nu.tolist(), "power": power.tolist(), "anisotropy_db": aniso.tolist()}}
        out["methods"][key] = m
        arrays["examples"][key] = pts[0]
        P = P.copy()
        P[kmax, kmax] = 0.0
        arrays["periodogram"][key] = P
        arrays["radial"][key] = (nu, power)
        arrays["anisotropy"][key] = (nu, aniso)
    return out, arrays


def section_periodic_check(cfg: AnalysisConfig, seed: int) -> tuple[dict, dict]:
    """Verifies the periodic iteration: mass conservation and translation invariance."""
    n = cfg.torus_points
    L = cfg.torus_pixels
    ss = cfg.torus_supersampling
    rng = _rng(seed, SECTION_IDS["periodic"], 0)
    p = StippleParams(lower=0.7, upper=1.3)
    a = TorusStippler(n, pixels=L, supersampling=ss, params=p, seed=1)
    a.init_random(n // 2, rng=rng)
    start = a.xy.copy()
    sums = [a.mass_sum()]
    for _ in range(5):
        a.step(0.7, 1.3)
        sums.append(a.mass_sum())
    shift = np.array([0.37 * L, round(0.61 * L * ss) / ss])
    b = TorusStippler(n, pixels=L, supersampling=ss, params=p, seed=1)
    b.set_points(start + shift)
    for _ in range(5):
        b.step(0.7, 1.3)
    d = np.abs(b.xy - a.wrap(a.xy + shift))
    d = np.minimum(d, L - d)
    same_ids = len(a.ids) == len(b.ids) and bool(np.all(a.ids == b.ids))
    return {"period_mass": a.period_mass,
            "mass_sums": sums, "max_relative_mass_error": float(max(abs(s - a.period_mass) for s in sums)
                                                                 / a.period_mass),
            "shift": shift.tolist(), "translation_max_deviation_px": float(d.max()) if same_ids else None,
            "translation_same_ids": same_ids, "points_after": [len(a.xy), len(b.xy)]}, {}


SECTIONS = (("tone_ramp", "tone ramp (Fig. 6)", section_tone_ramp),
            ("bias", "bias of the hysteresis (3.5)", section_bias),
            ("convergence", "convergence (Figs. 4, 5a)", section_convergence),
            ("hysteresis", "hysteresis width (Fig. 5b)", section_hysteresis),
            ("fig9", "Lloyd baseline (Fig. 9)", section_fig9),
            ("periodic_check", "periodic iteration checks", section_periodic_check),
            ("point_quality", "point-set quality on the torus (Fig. 7)", section_point_quality))


@dataclass
class Analysis:
    results: dict
    arrays: dict = field(default_factory=dict)


def run_analysis(cfg: AnalysisConfig, seed: int = 0, *, progress=None, sections=None) -> Analysis:
    """Run every section (or the named ``sections``); ``progress(msg)`` is told about each."""
    from .warmup import warmup

    warmup()
    t0 = time.perf_counter()
    results = {"seed": int(seed), "config": _jsonable(dataclasses.asdict(cfg)),
               "threads": numba.get_num_threads(), "seconds": {}}
    arrays = {}
    todo = [s for s in SECTIONS if sections is None or s[0] in sections]
    for i, (key, title, fn) in enumerate(todo):
        if progress:
            progress(f"[{i + 1}/{len(todo)}] {title} ...")
        t = time.perf_counter()
        results[key], arrays[key] = fn(cfg, seed)
        results["seconds"][key] = time.perf_counter() - t
        if progress:
            progress(f"[{i + 1}/{len(todo)}] {title}: {results['seconds'][key]:.1f} s")
    results["seconds"]["total"] = time.perf_counter() - t0
    return Analysis(results, arrays)


# ---------------------------------------------------------------------------------------
# report
# ---------------------------------------------------------------------------------------
def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, (np.bool_,)):
        return bool(x)
    return x


def _f(x, nd=4):
    if x is None:
        return "–"
    if isinstance(x, float) and not math.isfinite(x):
        return "–"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    return f"{x:.{nd}f}"


def _g(x, nd=3):
    return "–" if x is None else f"{x:.{nd}g}"


def _nearest_row(rows: dict, a: float):
    keys = [k for k in rows if k != "widening"]
    return min(keys, key=lambda k: abs(float(k) - a)) if keys else None


def _findings(R: dict) -> list[str]:
    """The headline numbers, each against its goal or the paper's claim."""
    out = []
    if "tone_ramp" in R:
        T = R["tone_ramp"]["modes"]
        b, nb, pa = T["balance"], T["no_balance"], T["paper"]
        out.append(f"Tone ramp (goal: every quarter within 0.005): library pipeline max |error| "
                   f"{b['max_abs_error']:.4f} with balancing ({'met' if b['meets_goal'] else 'NOT met'}), "
                   f"{nb['max_abs_error']:.4f} without ({'met' if nb['meets_goal'] else 'NOT met'}); the paper's "
                   f"algorithm alone {pa['max_abs_error']:.4f} (darkest quarter "
                   f"{pa['shares'][3] - R['tone_ramp']['exact_shares'][3]:+.4f}).")
    if "bias" in R:
        B = R["bias"]
        for cname, C in B["cases"].items():
            rows = C["rows"]
            conv = {k: r for k, r in rows.items() if k != "widening" and r["paper"]["converged"] == 1.0}
            pr = [r["paper"]["mass_ratio"]["mean"] for r in conv.values()]
            bal = [r["balance"]["mass_ratio"]["mean"] for r in rows.values()]
            nob = [r["no_balance"]["mass_ratio"]["mean"] for r in rows.values()]
            wid = rows["widening"]
            band = wid["band"]
            a0, a1 = band[1] - band[0], band[3] - band[2]
            k0, k1 = _nearest_row(rows, a0), _nearest_row(rows, a1)
            text = (f"Bias, {cname}: paper's algorithm "
                    + (f"{min(pr):.3f}-{max(pr):.3f} over the fixed bands that converged "
                       f"({', '.join(conv)})" if pr else "did not converge for any fixed band")
                    + f"; widening schedule (a {a0:.2f} -> {a1:.2f}) {wid['paper']['mass_ratio']['mean']:.3f}")
            if k0 and k1:
                text += (f", close to the fixed start band's value (a = {k0}: "
                         f"{rows[k0]['paper']['mass_ratio']['mean']:.3f}) rather than the end band's "
                         f"(a = {k1}: {rows[k1]['paper']['mass_ratio']['mean']:.3f}): the count settles "
                         f"while the band is still narrow")
            text += (f". With balancing {min(bal):.4f}-{max(bal):.4f} (goal 0.98-1.02: "
                     f"{'met' if min(bal) >= 0.98 and max(bal) <= 1.02 else 'NOT met'}); the refine "
                     f"iterations without balancing leave {min(nob):.3f}-{max(nob):.3f}.")
            out.append(text)
    if "convergence" in R:
        C = R["convergence"]["runs"]
        o, ll = C["lbg_one_point"], C["lloyd_random"]
        e10 = o["error_at"].get("10"), ll["error_at"].get("10")
        out.append(f"Convergence: LBG from one point needs {o['iterations_to_lloyd50_error']} iterations to get "
                   f"below the best error of {R['convergence']['iterations']} weighted Lloyd iterations from "
                   f"random points (LBG from the same random points: "
                   f"{C['lbg_random']['iterations_to_lloyd50_error']}); error after 10 iterations "
                   f"{_g(e10[0])} (LBG, one point) vs {_g(e10[1])} (Lloyd, random); final errors "
                   f"{o['final_error']:.3g} (LBG, one point), {C['library_one_point']['final_error']:.3g} "
                   f"(Stippler.run), {ll['final_error']:.3g} (Lloyd, random), "
                   f"{C['lloyd_rejection']['final_error']:.3g} (Lloyd, rejection sampling).")
    if "hysteresis" in R:
        H = R["hysteresis"]["rows"]
        out.append("Hysteresis width (iterations to converge from one point, paper's rule): " + ", ".join(
            f"a = {k}: {r['iterations'] if r['converged'] else 'not within ' + str(r['iterations'])}"
            for k, r in H.items()) + ".")
    if "point_quality" in R:
        Q = R["point_quality"]["methods"]
        out.append("Torus (Fig. 7), delta_min / delta_avg / nu_eff / Omega: " + "; ".join(
            f"{k} {m['summary']['delta_min']['mean']:.3f} / {m['summary']['delta_avg']['mean']:.3f} / "
            f"{m['summary']['nu_eff']['mean']:.3f} / {m['summary']['omega']['mean']:.3f}" for k, m in Q.items())
            + f". Oscillation Omega (regularity): LBG {Q['lbg_paper']['summary']['omega']['mean']:.3f} "
              f"(paper's rule) and {Q['lbg']['summary']['omega']['mean']:.3f} (library) vs converged Lloyd "
              f"{Q['lloyd']['summary']['omega']['mean']:.3f}; the library pipeline's nu_eff "
              f"{Q['lbg']['mean_spectrum']['nu_eff']:.3f} against {Q['lbg_paper']['mean_spectrum']['nu_eff']:.3f} "
              f"for the paper's rule" + (" (the refine and balancing steps, the only difference, add "
                                         "low-frequency power)" if Q['lbg']['mean_spectrum']['nu_eff'] <
                                         Q['lbg_paper']['mean_spectrum']['nu_eff'] else "") + ".")
    if "periodic_check" in R:
        P = R["periodic_check"]
        out.append(f"Periodic iteration: mass conserved to {P['max_relative_mass_error']:.1e} (relative), "
                   f"a shifted start gives the shifted result to {_g(P['translation_max_deviation_px'])} px.")
    return out


def report_markdown(results: dict, *, command: str, plots: list[str] | None,
                    plots_note: str = "") -> str:
    """The Markdown summary of every number in ``results``."""
    R = results
    cfg = R["config"]
    L = []
    add = L.append
    add("# Weighted LBG stippling: the paper's evaluation\n")
    add("Reproduces the measurements of Deussen et al. 2017 (sections 3.3-3.5, Figs. 4-7 and 9) with "
        "this package's kernels. All numbers are in `results.json`; " +
        ("the plots are listed at the end." if plots else "plots were skipped" +
         (f" ({plots_note})." if plots_note else ".")) + "\n")
    add(f"- seed: `{R['seed']}`, mode: {'quick' if cfg['quick'] else 'full'}, "
        f"numba threads: {R['threads']}, total time {R['seconds']['total']:.1f} s")
    add(f"- reproduce: `{command}`")
    add("- dot sizes are constant; a dot of diameter d carries ink pi d^2/4; cell mass = integral of "
        "the darkness over the cell (pixel^2).\n")

    findings = _findings(R)
    if findings:
        add("## Summary\n")
        for f in findings:
            add(f"- {f}")
        add("")

    if "tone_ramp" in R:
        T = R["tone_ramp"]
        add("## 1. Tone ramp (Fig. 6)\n")
        add(f"Quadratic ramp rho(x) = max((x/W)^2, {T['epsilon']}) on {T['width']} x {T['height']} px, "
            f"constant dot diameter {T['dot_size']:.3f} px (total mass / {T['target_points']} dots), "
            f"one random initial point, default schedule; share of all dots' ink whose centre lies in each "
            f"quarter, averaged over {T['runs']} runs. Goal: every quarter within {T['goal']}.\n")
        add("| | Q1 | Q2 | Q3 | Q4 | max abs error | goal met | dots (mean) | iterations |")
        add("|---|---|---|---|---|---|---|---|---|")
        add("| exact (density) | " + " | ".join(_f(v) for v in T["exact_shares"]) + " | | | | |")
        labels = {"balance": "run(), balance", "no_balance": "run(), no balance",
                  "paper": "paper's algorithm"}
        for mode, m in T["modes"].items():
            label = labels.get(mode, mode)
            add(f"| {label} | " + " | ".join(_f(v) for v in m["shares"]) +
                f" | {_f(m['max_abs_error'])} | {'yes' if m['meets_goal'] else 'NO'} | "
                f"{m['points']['mean']:.1f} | {m['iterations']['mean']:.1f} |")
            add(f"| abs error ({label}) | " + " | ".join(_f(v) for v in m["abs_error"]) + " | | | | |")
            add("| std over runs | " + " | ".join(_f(v) for v in m["share_std"]) + " | | | | |")
        add("")
        for mode, m in T["modes"].items():
            add(f"- *{labels.get(mode, mode)}*: {m['pipeline']}; mean mass/ink {m['mass_ratio']['mean']:.4f}, "
                f"per quarter " + ", ".join(f"{v:.3f}" for v in m["quarter_mass_ratio"]))
        add("\nThe per-quarter mean of cell mass / dot ink shows where the tone error comes from: a ratio "
            "below 1 means too many dots for the ink there, above 1 too few. Balancing fixes the total count "
            "(the overall mean), not how the dots are spread over the tones.\n")

    if "bias" in R:
        B = R["bias"]
        add("## 2. Bias of the hysteresis (3.5)\n")
        add(f"Mean over all cells of cell mass / dot ink (`Result.mass_ratio`), averaged over {B['runs']} "
            f"runs from one random point; symmetric band T_l = 1 - a/2, T_u = 1 + a/2 held fixed, at most "
            f"{B['max_iterations']} LBG iterations. *paper's algorithm*: {PIPELINES['paper']} (paper "
            f"reports {B['paper'][0]}-{B['paper'][1]}). *run(), no balance*: {PIPELINES['no_balance']}. "
            f"*run(), balance*: {PIPELINES['balance']}; goal {B['goal'][0]}-{B['goal'][1]}. *widening* is "
            f"the default schedule. With a constant dot size the mean ratio is total mass / (N ink), so a "
            f"ratio above 1 means too few dots (tone under-represented).\n")
        for cname, C in B["cases"].items():
            what = ("the quadratic ramp" if cname == "ramp" else B["image"])
            add(f"**{cname}**: {what}, {C['shape'][1]} x {C['shape'][0]} px, dot {C['size']:.3f} px, "
                f"about {C['target_points']} dots.\n")
            add("| a (band) | paper's algorithm | run(), no balance | run(), balance | dots (paper) | "
                "LBG iterations (paper) | converged (paper) |")
            add("|---|---|---|---|---|---|---|")
            for key, row in C["rows"].items():
                band = row["band"]
                label = (f"{key} [{band[0]:.2f}, {band[1]:.2f}]" if key != "widening" else
                         f"widening [{band[0]:.2f}, {band[1]:.2f}] -> [{band[2]:.2f}, {band[3]:.2f}] "
                         f"over {band[4]}")
                pa, nb, bb = row["paper"], row["no_balance"], row["balance"]
                add(f"| {label} | {pa['mass_ratio']['mean']:.4f} ± {pa['mass_ratio']['std']:.4f} | "
                    f"{nb['mass_ratio']['mean']:.4f} ± {nb['mass_ratio']['std']:.4f} | "
                    f"{bb['mass_ratio']['mean']:.4f} ± {bb['mass_ratio']['std']:.4f} | "
                    f"{pa['points']['mean']:.1f} | {pa['iterations']['mean']:.1f} | "
                    f"{100 * pa['converged']:.0f} % |")
            add("")

    if "convergence" in R:
        C = R["convergence"]
        add("## 3. Convergence (Figs. 4, 5a)\n")
        add(f"{C['image']} at {C['shape'][1]} x {C['shape'][0]} px, dot {C['dot_size']:.3f} px "
            f"(ink {C['ink']:.3f} px^2) for about {C['target_points']} dots, {C['iterations']} iterations. "
            f"*lbg_one_point*, *lbg_random*: the paper's algorithm with the default widening schedule "
            f"{C['schedule'][:2]} -> {C['schedule'][2:4]} until nothing splits or is removed; "
            f"*library_one_point*: `Stippler.run()` (LBG to the library's tolerance, refine iterations, "
            f"balancing, relaxation). After that all continue with relaxation-only iterations. Random starts have "
            f"{C['target_points']} uniform points (the same set for LBG and Lloyd). Error = "
            f"mean(((m - ink)/ink)^2) (relative; `history.error`); the paper's absolute error "
            f"mean((m - ink)^2) is ink^2 = {C['ink'] ** 2:.2f} times it here (both in results.json).\n")
        add("| run | dots start -> end | LBG its (conv.) | err@0 | err@5 | err@10 | err@15 | err@end | "
            "abs err@end (px^4) | its to Lloyd's best |")
        add("|---|---|---|---|---|---|---|---|---|---|")
        for key, r in C["runs"].items():
            e = r["error_at"]
            lbg_its = (f"{r['lbg_iterations']} ({'yes' if r['converged'] else 'no'})"
                       if "lbg_iterations" in r else "–")
            add(f"| {key} | {r['initial_points']} -> {r['final_points']} | {lbg_its} | {_g(e.get('0'))} | "
                f"{_g(e.get('5'))} | {_g(e.get('10'))} | {_g(e.get('15'))} | {_g(r['final_error'])} | "
                f"{_g(r['final_abs_error'])} | {r['iterations_to_lloyd50_error']} |")
        add("\n*its to Lloyd's best*: first iteration whose error is at or below the lowest error weighted "
            "Lloyd from the random start reaches in all iterations.\n")

    if "hysteresis" in R:
        H = R["hysteresis"]
        add("## 4. Hysteresis width (Fig. 5b)\n")
        add(f"{H['image']} at {H['shape'][1]} x {H['shape'][0]} px, dot {H['dot_size']:.3f} px "
            f"(about {H['target_points']} dots), from one random point, at most {H['max_iterations']} "
            f"iterations; a = T_u - T_l.\n")
        add("| a | iterations (paper's rule) | converged | its at library tolerance | final dots | "
            "dots over the last iterations | mass/ink |")
        add("|---|---|---|---|---|---|---|")
        for key, r in H["rows"].items():
            add(f"| {key} | {r['iterations']} | {'yes' if r['converged'] else 'no'} | "
                f"{r['iterations_library_tolerance'] or '–'} | {r['final_points']} | "
                f"{r['tail_range'][0]}-{r['tail_range'][1]} | {r['final_mass_ratio']:.4f} |")
        add("")

    if "fig9" in R:
        F = R["fig9"]
        add("## 5. Weighted Lloyd baseline (Fig. 9)\n")
        add(f"{F['image']} at {F['shape'][1]} x {F['shape'][0]} px, dot {F['dot_size']:.3f} px, about "
            f"{F['target_points']} dots. nn / spacing: nearest-neighbour distance over the local expected "
            f"spacing sqrt(ink / rho).\n")
        add("| set | dots | rel. error | abs error (px^4) | time (s) | nn/spacing min | 5 % | mean |")
        add("|---|---|---|---|---|---|---|---|")
        for key, r in F["sets"].items():
            nn = r["nn_ratio"]
            add(f"| {key} | {r['points']} | {_g(r['error'])} | {_g(r['abs_error'])} | {r['seconds']:.3f} | "
                f"{nn['min']:.3f} | {nn['p5']:.3f} | {nn['mean']:.3f} |")
        add("")

    if "periodic_check" in R:
        P = R["periodic_check"]
        add("## 6. The periodic iteration\n")
        add("Fig. 7's measures assume a torus, but the kernels clip cells to a rectangle. `TorusStippler` "
            "runs the same `cell_stats` on a padded square: the constant density tiled to "
            "[0, L + 2m)^2, the originals shifted by (m, m) plus the wrapped copies (ghosts) of every point "
            "that falls in the padding, m a few dot spacings; only the originals' cells feed the "
            "unchanged LBG decision / split kernels, and positions are wrapped modulo L. Each pass checks "
            "that the originals' masses sum to one period's mass (else the margin doubles, up to a full "
            "3 x 3 tiling, which is always exact).\n")
        add(f"- one period's mass {P['period_mass']:.1f}; sums over 6 passes of an LBG run: max relative "
            f"deviation {P['max_relative_mass_error']:.2e}")
        add(f"- shifting the start by {P['shift']} px (mod L): ids identical: {P['translation_same_ids']}, "
            f"largest deviation of the shifted result after 5 iterations: "
            f"{_g(P['translation_max_deviation_px'])} px")
        if "point_quality" in R:
            Q = R["point_quality"]
            add(f"- over all Fig. 7 runs: max relative mass error {Q['max_mass_error']:.2e}, margin "
                f"widenings {Q['margin_retries']}")
        add("")

    if "point_quality" in R:
        Q = R["point_quality"]
        add("## 7. Point-set quality on the torus (Fig. 7)\n")
        s = Q["lbg_schedule"]
        add(f"Constant density on the periodic {Q['pixels']} x {Q['pixels']} px square "
            f"({Q['supersampling']} scanlines per pixel row), {Q['points']} dots, {Q['realisations']} "
            f"realisations. LBG: {Q['lbg_initial_points']} random initial points, band [{s[0]}, {s[1]}] "
            f"(a = {s[1] - s[0]:.2f}) widening to [{s[2]}, {s[3]}] over {s[4]} iterations; *lbg*: the "
            f"library's pipeline (the steps of `Stippler.run`: converged to its tolerance, refine "
            f"iterations, balancing, 3 relaxation iterations), "
            f"*lbg_paper*: until nothing changes, then 3 relaxation iterations. Lloyd: from white noise "
            f"until the RMS move is below "
            f"{Q['lloyd_tolerance']} spacings or {Q['lloyd_max_iterations']} iterations. Frequencies in "
            f"units of sqrt(N); periodogram up to kmax = {Q['kmax']}; nu_eff and Omega (up to nu = 2.5) per "
            f"realisation (mean ± std) and from the mean spectrum; anisotropy of the mean periodogram "
            f"(white-noise level {Q['white_noise_anisotropy_db']:.1f} dB).\n")
        add("| method | dots | delta_min | delta_avg | nu_eff | Omega | nu_eff (mean spec.) | Omega (mean spec.) "
            "| peak power @ nu | anisotropy dB (mean; nu<=1) | iterations |")
        add("|---|---|---|---|---|---|---|---|---|---|---|")
        for key, m in Q["methods"].items():
            S = m["summary"]
            ms = m["mean_spectrum"]
            its = [r.get("iterations") for r in m["runs"] if r.get("iterations") is not None]
            add(f"| {key} | {S['N']['mean']:.0f} | {S['delta_min']['mean']:.3f} ± {S['delta_min']['std']:.3f} | "
                f"{S['delta_avg']['mean']:.3f} ± {S['delta_avg']['std']:.3f} | "
                f"{S['nu_eff']['mean']:.3f} | {S['omega']['mean']:.3f} | {ms['nu_eff']:.3f} | "
                f"{ms['omega']:.3f} | {ms['peak_power']:.2f} @ {ms['peak_nu']:.2f} | "
                f"{ms['anisotropy_db_mean']:.2f}; {ms['anisotropy_db_low']:.2f} | "
                f"{(sum(its) / len(its)) if its else float('nan'):.1f} |")
        add("")

    add("## Timing\n")
    add("| section | seconds |")
    add("|---|---|")
    for k, v in R["seconds"].items():
        add(f"| {k} | {v:.1f} |")
    add("")
    if plots:
        add("## Plots\n")
        for p in plots:
            add(f"![{p}]({p})")
        add("")
    return "\n".join(L) + "\n"


def write_report(analysis: Analysis, outdir, *, command: str, plots: list[str] | None,
                 plots_note: str = "") -> dict[str, Path]:
    """Write ``report.md``, ``results.json`` and ``periodograms.npz`` atomically."""
    from .io.atomic import atomic_path, write_text

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    res = dict(analysis.results)
    res["command"] = command
    res["plots"] = list(plots or [])
    res["plots_note"] = plots_note
    paths = {"results": outdir / "results.json", "report": outdir / "report.md"}
    write_text(paths["results"], json.dumps(_jsonable(res), indent=1) + "\n")
    write_text(paths["report"], report_markdown(res, command=command, plots=plots, plots_note=plots_note))
    pq = analysis.arrays.get("point_quality") or {}
    if pq.get("periodogram"):
        paths["periodograms"] = outdir / "periodograms.npz"
        with atomic_path(paths["periodograms"]) as tmp:
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, **{f"{k}": v for k, v in pq["periodogram"].items()})
    return paths
