"""Compile (or load from the cache) every kernel on a tiny input before a progress bar starts.

numba keeps the compiled kernels on disk beside their sources (``cache=True``): the first
run of each kind of work compiles them (15-30 s), later runs load them.
``python -m lbganim.warmup`` (``make warm``, which ``make setup`` runs) fills that cache
with every family of kernels, in up to two processes at once, so that what runs next (the
test suite's workers, a render's) loads them instead of compiling them; the processes may
compile one function at once: :func:`lbganim.kernels.cache_lock.lock_numba_cache` makes
that safe. Where it was not done, the first run says so on a terminal before the pause.
"""
import functools
import os
import sys

import numpy as np

#: every module of numba kernels (``make warm`` compiles them all; a test checks the list)
KERNEL_MODULES = ("lbganim.kernels.active", "lbganim.kernels.advect", "lbganim.kernels.cache_lock",
                  "lbganim.kernels.dither",
                  "lbganim.kernels.frame", "lbganim.kernels.lbg", "lbganim.kernels.line",
                  "lbganim.kernels.mandelbrot", "lbganim.kernels.perturbation",
                  "lbganim.kernels.perturbation_dd",
                  "lbganim.kernels.render", "lbganim.kernels.separate", "lbganim.kernels.shapes",
                  "lbganim.kernels.tour", "lbganim.kernels.voronoi")


def uncached_kernels(modules=KERNEL_MODULES) -> list[str]:
    """The kernels of ``modules`` that numba's disk cache holds no compiled version of for
    their current source (they compile on their first call). Only the kernels called from
    Python count: a private helper (``_name``) is compiled into its callers and never has a
    cache entry of its own."""
    import importlib

    from numba.core.registry import CPUDispatcher

    out = []
    for name in modules:
        try:
            mod = importlib.import_module(name)
        except ImportError:
            continue
        for attr, v in vars(mod).items():
            if isinstance(v, CPUDispatcher) and v.__module__ == name and not attr.startswith("_"):
                try:
                    empty = not v._cache._cache_file._load_index()  # {} when missing or stale
                except Exception:  # numba internals differ: say nothing
                    empty = False
                if empty:
                    out.append(f"{name}.{attr}")
    return out


def announce_compile(modules=KERNEL_MODULES, stream=None) -> bool:
    """On a terminal, one line before kernels are compiled: the pause is explained.
    Returns whether any kernel of ``modules`` will compile."""
    stream = stream or sys.stderr
    todo = uncached_kernels(modules)
    if todo and getattr(stream, "isatty", lambda: False)():
        print("lbganim: compiling kernels, first run only (15-30 s; 'make setup' does it ahead)",
              file=stream, flush=True)
    return bool(todo)


@functools.cache
def warmup():
    from .params import StippleParams
    from .render import raster
    from .stipple import Stippler, density_tables

    announce_compile(("lbganim.kernels.dither", "lbganim.kernels.lbg", "lbganim.kernels.voronoi",
                      "lbganim.kernels.render"))
    rho = np.full((8, 8), 0.5, np.float32)
    st = Stippler(rho, StippleParams(size=2.0, max_iterations=3, relax_iterations=1))
    res = st.run()
    raster(res.xy, res.diameter, 8, 8)
    raster(res.xy, res.diameter, 8, 8, serial=True)  # a video's frames, drawn on its encoder thread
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


def warm_styles():
    """The drawing styles' kernels: exact-area shapes, the line's 2-opt and insertion."""
    from .params import RenderParams
    from .render import raster
    from .styles import make

    rng = np.random.default_rng(0)
    xy = rng.random((30, 2)) * 16.0
    d = np.full(30, 2.0)
    ids = np.arange(30, dtype=np.int64)
    for style in ("dashes", "star", "line"):
        st = make(RenderParams(style=style))
        raster(xy, d, 16, 16, style=st, ids=ids)
        raster(xy[2:] + 0.3, d[2:], 16, 16, style=st, ids=ids[2:])  # the line's repair


def warm_deep():
    """The perturbation kernels, on one 16x9 view 1e-20 wide (where the 'deep' extra is installed)."""
    from .mandelbrot.source import zoom_frames
    from .params import MandelbrotParams

    import importlib.util

    if importlib.util.find_spec("mpmath") is None:
        return
    mp = MandelbrotParams(start_width="1e-20", frames=1, resolution="16x9", supersample=1)
    for _ in zoom_frames(mp):
        pass
    from .kernels.perturbation_dd import dd_samples, empty_index

    ref = np.zeros(2)
    dd_samples(empty_index(), empty_index(), 0.5, -60, 8.0, 4.5, 1.0, ref, ref, ref, ref, 1,
               10, 65536.0, np.zeros((9, 16)))


# two groups of about the same compile time, with no kernel in both
GROUPS = ((warm_video, warm_styles), (warm_surface, warm_mandelbrot, warm_deep, warm_plotter,
                                      warm_colour, warm_metrics, warm_evaluation))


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
