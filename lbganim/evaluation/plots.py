"""Plots of :mod:`lbganim.evaluation` results (matplotlib, the optional extra ``plots``).

Importing this module imports matplotlib with the non-interactive Agg backend; callers
that must work without matplotlib import it lazily and catch ``ImportError``.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..io.atomic import atomic_path  # noqa: E402

COLORS = {"lbg": "C0", "lbg_paper": "C2", "lloyd": "C1", "white": "0.5",
          "balance": "C0", "no_balance": "C2", "paper": "C3",
          "lbg_one_point": "C0", "lbg_random": "C2", "library_one_point": "k", "lloyd_random": "C1",
          "lloyd_rejection": "C3", "lloyd_floyd_steinberg": "C4"}
LABELS = {"lbg": "LBG (library)", "lbg_paper": "LBG (paper's rule)", "lloyd": "Lloyd (converged)",
          "white": "white noise",
          "balance": "run(), balance", "no_balance": "run(), no balance", "paper": "paper's algorithm",
          "lbg_one_point": "LBG from one point", "lbg_random": "LBG from random points",
          "library_one_point": "Stippler.run() from one point",
          "lloyd_random": "weighted Lloyd from random points",
          "lloyd_rejection": "weighted Lloyd from rejection sampling",
          "lloyd_floyd_steinberg": "weighted Lloyd from Floyd-Steinberg",
          "floyd_steinberg": "Floyd-Steinberg", "floyd_steinberg_lloyd": "FS + 10 Lloyd steps"}


def _save(fig, outdir: Path, name: str) -> str:
    with atomic_path(outdir / name) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return name


def _stipple_image(xy, diameter, width, height, *, dot_scale=1.0, scale=1.0):
    from ..render import raster

    return raster(np.asarray(xy), np.broadcast_to(np.asarray(diameter, float), (len(xy),)), width, height,
                  scale=scale, dot_scale=dot_scale)


def plot_tone_ramp(res: dict, arr: dict, outdir: Path) -> str:
    fig = plt.figure(figsize=(11, 6.4))
    gs = fig.add_gridspec(2, 2, height_ratios=[1, 2.2], width_ratios=[1.4, 1])
    ax0 = fig.add_subplot(gs[0, :])
    h, w = arr["rho_shape"]
    ex = arr["balance"]
    img = _stipple_image(ex["example_xy"], ex["example_d"], w, h, dot_scale=0.7, scale=1.5)
    ax0.imshow(img, cmap="gray", vmin=0, vmax=255, extent=(0, w, h, 0), interpolation="antialiased")
    for k in range(1, 4):
        ax0.axvline(k * w / 4, color="C3", lw=0.8, ls="--")
    ax0.set_title(f"quadratic ramp, one run of Stippler.run(): {len(ex['example_xy'])} dots (drawn at 70 %)",
                  fontsize=10)
    ax0.set_xticks([]); ax0.set_yticks([])
    ax = fig.add_subplot(gs[1, 0])
    axe = fig.add_subplot(gs[1, 1])
    x = np.arange(4)
    modes = list(res["modes"])
    wbar = 0.8 / (len(modes) + 1)
    ax.bar(x, arr["exact"], wbar, color="0.6", label="exact share of the density")
    runs = res["runs"]
    for j, mode in enumerate(modes, start=1):
        m = res["modes"][mode]
        col = COLORS.get(mode, f"C{j + 1}")
        se = np.asarray(m["share_std"]) / np.sqrt(max(runs, 1))
        ax.bar(x + j * wbar, m["shares"], wbar, yerr=se, capsize=2, color=col,
               label=f"{LABELS.get(mode, mode)} (max |err| {m['max_abs_error']:.4f})")
        d = np.asarray(m["shares"]) - np.asarray(arr["exact"])
        axe.errorbar(x + (j - 0.5 * (len(modes) + 1)) * 0.12, d, yerr=se, fmt="o", color=col, capsize=3,
                     label=LABELS.get(mode, mode))
    ax.set_xticks(x + 0.5 * len(modes) * wbar, [f"Q{k + 1}" for k in range(4)])
    ax.set_ylabel("share of all ink")
    ax.set_ylim(0, max(arr["exact"]) * 1.2)
    ax.set_title(f"ink per quarter, mean of {runs} runs", fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    goal = res.get("goal", 0.005)
    axe.axhspan(-goal, goal, color="C2", alpha=0.15, label=f"goal ±{goal}")
    axe.axhline(0, color="k", lw=0.6)
    axe.set_xticks(x, [f"Q{k + 1}" for k in range(4)])
    axe.set_ylabel("share - exact share")
    axe.set_title("signed error per quarter (± standard error)", fontsize=10)
    axe.legend(fontsize=7)
    axe.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, outdir, "tone_ramp.png")


def plot_bias(res: dict, outdir: Path) -> str:
    cases = res["cases"]
    fig, axes = plt.subplots(1, len(cases), figsize=(5.2 * len(cases), 4.9), squeeze=False)
    for ax, (cname, C) in zip(axes[0], cases.items()):
        rows = {k: v for k, v in C["rows"].items() if k != "widening"}
        a = np.array([v["a"] for v in rows.values()])
        ax.axhspan(*res["goal"], color="C2", alpha=0.15, label="goal 0.98-1.02")
        ax.axhspan(*res["paper"], color="C3", alpha=0.10, label="paper 1.02-1.06")
        for mode, marker in (("paper", "o"), ("no_balance", "^"), ("balance", "s")):
            m = np.array([v[mode]["mass_ratio"]["mean"] for v in rows.values()])
            s = np.array([v[mode]["mass_ratio"]["std"] for v in rows.values()])
            ax.errorbar(a, m, yerr=s, marker=marker, color=COLORS[mode], capsize=3,
                        label=f"fixed band, {LABELS[mode]}")
            wv = C["rows"]["widening"][mode]["mass_ratio"]["mean"]
            ax.axhline(wv, color=COLORS[mode], ls=":", lw=1.2, label=f"widening schedule, {LABELS[mode]}")
        conv = np.array([v["paper"]["converged"] for v in rows.values()])
        pm = np.array([v["paper"]["mass_ratio"]["mean"] for v in rows.values()])
        for ai, cv, y in zip(a, conv, pm):
            if cv < 1:
                ax.annotate(f"{100 * cv:.0f} % converged", (ai, y), xytext=(6, 4), textcoords="offset points",
                            ha="left", fontsize=7, color=COLORS["paper"])
        ax.set_xlabel("hysteresis width a  (T_l = 1 - a/2, T_u = 1 + a/2)")
        ax.set_ylabel("mean cell mass / dot ink")
        ax.set_title(f"{cname}: ~{C['target_points']} dots", fontsize=10)
        ax.grid(alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=7)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    return _save(fig, outdir, "bias.png")


def plot_convergence(res: dict, outdir: Path) -> str:
    curves = res["curves"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.3))
    for key, c in curves.items():
        it = np.arange(len(c["error"]))
        kw = dict(color=COLORS.get(key), label=LABELS.get(key, key), lw=1.5)
        axes[0].semilogy(it, c["error"], **kw)
        axes[1].semilogy(it, c["abs_error"], **kw)
        axes[2].semilogy(it, c["points"], **kw)
        r = res["runs"][key]
        if "lbg_iterations" in r and r["converged"]:
            k = r["lbg_iterations"]
            axes[0].plot([k], [c["error"][k]], "o", color=COLORS.get(key), ms=5)
    axes[0].set_title("relative error mean(((m - ink)/ink)^2)", fontsize=10)
    axes[1].set_title("paper's error mean((m - ink)^2)  [px^4]", fontsize=10)
    axes[2].set_title("number of points", fontsize=10)
    axes[2].axhline(res["target_points"], color="k", lw=0.6, ls="--")
    for ax in axes:
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=7)
    fig.suptitle(f"convergence on {res['image']} ({res['shape'][1]} x {res['shape'][0]} px, "
                 f"~{res['target_points']} dots; dot = LBG converged)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return _save(fig, outdir, "convergence.png")


def plot_hysteresis(res: dict, outdir: Path) -> str:
    rows = res["rows"]
    fig, (ax0, axz, ax1) = plt.subplots(1, 3, figsize=(15, 4.3), gridspec_kw={"width_ratios": [1.4, 1.4, 1]})
    cmap = plt.get_cmap("viridis")
    fixed = [k for k in rows if k != "widening"]
    target = res["target_points"]
    for i, key in enumerate(fixed + ["widening"]):
        r = rows[key]
        col = "k" if key == "widening" else cmap(i / max(len(fixed) - 1, 1))
        label = (f"a = {key}" if key != "widening" else "widening schedule") + \
            (f" ({r['iterations']} its)" if r["converged"] else " (not converged)")
        for ax in (ax0, axz):
            ax.plot(np.arange(len(r["points"])), r["points"], color=col, lw=1.3,
                    ls="--" if key == "widening" else "-", label=label)
    for ax in (ax0, axz):
        ax.axhline(target, color="0.5", lw=0.6, ls=":")
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3, which="both")
    ax0.set_yscale("log")
    ax0.set_ylabel("number of points")
    ax0.set_title("points per iteration from one point (Fig. 5b)", fontsize=10)
    ax0.legend(fontsize=7)
    axz.set_ylim(0.75 * target, 1.1 * target)
    axz.set_title("the same, linear, near the final count", fontsize=10)
    a = np.array([float(k) for k in fixed])
    its = np.array([rows[k]["iterations"] for k in fixed])
    conv = np.array([rows[k]["converged"] for k in fixed])
    width = 0.6 * (np.min(np.diff(a)) if len(a) > 1 else 0.2)
    ax1.bar(a, its, width=width, color=["C0" if c else "C3" for c in conv])
    for ai, v, c in zip(a, its, conv):
        ax1.text(ai, v, f"{v}" + ("" if c else "\n(limit)"), ha="center", va="bottom", fontsize=7)
    ax1.set_xlabel("hysteresis width a")
    ax1.set_ylabel("iterations to converge")
    ax1.set_title("iterations until nothing splits or is removed", fontsize=10)
    ax1.set_ylim(0, max(its.max(), 1) * 1.25)
    fig.tight_layout()
    return _save(fig, outdir, "hysteresis.png")


def plot_periodograms(res: dict, arr: dict, outdir: Path) -> str:
    P = arr["periodogram"]
    fig, axes = plt.subplots(1, len(P), figsize=(4.2 * len(P), 4.2))
    kmax = res["kmax"]
    for ax, (key, img) in zip(axes, P.items()):
        n = res["methods"][key]["summary"]["N"]["mean"]
        e = kmax / np.sqrt(n)
        ax.imshow(np.clip(img, 0, 3), cmap="gray", vmin=0, vmax=3, origin="lower", extent=(-e, e, -e, e))
        ax.set_title(f"{LABELS[key]}: mean periodogram", fontsize=10)
        ax.set_xlabel("kx / sqrt(N)")
    axes[0].set_ylabel("ky / sqrt(N)")
    fig.suptitle(f"{res['realisations']} realisations, ~{res['points']} points, power clipped at 3", fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    return _save(fig, outdir, "periodograms.png")


def plot_spectra(res: dict, arr: dict, outdir: Path) -> str:
    fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for key in arr["radial"]:
        nu, p = arr["radial"][key]
        ax0.plot(nu, p, color=COLORS[key], label=LABELS[key], lw=1.3)
        nu, a = arr["anisotropy"][key]
        ax1.plot(nu, a, color=COLORS[key], label=LABELS[key], lw=1.0)
    ax0.axhline(1.0, color="k", lw=0.5, ls=":")
    ax0.axhline(0.1, color="C3", lw=0.5, ls=":", label="nu_eff threshold 0.1")
    ax0.set_ylabel("radial power")
    ax0.set_title("radially averaged power spectrum of the mean periodogram", fontsize=10)
    ax0.legend(fontsize=8)
    ax1.axhline(res["white_noise_anisotropy_db"], color="k", lw=0.6, ls="--",
                label=f"white-noise level {res['white_noise_anisotropy_db']:.1f} dB")
    ax1.set_ylabel("anisotropy [dB]")
    ax1.set_xlabel("frequency / sqrt(N)")
    ax1.legend(fontsize=8)
    for ax in (ax0, ax1):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, outdir, "spectra.png")


def plot_point_sets(res: dict, arr: dict, outdir: Path) -> str:
    ex = arr["examples"]
    fig, axes = plt.subplots(1, len(ex), figsize=(4.2 * len(ex), 4.5))
    for ax, (key, xy) in zip(axes, ex.items()):
        # a quarter of the torus, so single points stay visible
        sel = (xy[:, 0] < 0.5) & (xy[:, 1] < 0.5)
        ax.scatter(xy[sel, 0], xy[sel, 1], s=9, c="k", linewidths=0)
        ax.set_xlim(0, 0.5); ax.set_ylim(0, 0.5)
        ax.set_aspect("equal")
        ax.set_xticks([]); ax.set_yticks([])
        s = res["methods"][key]["summary"]
        ax.set_title(f"{LABELS[key]} ({len(xy)} pts)\ndelta_min {s['delta_min']['mean']:.3f}, "
                     f"delta_avg {s['delta_avg']['mean']:.3f}", fontsize=9)
    fig.suptitle("example point sets on the torus (one quarter shown)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    return _save(fig, outdir, "point_sets.png")


def plot_fig9(res: dict, arr: dict, outdir: Path) -> str:
    sets = arr["sets"]
    h, w = arr["shape"]
    fig, axes = plt.subplots(1, len(sets), figsize=(4.3 * len(sets), 4.3 * h / w + 0.6))
    for ax, (key, xy) in zip(axes, sets.items()):
        img = _stipple_image(xy, arr["size"], w, h, dot_scale=0.6, scale=2.0)
        ax.imshow(img, cmap="gray", vmin=0, vmax=255, interpolation="antialiased")
        r = res["sets"][key]
        ax.set_title(f"{LABELS[key]}: {r['points']} dots\nrel. error {r['error']:.3g}", fontsize=9)
        ax.set_xticks([]); ax.set_yticks([])
    fig.tight_layout()
    return _save(fig, outdir, "fig9_lloyd_baseline.png")


def make_plots(analysis, outdir) -> list[str]:
    """Write every plot the analysis has data for into ``outdir``; returns the file names."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    R, A = analysis.results, analysis.arrays
    names = []
    if "tone_ramp" in R:
        names.append(plot_tone_ramp(R["tone_ramp"], A["tone_ramp"], outdir))
    if "bias" in R:
        names.append(plot_bias(R["bias"], outdir))
    if "convergence" in R:
        names.append(plot_convergence(R["convergence"], outdir))
    if "hysteresis" in R:
        names.append(plot_hysteresis(R["hysteresis"], outdir))
    if "fig9" in R:
        names.append(plot_fig9(R["fig9"], A["fig9"], outdir))
    if "point_quality" in R:
        names.append(plot_point_sets(R["point_quality"], A["point_quality"], outdir))
        names.append(plot_periodograms(R["point_quality"], A["point_quality"], outdir))
        names.append(plot_spectra(R["point_quality"], A["point_quality"], outdir))
    return names
