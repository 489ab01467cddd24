"""Convergence: error per iteration (Figs. 4, 5a), hysteresis width (Fig. 5b), the Lloyd
baseline (Fig. 9)."""
from __future__ import annotations

import time

import numpy as np

from ..params import StippleParams
from ..stipple import Stippler, ink
from .common import (AnalysisConfig, dot_size_for, fixed_band, floyd_steinberg, _nn_local,
                     RecordingStippler, rejection_sample, _rng, sample_density, SECTION_IDS, _seed, weighted_lloyd)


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
