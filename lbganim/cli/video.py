"""``lbganim video``: stipple a video or image sequence, coherently from frame to frame."""
from __future__ import annotations

import sys

from .. import params as P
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
    p.add_argument("--replace", action="store_true",
                   help="a sequence folder or --points-dir that holds another render's frames "
                        "(or files of the same names) is emptied of them first; without it, "
                        "such a folder is refused")


def job_from_args(argv) -> list:
    """The checked :class:`lbganim.video.job.RenderJob` of each input of ``lbganim video
    ARGV...`` (without the command name); nothing is rendered. A bad argument raises
    :class:`~lbganim.errors.LbganimError` (argparse's own errors: SystemExit 2)."""
    from . import build_parser
    from ..video.job import jobs_from_namespace

    return jobs_from_namespace(build_parser().parse_args(["video", *map(str, argv)]))


def run(args) -> int:
    """Arguments -> checked render jobs (:mod:`lbganim.video.job`, the one place) -> their run."""
    batch.prestart(args)  # a local cluster's forkserver imports while this process works
    from ..video.job import jobs_from_namespace, run_jobs
    from ..video.pipeline import print_summary

    jobs = jobs_from_namespace(args)

    def report(job, stats):
        if not args.quiet:
            print_summary(stats, job.outputs, job.points_dir)
            print("time per stage (s/frame): " + ", ".join(
                f"{k} {v / max(stats.frames, 1):.3f}" for k, v in stats.timings.items()), file=sys.stderr)

    result = run_jobs(jobs, progress=C.show_progress(args), warn=C.warn, report=report)
    if jobs[0].parallel.enabled:
        batch.report(result, args.quiet)
    return 0
