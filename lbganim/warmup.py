"""Compile (or load from the cache) every kernel on a tiny input before a progress bar starts.

``python -m lbganim.warmup`` (``make warm``, which ``make setup`` runs) fills numba's on-disk cache
with every family of kernels, in up to two processes at once, so that what runs next (the test
suite's workers, a render's) loads them instead of compiling them. The processes may compile
one function at once: :func:`lbganim.kernels.cache_lock.lock_numba_cache` makes that safe.
"""
import functools
import os
import sys

import numpy as np


@functools.cache
def warmup():
    from .params import StippleParams
    from .render import raster
    from .stipple import Stippler, density_tables

    rho = np.full((8, 8), 0.5, np.float32)
    st = Stippler(rho, StippleParams(size=2.0, max_iterations=3, relax_iterations=1))
    res = st.run()
    raster(res.xy, res.diameter, 8, 8)
    density_tables(rho, st.params, parallel=False)  # an animation's, made on its prefetch thread


def warm_video():
    """The frame loop's kernels (carried dots, active set, tone) on three 32x24 frames of a pan."""
    from .flow import make_flow
    from .params import AnimateParams, DensityParams, StippleParams
    from .video.animate import Animator

    warmup()
    x = np.arange(40, dtype=np.float64)
    frames = [np.tile((127.5 + 100.0 * np.sin((x[t:t + 32] + 0.5) / 3.0)).astype(np.uint8), (24, 1))
              for t in range(3)]
    anim = Animator(StippleParams(size=2.0), DensityParams(), AnimateParams(), make_flow("dis-fast"))
    for t, f in enumerate(frames):
        anim.frame(t, f)


def warm_surface():
    from .surface import mesh as M
    from .surface.pipeline import warmup as surface_warmup
    from .surface.quality import distances_to

    surface_warmup()
    sphere = M.icosphere(1)
    distances_to(sphere.V * 1.1, sphere)


def warm_mandelbrot():
    from .mandelbrot import MandelbrotView, render_density, smooth_counts

    view = MandelbrotView(-0.75, 0.0, 3.0, 16, 12)
    render_density(view)
    smooth_counts(view)


def warm_plotter():
    from .plotter.tour import order, travel

    xy = np.random.default_rng(0).random((40, 2)) * 10.0
    travel(xy, order(xy))


def warm_colour():
    from .colour.separation import ColourParams, coverages

    rgb = np.random.default_rng(0).integers(0, 256, (4, 4, 3), dtype=np.uint8)
    coverages(rgb, ColourParams(palette="#00ffff,#ff00ff,#000000"))


def warm_metrics():
    from .metrics.pointset import nn_distances

    nn_distances(np.random.default_rng(0).random((50, 2)))


def warm_evaluation():
    from .evaluation.common import floyd_steinberg

    floyd_steinberg(np.full((8, 8), 0.5), 10)


# two groups of about the same compile time, with no kernel in both
GROUPS = ((warm_video,), (warm_surface, warm_mandelbrot, warm_plotter, warm_colour, warm_metrics,
                                warm_evaluation))


def _warm_group(i):
    for fn in GROUPS[i]:
        fn()


def main(argv=None):
    """Fill numba's cache with every kernel family, in ``min(2, cores)`` processes."""
    import concurrent.futures
    import multiprocessing

    jobs = min(len(GROUPS), os.cpu_count() or 1)
    if jobs < 2:
        for i in range(len(GROUPS)):
            _warm_group(i)
        return 0
    ctx = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(jobs, mp_context=ctx) as pool:
        for _ in pool.map(_warm_group, range(len(GROUPS))):
            pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
