"""Compile (or load from the cache) every kernel on a tiny input before a progress bar starts.

numba keeps the compiled kernels on disk beside their sources (``cache=True``): the first
run of each kind of work compiles them (15-27 s), later runs load them. ``make setup``
compiles them all ahead (``python -m lbganim.warmup``); where that was not done, the
first run says so on a terminal before the pause.
"""
import functools
import sys

import numpy as np

#: the modules whose numba kernels the CLI's first runs compile
KERNEL_MODULES = ("lbganim.kernels.active", "lbganim.kernels.advect", "lbganim.kernels.frame",
                  "lbganim.kernels.lbg", "lbganim.kernels.mandelbrot", "lbganim.kernels.render",
                  "lbganim.kernels.separate", "lbganim.kernels.tour", "lbganim.kernels.voronoi")


def uncached_kernels(modules=KERNEL_MODULES) -> list[str]:
    """The kernels of ``modules`` that numba's disk cache holds no compiled version of for
    their current source (they compile on their first call)."""
    import importlib

    from numba.core.registry import CPUDispatcher

    out = []
    for name in modules:
        try:
            mod = importlib.import_module(name)
        except ImportError:
            continue
        for attr, v in vars(mod).items():
            if isinstance(v, CPUDispatcher) and v.__module__ == name:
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

    announce_compile(("lbganim.kernels.lbg", "lbganim.kernels.voronoi", "lbganim.kernels.render"))
    rho = np.full((8, 8), 0.5, np.float32)
    st = Stippler(rho, StippleParams(size=2.0, max_iterations=3, relax_iterations=1))
    res = st.run()
    raster(res.xy, res.diameter, 8, 8)
    density_tables(rho, st.params, parallel=False)  # an animation's, made on its prefetch thread


def compile_all(folder, command) -> list[str]:
    """Run every kind of work once on tiny inputs in ``folder`` (a still in black and in
    colour with its plotter SVG, a video, a Mandelbrot zoom, a surface remesh where the
    'surface' extra is installed) through ``command`` (the CLI's ``main(argv)``), so that
    each kernel they use is compiled and cached. Returns the kinds that ran."""
    import os

    import imageio.v3 as iio

    f = os.fspath(folder)
    yy, xx = np.mgrid[0:32, 0:40]
    img = np.clip(40 + 5 * xx + 20 * np.sin(yy / 3.0), 0, 255).astype(np.uint8)
    rgb = np.dstack([img, img[:, ::-1], np.roll(img, 7, axis=0)])
    iio.imwrite(os.path.join(f, "g.png"), img)
    iio.imwrite(os.path.join(f, "c.png"), rgb)
    frames = np.stack([np.roll(rgb, 2 * k, axis=1) for k in range(4)])
    iio.imwrite(os.path.join(f, "v.mp4"), frames, fps=25, codec="libx264", macro_block_size=1)
    j = functools.partial(os.path.join, f)
    runs = {
        "image": ["image", j("g.png"), "-o", j("g.out.png"), "-o", j("g.svg"), "--plotter"],
        "colour": ["image", j("c.png"), "-o", j("c.out.png"), "--colors", "cmyk"],
        "video": ["video", j("v.mp4"), "-o", j("v.out.mp4")],
        "mandelbrot": ["mandelbrot", "-o", j("z.mp4"), "--frames", "3", "--resolution", "48x32"],
        "surface": ["surface", "blob.ply", "--points", "200", "-o", j("s.ply")],
    }
    done = []
    for kind, argv in runs.items():
        if command(argv + ["-q"]) == 0:
            done.append(kind)
    return done


def main() -> int:
    """``python -m lbganim.warmup`` (``make setup``): :func:`compile_all` in a temporary folder."""
    import tempfile
    import time

    from .cli import main as command

    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="lbganim-warmup-") as d:
        done = compile_all(d, command)
    print(f"lbganim: kernels compiled and cached for {', '.join(done)} in "
          f"{time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
