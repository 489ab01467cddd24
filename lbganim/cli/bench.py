"""``lbganim bench``: time the stippler (one iteration, a full run, scaling, first call)."""
from __future__ import annotations

from . import _common as C

PARTS = ("still", "video", "mandelbrot", "plotter", "surface", "dask", "styles")


def add_parser(sub):
    p = sub.add_parser(
        "bench", help="benchmark the stippler",
        description="Still images: one LBG iteration at 1200x1000 with ~15k points, a 512x512 "
                    "photograph to convergence with ~20k dots, one iteration at four sizes, and the "
                    "first iteration of a fresh process with and without numba's cache. Video: "
                    "1280x720 with camera motion, 1280x720 with a static camera and 1920x1080: the "
                    "time per stage, the share of cells recomputed per frame and the frames/s of a "
                    "whole `lbganim video` process. Mandelbrot: fractal and "
                    "stippling time per 1280x720 frame. Plotter: pen order of 20k and 200k dots "
                    "against vpype's linesort (when vpype is installed) and CMYK stippling of a "
                    "512x512 picture. Surface: a mesh remeshed to 4750 vertices with the paper's "
                    "Table 1 (LBGANIM_BENCH_MESH=mesh.ply for a real scan). Dask: a 6-shot clip "
                    "sequential vs --workers 2 vs all cores. Styles: drawing time, SVG size and tone "
                    "error of each drawing style on a 20k-dot photograph, the line's edge keep rate. Prints plain-text tables of medians.",
        formatter_class=C.HelpFormatter)
    p.add_argument("--quick", action="store_true",
                   help="fewer repeats and no 2048x2048 size (about a third of the time)")
    p.add_argument("--threads", type=int, default=None, metavar="N",
                   help="numba threads (default: numba's default, one per core)")
    p.add_argument("--no-first-call", dest="first_call", action="store_false",
                   help="skip the fresh-process compile / cache-load measurement")
    p.add_argument("--only", choices=PARTS, action="append",
                   help="run only these parts (repeatable; default: all)")
    p.set_defaults(run=run)


def run(args) -> int:
    parts = args.only or list(PARTS)
    if "still" in parts:
        from ..bench import still

        still.run(quick=args.quick, threads=args.threads, first_call=args.first_call)
    if "video" in parts:
        from ..bench import video

        video.run(quick=args.quick)
    if "mandelbrot" in parts:
        from ..bench import mandelbrot

        mandelbrot.run(quick=args.quick)
    if "plotter" in parts:
        from ..bench import plotter

        plotter.run(quick=args.quick)
    if "surface" in parts:
        from ..bench import surface

        surface.run(quick=args.quick, threads=args.threads)
    if "dask" in parts:
        from ..bench import dask

        dask.run(quick=args.quick, repeat=1 if args.quick else 3)
    if "styles" in parts:
        from ..bench import styles

        styles.run(quick=args.quick)
    return 0
