"""Deep zoom benchmark: the fractal time of one 640x360 frame (supersample 2, the demo's)
at widths 1e-5, 1e-20, 1e-60 and 1e-300 about the Misiurewicz point M(24, 1), with the
iterations computed and skipped by the bilinear approximation; then the same view's
pixel-centre counts as ``--counts-out`` writes them, with the samples redone in
double-double.

Every width is drawn by perturbation (1e-5 too, to compare), after one untimed frame that
compiles the kernels; the reference orbit's time is reported apart. Run with
``python -m lbganim.bench.deep [WIDTH ...]``.
"""
from __future__ import annotations

import sys
import time

WIDTHS = ("1e-5", "1e-20", "1e-60", "1e-300")


def run(widths=WIDTHS, resolution=(640, 360), supersample=2) -> list[dict]:
    import numba

    from ..mandelbrot import ESCAPE_RADIUS
    from ..mandelbrot.deep import DeepView, deep_counts
    from ..mandelbrot.frame import DARKNESS_EPSILON
    from ..mandelbrot.places import MISIUREWICZ_24_1 as MIS
    from ..mandelbrot.reference import precision_bits, reference_orbit
    from ..mandelbrot.zoom import frame_budget
    from ..params import MandelbrotParams

    w, h = resolution
    print(f"deep zoom benchmark: {w}x{h}, supersample {supersample}, numba threads "
          f"{numba.get_num_threads()}")
    b2 = ESCAPE_RADIUS ** 2
    rows = []
    warm = DeepView(MIS, "1e-30", 16, 9)
    ref = reference_orbit(MIS, prec=precision_bits(warm.log2_step), max_iter=3000, bailout2=b2)
    deep_counts(warm, ref, max_iter=3000, supersample=supersample, bailout2=b2)  # compile
    from ..mandelbrot import MandelbrotView, render_density

    base = MandelbrotView(float(MIS[0]), float(MIS[1]), 1e-5, w, h)
    budget = frame_budget(MandelbrotParams(center=MIS, start_width="1e-5", frames=1), 0)
    render_density(MandelbrotView(float(MIS[0]), float(MIS[1]), 1e-5, 16, 9), max_iter=budget)
    t0 = time.perf_counter()
    render_density(base, supersample=supersample, max_iter=budget)
    print(f"float64 kernel at width 1e-5 (the baseline): {time.perf_counter() - t0:.2f} s")
    for width in widths:
        view = DeepView(MIS, width, w, h)
        mp = MandelbrotParams(center=MIS, start_width=width, frames=1)
        max_iter = frame_budget(mp, 0)
        t0 = time.perf_counter()
        ref = reference_orbit(MIS, prec=precision_bits(view.log2_step), max_iter=max_iter,
                              bailout2=b2)
        t1 = time.perf_counter()
        c1 = time.process_time()
        mu, _, (done, skipped, _) = deep_counts(view, ref, max_iter=max_iter,
                                                supersample=supersample, bailout2=b2, redo=False)
        t2 = time.perf_counter()
        c2 = time.process_time()
        # the pixel centres with the double-double redo, as --counts-out writes them
        _, _, (_, _, redone) = deep_counts(view, ref, max_iter=max_iter, bailout2=b2)
        c3 = time.process_time()
        # the frame as the zoom's darkness takes it (looser skips)
        _, _, (d_done, d_skipped, _) = deep_counts(view, ref, max_iter=max_iter,
                                                   supersample=supersample, bailout2=b2,
                                                   redo=False, epsilon=DARKNESS_EPSILON)
        c4 = time.process_time()
        esc = mu[mu >= 0]
        row = dict(width=width, max_iter=max_iter, reference_s=t1 - t0, frame_s=t2 - t1,
                   frame_cpu_s=c2 - c1, redone=redone, counts_cpu_s=c3 - c2,
                   darkness_cpu_s=c4 - c3,
                   darkness_share_skipped=d_skipped / max(d_done + d_skipped, 1),
                   computed=done, skipped=skipped, share_skipped=skipped / max(done + skipped, 1),
                   mean_count=float(esc.mean()) if esc.size else float("nan"),
                   inside=float((mu < 0).mean()))
        rows.append(row)
        print(f"width {width:>7}: budget {max_iter:6d}, reference {row['reference_s']:6.2f} s, "
              f"frame {row['frame_s']:6.2f} s ({row['frame_cpu_s']:.2f} s CPU), iterations "
              f"{done + skipped:.3e} ({row['share_skipped']:.1%} skipped), mean count "
              f"{row['mean_count']:.0f}, inside {row['inside']:.1%}; pixel-centre counts "
              f"{row['counts_cpu_s']:.2f} s CPU, {redone} redone in double-double; the frame "
              f"for its darkness {row['darkness_cpu_s']:.2f} s CPU "
              f"({row['darkness_share_skipped']:.1%} skipped)")
    return rows


if __name__ == "__main__":
    run(tuple(sys.argv[1:]) or WIDTHS)
