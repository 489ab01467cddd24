"""``lbganim mandelbrot``: a coherent stippled zoom into the Mandelbrot set (paper 4.3)."""
from __future__ import annotations

import sys

from .. import params as P
from ..errors import LbganimError
from ..params import MandelbrotParams  # noqa: F401 - defined with every group in params
from . import _common as C


#: the zoom's own dot size default: finer than a photograph's at this picture size
DEFAULT_SIZE = 2.5


def add_parser(sub):
    from .video import add_output_args

    p = sub.add_parser(
        "mandelbrot", help="render a stippled Mandelbrot zoom",
        description="A zoom into the Mandelbrot set, stippled coherently: frame 0 converges from "
                    "one point, every later frame starts from the previous dots moved by the exact "
                    "zoom flow F(p) = (s - 1)(p - c) and runs a few LBG iterations, so dots "
                    f"stream outwards with the zoom. The default dot size here is {DEFAULT_SIZE} px.",
        formatter_class=C.HelpFormatter)
    add_output_args(p)
    p.add_argument("--density-out", metavar="PATTERN",
                   help="also write each frame's density as a grey PNG (black = full ink): "
                        "dens/%%06d.png, dens/{frame:06d}.png or a directory ending in /")
    p.add_argument("--counts-out", metavar="PATTERN",
                   help="also write each frame's smooth iteration counts at the pixel centres as "
                        "float32 .npy, NaN inside the set (c/%%06d.npy; see docs/mandelbrot.md)")
    C.add_config(p)
    C.add_group(p, MandelbrotParams)
    C.add_group(p, P.AnimateParams, skip=("flow", "flow_scale", "scene_cut", "scene_cut_ratio"))
    # --max-iterations is the zoom's escape budget here; the LBG limit gets its own name
    C.add_group(p, P.StippleParams, rename={"max_iterations": "lbg_max_iterations"})
    C.add_group(p, P.RenderParams)
    p._option_string_actions["--size"].help = (
        f"dot diameter in pixels (size model 'constant'; default {DEFAULT_SIZE} for the zoom)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..mandelbrot.source import zoom_animator, zoom_frames
    from ..video.pipeline import parse_outputs, print_summary, render_animation
    from ..warmup import warmup

    if not args.output and not args.points_dir and not args.density_out and not args.counts_out:
        raise LbganimError("nothing to write: give -o OUT, --points-dir DIR, --density-out "
                           "and/or --counts-out")
    if args.counts_out:
        from ..io.patterns import FramePattern

        if not str(args.counts_out).endswith((".npy", "/")):
            raise LbganimError(f"--counts-out {args.counts_out}: give a .npy sequence pattern "
                               "(c/%06d.npy) or a directory ending in /")
        FramePattern.parse(args.counts_out, default_ext=".npy")
    if args.stipple__size is None:
        args.stipple__size = None  # config or the zoom's default below
    mp, ap, sp, rp = C.resolve(args, P.MandelbrotParams, P.AnimateParams, P.StippleParams, P.RenderParams)
    sp = _zoom_size_default(args, sp)
    w, h = mp.size()
    outputs = parse_outputs(args.output, frames=mp.frames)  # one PNG file for a single view
    C.check_animation_run(outputs, args.points_dir, mp.frames, [sp.size_map, args.config], sp, rp,
                          (w, h), "the zoom", density_out=args.density_out)
    if args.resume and args.replace:
        raise LbganimError("give --resume or --replace, not both")
    # the worker count changes nothing in the frames: a render resumes with any
    config = P.to_toml([mp.replace(workers=None), ap, sp, rp], header="lbganim mandelbrot")
    warmup()
    stats = render_animation(
        zoom_frames(mp, counts_out=args.counts_out), zoom_animator(mp, sp, ap), outputs, fps=mp.fps,
        size=(w, h), points_dir=args.points_dir, resume=args.resume, replace=args.replace, render=rp,
        config_text=config,
        total=mp.frames, progress=C.show_progress(args), label="zoom", density_out=args.density_out)
    if not args.quiet:
        print_summary(stats, outputs, args.points_dir)
        print("time per stage (s/frame): " + ", ".join(
            f"{k} {v / max(stats.frames, 1):.3f}" for k, v in stats.timings.items()), file=sys.stderr)
    return 0


def _zoom_size_default(args, sp):
    """The zoom's dot size unless --size or a config file set one."""
    if args.stipple__size is not None:
        return sp
    cfg = P.read_toml(args.config) if args.config else {}
    if "size" in cfg.get("stipple", {}):
        return sp
    return sp.replace(size=DEFAULT_SIZE)
