"""``lbganim video``: stipple a video or image sequence, coherently from frame to frame."""
from __future__ import annotations

import sys

from .. import params as P
from ..errors import LbganimError
from . import _common as C
from . import batch


def add_parser(sub):
    p = sub.add_parser(
        "video", help="stipple a video or an image sequence",
        description="Stipple a video (mp4, avi, mov, mkv, webm, gif), a directory or glob of "
                    "images (natural order) or one image. Frame 0 converges from one point; "
                    "every later frame starts from the previous dots moved by the optical flow "
                    "and runs a few LBG iterations, so dots travel with the content (paper 4.3).",
        formatter_class=C.HelpFormatter)
    p.add_argument("input", nargs="+",
                   help="video file, image directory, glob pattern ('frames/*.png') or image; "
                        "several: a batch (see --workers)")
    add_output_args(p)
    p.add_argument("--fps", type=float, help="frame rate of the outputs (default: the input's)")
    p.add_argument("--start", type=int, default=0, help="first input frame to use")
    p.add_argument("--frames", type=int, help="number of frames to render (default: all)")
    p.add_argument("--resize", help="scale the input: a factor (0.5) or a size (640x360)")
    C.add_config(p)
    C.add_group(p, P.AnimateParams)
    C.add_group(p, P.StippleParams)
    C.add_group(p, P.DensityParams)
    C.add_group(p, P.RenderParams)
    from ..colour import ColourParams

    C.add_group(p, ColourParams, skip=("multiclass",))
    batch.add_args(p)
    p.set_defaults(run=run)


def add_output_args(p):
    p.add_argument("-o", "--output", action="append", default=[], metavar="OUT",
                   help="output: a video (.mp4 .mov .mkv .gif), a PNG/SVG sequence "
                        "(frames/%%06d.png, svg/%%06d.svg) or a directory ending in /; repeatable")
    p.add_argument("--points-dir", metavar="DIR",
                   help="write one points file per frame (frame_000000.npz, ...) and the config")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted render from the last frame in --points-dir")


#: frame counts beyond this are typos (ffmpeg takes 32-bit counts; 10 years at 60 fps fit)
MAX_FRAMES = 2**31 - 1


def resolve_groups(args):
    """(AnimateParams, StippleParams, DensityParams, RenderParams[, ColourParams]): the
    colour group only for colour inks, so black renders keep their configs."""
    groups = C.resolve(args, P.AnimateParams, P.StippleParams, P.DensityParams, P.RenderParams)
    cp = resolve_colour(args)
    return groups + [cp] if cp.is_colour else groups


def resolve_colour(args):
    """The colour inks of a render (ColourParams; ``is_colour`` False for black ink)."""
    from ..colour import ColourParams

    (cp,) = C.resolve(args, ColourParams)
    if cp.is_colour and cp.multiclass:
        raise LbganimError("multiclass relaxation is for still images (lbganim image): a colour "
                           "video keeps every ink's dots on the flow")
    return cp


def layers(groups) -> int:
    """How many inks a render's groups stipple (1: black)."""
    return len(groups[4].inks()) if len(groups) > 4 else 1


def config_text(args, input, fps, groups) -> str:
    """The TOML saved beside the outputs (compared by --resume)."""
    source_line = (f"lbganim video {input} start={args.start} frames={args.frames} "
                   f"resize={args.resize} fps={fps}")
    return P.to_toml(list(groups), header=source_line)


def run(args) -> int:
    batch.prestart(args)
    from ..io.ffmpeg import check_fps
    from ..flow import make_flow
    from ..io.frames import open_source, parse_resize
    from ..video.pipeline import make_animator, parse_outputs, print_summary, render_animation
    from ..warmup import warmup

    outputs = parse_outputs(args.output)
    if not outputs and not args.points_dir:
        raise LbganimError("nothing to write: give -o OUT and/or --points-dir DIR")
    if args.frames is not None and not 0 < args.frames <= MAX_FRAMES:
        raise LbganimError(f"--frames must be in 1..{MAX_FRAMES} (got {args.frames})")
    if not 0 <= args.start <= MAX_FRAMES:
        raise LbganimError(f"--start must be in 0..{MAX_FRAMES} (got {args.start})")
    if args.fps is not None:
        check_fps(args.fps, "--fps")
    cp = resolve_colour(args)
    if batch.wanted(args):  # several inputs, --workers or --scheduler
        return batch.run(args, sys.modules[__name__])
    groups = resolve_groups(args)
    ap, sp, dp, rp = groups[:4]
    if cp.is_colour and dp.invert:
        raise LbganimError("--invert does not apply to colour stippling (inks darken white paper)")
    source = open_source(args.input[0], start=args.start, frames=args.frames,
                         resize=parse_resize(args.resize))
    try:
        files = getattr(source, "files", None) or [args.input[0]]
        C.check_animation_run(outputs, args.points_dir, source.n_frames,
                              [*files, sp.size_map, args.config], sp, rp, source.size, args.input[0],
                              layers=layers(groups))
    except BaseException:
        source.close()
        raise
    flow = make_flow(ap.flow, scale=ap.flow_scale)
    try:
        flow.check_size(*source.size)  # before frame 0 is stippled, not after
    except BaseException:
        source.close()
        raise
    fps = args.fps or source.fps
    config = config_text(args, args.input[0], fps, groups)
    animator = make_animator(groups, flow)
    warmup()
    with source:
        frames = _warn_gamut(source, animator) if cp.is_colour else source
        stats = render_animation(
            frames, animator, outputs, fps=fps, size=source.size,
            points_dir=args.points_dir, resume=args.resume, render=rp, config_text=config,
            total=source.n_frames, progress=C.show_progress(args))
        if source.truncated:
            C.warn(f"{source.warning or 'the video is truncated'}; rendered the "
                   f"{stats.frames + stats.resumed} frames it has")
        elif source.warning:
            C.warn(source.warning)
    if not args.quiet:
        print_summary(stats, outputs, args.points_dir)
        print("time per stage (s/frame): " + ", ".join(
            f"{k} {v / max(stats.frames, 1):.3f}" for k, v in stats.timings.items()), file=sys.stderr)
    return 0


def _warn_gamut(source, animator):
    """The source's frames, after a warning if the inks cannot reproduce the first one."""
    import itertools

    from ..colour import gamut_warning

    frames = iter(source)
    try:
        first = next(frames)
    except StopIteration:
        return iter(())
    msg = gamut_warning(first[1], animator.cp, animator.table)
    if msg:
        C.warn(f"{msg} (first frame)")
    return itertools.chain([first], frames)
