"""``lbganim analyze``: the paper's evaluation as a report (Markdown, JSON and plots)."""
from __future__ import annotations

import os
import shlex
import sys
import time
from pathlib import Path

from . import _common as C


def add_parser(sub):
    p = sub.add_parser(
        "analyze", help="reproduce the paper's evaluation as a report",
        description="Run the measurements of Deussen et al. 2017 (tone ramp of Fig. 6, hysteresis bias "
                    "of 3.5, convergence of Figs. 4/5, weighted Lloyd baseline of Fig. 9, point-set "
                    "quality on the torus of Fig. 7) and write REPORT_DIR/report.md, results.json, "
                    "periodograms.npz and, when matplotlib is installed (extra 'plots'), PNG plots.",
        formatter_class=C.HelpFormatter)
    p.add_argument("-o", "--output", required=True, metavar="REPORT_DIR", help="folder for the report")
    p.add_argument("--quick", action="store_true",
                   help="smaller images, fewer runs and realisations (under a minute)")
    p.add_argument("--seed", type=int, default=0, help="seed of every random draw")
    p.add_argument("--runs", type=int, default=None,
                   help="tone-ramp runs averaged (default 100, --quick 10); also caps the bias runs "
                        "and the torus realisations")
    p.add_argument("--only", metavar="SECTION[,SECTION...]",
                   help="run only these sections: tone_ramp, bias, convergence, hysteresis, fig9, "
                        "periodic_check, point_quality")
    p.add_argument("--no-plots", action="store_true", help="write the numbers only")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..evaluation import SECTIONS, AnalysisConfig, run_analysis
    from ..evaluation.report import write_report
    from ..errors import LbganimError

    if args.seed < 0:
        raise LbganimError(f"--seed must be >= 0 (got {args.seed})")
    cfg = AnalysisConfig.quick_config() if args.quick else AnalysisConfig()
    if args.runs is not None:
        cfg = cfg.with_runs(args.runs)
    only = None
    if args.only:
        only = [x.strip() for x in args.only.split(",") if x.strip()]
        known = [k for k, _, _ in SECTIONS]
        bad = [x for x in only if x not in known]
        if bad or not only:
            raise LbganimError(f"unknown section(s) {', '.join(bad) or '(none given)'} for --only "
                               f"(choose from {', '.join(known)})")

    out = Path(args.output)
    try:  # fail before minutes of work, not after
        out.mkdir(parents=True, exist_ok=True)
        if not os.access(out, os.W_OK):
            raise PermissionError(f"{out} is not writable")
    except OSError as e:
        raise LbganimError(f"cannot write the report to {out}: {e}") from None

    def progress(msg):
        if not args.quiet:
            print(f"lbganim analyze: {msg}", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    analysis = run_analysis(cfg, args.seed, progress=progress, sections=only)
    command = "lbganim analyze " + " ".join(
        shlex.quote(a) for a in (["-o", str(args.output)] + (["--quick"] if args.quick else [])
                                 + ["--seed", str(args.seed)]
                                 + (["--runs", str(args.runs)] if args.runs is not None else [])
                                 + (["--only", ",".join(only)] if only else [])))
    plots, note = None, ""
    if args.no_plots:
        note = "--no-plots"
    else:
        try:
            from ..evaluation import plots as PL
        except ImportError as e:  # matplotlib is the optional extra 'plots'
            note = f"matplotlib is not installed ({e}); pip install 'lbganim[plots]'"
        else:
            progress("plots ...")
            t = time.perf_counter()
            plots = PL.make_plots(analysis, args.output)
            analysis.results["seconds"]["plots"] = time.perf_counter() - t
    if plots is None:
        progress(f"plots skipped: {note}")
    paths = write_report(analysis, args.output, command=command, plots=plots, plots_note=note)
    progress(f"done in {time.perf_counter() - t0:.1f} s -> {paths['report']}")
    if not args.quiet:
        print(paths["report"])
    return 0
