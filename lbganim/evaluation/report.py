"""The report: headline findings and the Markdown summary of every number, and the files."""
from __future__ import annotations

from typing import TYPE_CHECKING

import json
import math
from pathlib import Path

import numpy as np

from .common import PIPELINES

if TYPE_CHECKING:
    from . import Analysis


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


def _md_tone_ramp(R: dict, add) -> None:
    """The tone ramp section."""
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


def _md_bias(R: dict, add) -> None:
    """The bias of the hysteresis section."""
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


def _md_convergence(R: dict, add) -> None:
    """The convergence section."""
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


def _md_hysteresis(R: dict, add) -> None:
    """The hysteresis width section."""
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


def _md_fig9(R: dict, add) -> None:
    """The weighted Lloyd baseline section."""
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


def _md_periodic_check(R: dict, add) -> None:
    """The periodic iteration checks section."""
    P = R["periodic_check"]
    add("## 6. The periodic iteration\n")
    add("Fig. 7's measures assume a torus, but the kernels clip cells to a rectangle. `TorusStippler` "
        "runs the same `cell_stats_cached` on a padded square: the constant density tiled to "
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


def _md_point_quality(R: dict, add) -> None:
    """The point-set quality section."""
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


#: the report's sections in order, each written from its results when they are there
_SECTIONS_MD = (("tone_ramp", _md_tone_ramp),
                ("bias", _md_bias),
                ("convergence", _md_convergence),
                ("hysteresis", _md_hysteresis),
                ("fig9", _md_fig9),
                ("periodic_check", _md_periodic_check),
                ("point_quality", _md_point_quality))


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

    for key, write in _SECTIONS_MD:
        if key in R:
            write(R, add)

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
    from ..io.atomic import atomic_path, write_text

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
