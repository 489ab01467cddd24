"""What every section of the evaluation shares: its configuration and seeds, the test
densities, the initial point sets, the error-recording stippler and the pipelines compared."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..errors import LbganimError
from ..kernels import voronoi as V
from ..kernels._jit import jit
from ..params import DensityParams, StippleParams
from ..stipple import Stippler, ink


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

    from .. import density as D
    from ..io.image import sample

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
    "balance": "Stippler.run(): from the starting set (the dither start by default), LBG (converged to "
               "the params' tolerance), refine iterations at the narrow band, balancing, relaxation "
               "(the library's default)",
    "no_balance": "Stippler.run() with balance=False: LBG, refine iterations, relaxation",
    "paper": "the paper's algorithm: from one random point, LBG until nothing splits or is removed, "
             "then the relaxation iterations (no refine, no balancing)",
}


def _run_pipeline(rho, params: StippleParams, mode: str):
    """(Result, LBG iterations of the first phase or None) of one pipeline of PIPELINES:
    the paper's from one random point, the library's from the params' starting set."""
    st = Stippler(rho, params.replace(balance=(mode == "balance")))
    if mode == "paper" or params.start_set == "point":
        st.init_random(1)
    if mode == "paper":
        its, _ = paper_lbg(st)
        return st.result(), its
    return st.run(), None


def _nn_local(xy, rho, size) -> dict:
    """Nearest-neighbour distance over the local expected spacing sqrt(ink / rho(x)):
    min / mean / 5th percentile (a density-adapted delta_min / delta_avg, borders included)."""
    from ..metrics.pointset import nn_distances

    h, w = rho.shape
    scale = max(w, h)
    nn = nn_distances(xy / scale, periodic=False) * scale
    r = rho[np.clip(xy[:, 1].astype(np.int64), 0, h - 1), np.clip(xy[:, 0].astype(np.int64), 0, w - 1)]
    ref = np.sqrt(float(ink(np.array([size]))[0]) / np.maximum(r, 1e-6))
    q = nn / ref
    return {"min": float(q.min()), "p5": float(np.percentile(q, 5)), "mean": float(q.mean())}
