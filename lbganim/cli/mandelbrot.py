"""``lbganim mandelbrot``: a coherent stippled zoom into the Mandelbrot set (paper 4.3)."""
from __future__ import annotations

import sys
from dataclasses import dataclass

from .. import params as P
from ..errors import LbganimError
from ..params import option
from . import _common as C


@P.register
@dataclass(frozen=True)
class MandelbrotParams(P.ParamGroup):
    """The zoom: target, depth per frame, frame count and picture size."""

    section = "mandelbrot"
    center: tuple = option((-0.7756837680090538, 0.1364673682946901), nargs=2,
                           help="zoom target RE IM, kept at the picture's centre")
    start_width: float = option(0.04, gt=0.0, help="complex-plane width of frame 0 (4.5 shows the whole set)")
    zoom: float = option(1.025, gt=1.0, hi=2.0, help="scale factor per frame")
    frames: int = option(150, lo=1, hi=100_000, help="number of frames")
    resolution: str = option("640x360", help="picture size WIDTHxHEIGHT in pixels")
    supersample: int = option(2, lo=1, hi=4, help="fractal samples per pixel side (anti-aliasing)")
    escape_base: int = option(256, lo=16, hi=1_000_000, help="escape iterations per decade of zoom")
    fps: float = option(25.0, gt=0.0, hi=240.0, help="frame rate of the outputs")
    period: float = option(0.2, gt=0.0, hi=10.0,
                           help="contour bands: one per factor exp(period) of the escape time")
    paper: float = option(0.02, lo=0.0, hi=1.0, help="darkness of the light background between bands")
    ink: float = option(0.6, lo=0.0, hi=1.0, help="darkness of the bands' cores")
    inside: float = option(1.0, lo=0.0, hi=1.0, help="darkness inside the set")
    line_px: float = option(1.5, lo=0.0, hi=50.0, help="width in pixels of the pen along the set's boundary")

    def size(self) -> tuple[int, int]:
        try:
            w, h = (int(v) for v in self.resolution.lower().split("x"))
        except ValueError:
            raise LbganimError(f"mandelbrot.resolution must be WIDTHxHEIGHT (got {self.resolution!r})") from None
        if not (8 <= w <= 8192 and 8 <= h <= 8192):
            raise LbganimError(f"mandelbrot.resolution must be between 8x8 and 8192x8192 (got {self.resolution})")
        return w, h

    def _check_together(self):
        self.size()
        from ..mandelbrot import check_zoom

        check_zoom(self.start_width, self.zoom, self.frames)


#: the zoom's own dot size default: finer than a photograph's at this picture size
DEFAULT_SIZE = 2.5


def add_parser(sub):
    from ..animate import AnimateParams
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
    C.add_config(p)
    C.add_group(p, MandelbrotParams)
    C.add_group(p, AnimateParams, skip=("flow", "flow_scale", "scene_cut", "scene_cut_ratio"))
    C.add_group(p, P.StippleParams)
    C.add_group(p, P.RenderParams)
    p._option_string_actions["--size"].help = (
        f"dot diameter in pixels (size model 'constant'; default {DEFAULT_SIZE} for the zoom)")
    p.set_defaults(run=run)


def frames(mp: MandelbrotParams):
    """Yield (k, (darkness, grey_u8)) of every frame of the zoom."""
    import numpy as np

    from ..mandelbrot import escape_budget, render_density, zoom_view

    w, h = mp.size()
    for k in range(mp.frames):
        view = zoom_view(k, zoom=mp.zoom, out_w=w, out_h=h, center=mp.center,
                         start_width=mp.start_width)
        rho = render_density(view, supersample=mp.supersample, start_width=mp.start_width,
                             max_iter=escape_budget(view.width, mp.start_width, mp.escape_base),
                             period=mp.period, paper=mp.paper, ink=mp.ink, inside=mp.inside,
                             line_px=mp.line_px)
        yield k, (rho, ((1.0 - rho) * 255.0 + 0.5).astype(np.uint8))


def run(args) -> int:
    from ..animate import AnimateParams, Animator
    from ..flow import ZoomFlow
    from ..pipeline import parse_outputs, print_summary, render_animation
    from ..warmup import warmup

    outputs = parse_outputs(args.output)
    if not outputs and not args.points_dir and not args.density_out:
        raise LbganimError("nothing to write: give -o OUT, --points-dir DIR and/or --density-out")
    if args.stipple__size is None:
        args.stipple__size = None  # config or the zoom's default below
    mp, ap, sp, rp = C.resolve(args, MandelbrotParams, AnimateParams, P.StippleParams, P.RenderParams)
    sp = _zoom_size_default(args, sp)
    w, h = mp.size()
    flow = ZoomFlow((w / 2, h / 2), mp.zoom, w, h)
    config = P.to_toml([mp, ap, sp, rp], header="lbganim mandelbrot")
    warmup()
    stats = render_animation(
        frames(mp), Animator(sp, P.DensityParams(), ap, flow), outputs, fps=mp.fps, size=(w, h),
        points_dir=args.points_dir, resume=args.resume, render=rp, config_text=config,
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
