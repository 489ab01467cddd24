"""Tone: the quadratic ramp's ink per quarter (Fig. 6) and the bias of the hysteresis (3.5)."""
from __future__ import annotations

import math

import numpy as np

from ..params import StippleParams
from .common import (AnalysisConfig, dot_size_for, fixed_band, ink_shares, PIPELINES,
                     quadratic_ramp, ramp_quarter_shares, _run_pipeline, sample_density, SECTION_IDS, _seed,
                     _stats_of)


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
    """Mean mass ratio over ``runs`` runs, for every pipeline (the paper's from one random
    point, the library's from the params' starting set).

    The runs of one index share a seed; from one point all pipelines start with the same
    LBG phase.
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
