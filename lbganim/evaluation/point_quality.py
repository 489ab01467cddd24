"""Point-set quality on the torus (Fig. 7) and the checks of the periodic iteration."""
from __future__ import annotations

import math
import time

import numpy as np

from ..params import StippleParams
from ..stipple.torus import TorusStippler
from .common import AnalysisConfig, SECTION_IDS, _rng, _seed, _stats_of


def section_point_quality(cfg: AnalysisConfig, seed: int) -> tuple[dict, dict]:
    """Fig. 7: spectral and spatial measures on the torus for LBG, Lloyd and white noise."""
    from ..metrics import pointset as M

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
