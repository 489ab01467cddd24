"""``lbganim bench``: time the stippler (one iteration, a full run, scaling, first call), the video
path, the zoom, the plotter, surfaces, the parallel render and the drawing styles; ``--report`` writes the tables to a
Markdown file (``lbganim.bench.report``)."""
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
                    "error of each drawing style on a 20k-dot photograph, the line's edge keep rate. "
                    "Prints plain-text tables of medians; "
                    "--report FILE.md also writes them with the date, the machine and the commit "
                    "(make bench writes docs/benchmarks.md).",
        formatter_class=C.HelpFormatter)
    p.add_argument("--quick", action="store_true",
                   help="fewer repeats and no 2048x2048 size (about a third of the time)")
    p.add_argument("--threads", type=int, default=None, metavar="N",
                   help="numba threads (default: numba's default, one per core)")
    p.add_argument("--no-first-call", dest="first_call", action="store_false",
                   help="skip the fresh-process compile / cache-load measurement")
    p.add_argument("--only", choices=PARTS, action="append",
                   help="run only these parts (repeatable; default: all)")
    p.add_argument("--report", metavar="FILE.md", default=None,
                   help="also write the tables to FILE.md with the date, the machine and the commit "
                        "(make bench: docs/benchmarks.md); written only when every part finished")
    p.set_defaults(run=run)


TITLES = {"still": "Still images", "video": "Video", "mandelbrot": "Mandelbrot zoom",
          "plotter": "Plotter and colour", "surface": "Surfaces", "dask": "Parallel render (Dask)",
          "styles": "Drawing styles"}


def command_line(args) -> str:
    """The ``lbganim bench`` command these arguments stand for (for the report's header)."""
    words = ["lbganim", "bench"]
    words += ["--quick"] if args.quick else []
    words += ["--threads", str(args.threads)] if args.threads else []
    words += [] if args.first_call else ["--no-first-call"]
    for part in args.only or ():
        words += ["--only", part]
    words += ["--report", args.report] if args.report else []
    return " ".join(words)


def run(args) -> int:
    import contextlib

    parts = args.only or list(PARTS)
    collector = None
    if args.report:
        from ..bench.report import Collector

        if not args.report.endswith(".md"):
            raise C.LbganimError(f"--report must name a .md file (got {args.report!r})")
        collector = Collector(args.report, command_line(args), quick=args.quick)
    for part in PARTS:
        if part in parts:
            with collector.section(TITLES[part]) if collector else contextlib.nullcontext():
                _run_part(part, args)
    if collector:
        print(f"report written to {collector.write()}")
    return 0


def _run_part(part, args) -> None:
    import importlib

    mod = importlib.import_module(f"..bench.{part}", __package__)
    if part == "still":
        mod.run(quick=args.quick, threads=args.threads, first_call=args.first_call)
    elif part == "surface":
        mod.run(quick=args.quick, threads=args.threads)
    elif part == "dask":
        mod.run(quick=args.quick, repeat=1 if args.quick else 3)
    else:
        mod.run(quick=args.quick)
