"""The paper's evaluation (Deussen et al. 2017, sections 3.3-3.5, Figs. 4-7 and 9), as computations.

Everything here is importable without matplotlib (the plots live in :mod:`lbganim.evaluation.plots`)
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
import time
from dataclasses import dataclass, field

import numba

from .common import AnalysisConfig
from .report import _jsonable
from .convergence import section_convergence, section_fig9, section_hysteresis
from .point_quality import section_periodic_check, section_point_quality
from .tone import section_bias, section_tone_ramp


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
    from ..warmup import warmup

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
