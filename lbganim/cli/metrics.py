"""``lbganim metrics``: coherence and tone of a stippled animation's points directory."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ..errors import LbganimError
from . import _common as C

COLUMNS = ("survival", "births", "deaths", "residual", "flicker_dot", "flicker_tone", "tone_error", "dots")


def add_parser(sub):
    p = sub.add_parser(
        "metrics", help="measure frame-to-frame coherence of a points directory",
        description="Per frame pair: survival of dot ids, births and deaths, residual motion beyond "
                    "the flow (in dot spacings); with --source also flicker relative to the input "
                    "and tone error. The flow is re-estimated from --source, or analytic with --zoom.",
        formatter_class=C.HelpFormatter)
    p.add_argument("points_dir", help="directory of frame_000000.npz, ... (from --points-dir)")
    p.add_argument("--source", help="the input the points were made from (video, image dir, glob)")
    p.add_argument("--start", type=int, default=0, help="first source frame used by the render")
    p.add_argument("--resize", help="the --resize of the render")
    p.add_argument("--flow", default="dis-medium", help="flow method to re-estimate the motion")
    p.add_argument("--zoom", type=float, help="analytic zoom per frame about --center (Mandelbrot)")
    p.add_argument("--center", type=float, nargs=2, metavar=("X", "Y"),
                   help="zoom centre in pixels (default: the picture's centre)")
    p.add_argument("--json", metavar="FILE", help="also write the per-pair rows and summary as JSON")
    p.add_argument("-q", "--quiet", action="store_true", help="print only the summary")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..io.atomic import write_text

    if args.json:
        C.check_writable(args.json)
        pdir = Path(args.points_dir)
        inputs = [*pdir.glob("*.npz"), pdir / "config.toml", *_source_files(args.source)]
        C.refuse_overwrite([args.json], inputs)

    rows, summary = measure(args)
    print("pair  " + "  ".join(f"{c:>12}" for c in COLUMNS))
    if not args.quiet:
        for i, r in enumerate(rows):
            print(f"{i:4d}  " + "  ".join(_fmt(r.get(c)) for c in COLUMNS))
    print("mean  " + "  ".join(_fmt(summary.get(c)) for c in COLUMNS))
    if args.json:
        write_text(args.json, json.dumps({"summary": summary, "pairs": rows}, indent=2) + "\n")
    return 0


def _fmt(v):
    if v is None:
        return f"{'-':>12}"
    return f"{v:12.4f}" if isinstance(v, float) else f"{v:>12}"


def measure(args):
    from ..density import darkness_table, frame_density
    from ..flow import make_flow
    from ..flow.analytic import ZoomFlow
    from ..io.points import load_points
    from ..metrics import coherence as M

    pdir = Path(args.points_dir)
    if not pdir.is_dir():
        raise LbganimError(f"points directory not found: {pdir}")
    files = sorted(pdir.glob("frame_*.npz"))
    if len(files) < 2:
        raise LbganimError(f"{pdir} holds {len(files)} points file(s); coherence needs two or more")
    frames = [load_points(f) for f in files]
    w, h = frames[0]["width"], frames[0]["height"]
    for f, fr in zip(files, frames):
        if (fr["width"], fr["height"]) != (w, h):
            raise LbganimError(f"{f.name} is {fr['width']}x{fr['height']} but {files[0].name} is {w}x{h}: "
                               "the points come from different renders")
    numbers = [int(f.stem.split("_", 1)[1]) if f.stem.split("_", 1)[1].isdigit() else None for f in files]
    first = numbers[0] if numbers[0] is not None else 0
    gap = next((k for k, n in enumerate(numbers) if n != first + k), None)
    if gap is not None:
        raise LbganimError(f"{pdir} has no frame {first + gap} ({files[gap - 1].name} is followed by "
                           f"{files[gap].name}): pairs across a gap would be measured as one step")
    if args.zoom is None and args.source is None:
        raise LbganimError("give --source (to re-estimate the flow) or --zoom (analytic flow)")
    rows = []
    if args.zoom is not None:
        c = tuple(args.center) if args.center else (w / 2, h / 2)
        zf = ZoomFlow(c, args.zoom, w, h)
        for a, b in zip(frames, frames[1:]):
            rows.append(M.pair(a, b, moved=zf.move(a["xy"]) if len(a["xy"]) else a["xy"]))
        return rows, M.summarize(rows)
    from ..io.frames import open_source
    from ..io.frames import parse_resize

    flow = make_flow(args.flow)
    src = open_source(args.source, start=args.start, frames=len(frames), resize=parse_resize(args.resize))
    if tuple(src.size) != (w, h):
        raise LbganimError(f"--source frames are {src.size[0]}x{src.size[1]} but the points are {w}x{h}")
    prev = None
    dp = _render_density_params(pdir)
    lut = darkness_table(dp)
    with src:
        for k, (_, img) in enumerate(src):
            cur = frame_density(img, dp, table=lut)  # the render's own density and grey
            if prev is not None:
                f = flow(prev[1], cur[1])
                r = M.pair(frames[k - 1], frames[k], f)
                r.update(M.flicker(frames[k - 1], frames[k], prev[0], cur[0], f))
                rows.append(r)
            prev = cur
    if not rows:
        raise LbganimError(f"--source {args.source} gave fewer than two frames")
    if len(rows) < len(frames) - 1:
        print(f"lbganim metrics: warning: the source has frames for {len(rows)} of "
              f"{len(frames) - 1} pairs", file=sys.stderr)
    return rows, M.summarize(rows)


def _source_files(source):
    """The files a --source spec names (a file, a directory's files, a glob's matches)."""
    import glob

    if not source:
        return []
    p = Path(source)
    if p.is_dir():
        return [q for q in p.iterdir() if q.is_file()]
    if p.exists():
        return [p]
    return [Path(m) for m in glob.glob(source, recursive=True)]


def _render_density_params(pdir: Path):
    """The render's [density] parameters from its saved config (defaults without one)."""
    from .. import params as P

    cfg = pdir / "config.toml"
    data = P.read_toml(cfg) if cfg.is_file() else {}
    return P.build(P.DensityParams, data.get("density"))
