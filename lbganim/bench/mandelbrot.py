"""Mandelbrot zoom benchmark: per-frame time of fractal rendering and of stippling.

1280x720 frames, about 20k dots, 4 LBG iterations per frame, the analytic zoom flow.
Frame 0 (converged from one point) is reported apart; the rate is over the others.
"""
from __future__ import annotations

import math
import time

import numpy as np

TARGET_FPS = 8.0  # the video issue's stippling budget
DOTS = 20_000


def run(quick: bool = False) -> None:
    import numba

    from .. import params as P
    from ..mandelbrot.source import zoom_animator, zoom_darkness, zoom_frames as frames
    from ..params import AnimateParams, MandelbrotParams
    from ..warmup import warmup

    n = 6 if quick else 16
    print("\nlbganim mandelbrot benchmark (1280x720, supersample 2, zoom 1.03 per frame, "
          "4 LBG iterations per frame)")
    print(f"numba threads: {numba.get_num_threads()}")
    warmup()
    mp = MandelbrotParams(resolution="1280x720", frames=n, zoom=1.03, start_width=0.02)
    w, h = mp.size()
    gen = frames(mp)
    t0 = time.perf_counter()
    k, rho = next(gen)
    grey = zoom_darkness(rho)[1]
    t_fractal0 = time.perf_counter() - t0
    dot = math.sqrt(4.0 * float(rho.sum(dtype=np.float64)) / (math.pi * DOTS))
    anim = zoom_animator(mp, P.StippleParams(size=dot), AnimateParams())
    t0 = time.perf_counter()
    fr = anim.frame(k, rho=rho, grey_u8=grey)
    t_first = time.perf_counter() - t0
    print(f"dot size {dot:.2f} px; frame 0: fractal {t_fractal0 * 1e3:.0f} ms, converged from one "
          f"point in {t_first:.2f} s to {len(fr.result)} dots")
    fractal, stipple, dots = [], [], []
    while True:
        t0 = time.perf_counter()
        try:
            k, rho = next(gen)
            grey = zoom_darkness(rho)[1]
        except StopIteration:
            break
        t1 = time.perf_counter()
        fr = anim.frame(k, rho=rho, grey_u8=grey)
        t2 = time.perf_counter()
        fractal.append(t1 - t0)
        stipple.append(t2 - t1)
        dots.append(len(fr.result))
    f_ms, s_ms = 1e3 * np.median(fractal), 1e3 * np.median(stipple)
    print(f"{'stage':<22}{'median ms/frame':>16}{'min':>8}{'max':>8}")
    for name, v in (("fractal (density)", fractal), ("stippling", stipple)):
        print(f"{name:<22}{1e3 * np.median(v):16.1f}{1e3 * min(v):8.1f}{1e3 * max(v):8.1f}")
    total = f_ms + s_ms
    print(f"frames 1-{n - 1}: {np.mean(dots):.0f} dots, {1e3 / total:.1f} frames/s overall, "
          f"stippling alone {1e3 / s_ms:.1f} frames/s ({'meets' if 1e3 / s_ms >= TARGET_FPS else 'misses'} "
          f"the {TARGET_FPS:g} frames/s budget), fractal share {f_ms / total:.0%}")


if __name__ == "__main__":  # pragma: no cover
    run()
