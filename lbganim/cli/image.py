"""``lbganim image``: stipple one image into PNG / SVG / NPZ files."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import density as D
from .. import params as P
from ..colour import ColourParams
from ..errors import LbganimError
from ..plotter.svg import PlotterParams
from . import _common as C

OUTPUTS = {".png": "anti-aliased black dots on white", ".svg": "one circle per dot",
           ".npz": "the points file"}


def add_parser(sub):
    p = sub.add_parser(
        "image", help="stipple an image",
        description="Stipple an image with Weighted LBG stippling. The output format follows each "
                    "-o extension: .png (raster, --scale for more pixels), .svg (vector), .npz "
                    "(points: xy, diameter, id, width, height). The parameters used are saved "
                    "beside the first output as NAME.config.toml.",
        formatter_class=C.HelpFormatter)
    p.add_argument("input", help="image file (PNG, JPEG, TIFF, ...; 8/16-bit, float, grey/RGB/RGBA)")
    p.add_argument("-o", "--output", action="append", required=True, metavar="OUT",
                   help="output file, .png / .svg / .npz; repeat for several")
    C.add_config(p)
    p.add_argument("--no-config-file", action="store_true", help="do not save the parameters used")
    C.add_group(p, P.StippleParams)
    C.add_group(p, P.DensityParams)
    C.add_group(p, P.RenderParams)
    C.add_group(p, ColourParams)
    C.add_group(p, PlotterParams)
    p.set_defaults(run=run)


def run(args) -> int:
    from ..limits import STIPPLE_BYTES_PER_PIXEL, STIPPLE_BYTES_PER_PIXEL_EXTRA_TABLES, check_dots
    from ..stipple import Stippler
    from ..warmup import warmup

    C.check_outputs(args.output, OUTPUTS)
    sp, dp, rp, cp, pp = C.resolve(args, P.StippleParams, P.DensityParams, P.RenderParams,
                                   ColourParams, PlotterParams)
    config_out = C.run_sidecar(args.output, args.no_config_file)
    C.refuse_overwrite(args.output + [config_out], [args.input, sp.size_map, args.config])
    if pp.plotter:
        from ..plotter.svg import parse_page

        parse_page(pp.page)
    # the decode, the stippler's tables and a PNG at --scale, estimated from the header
    work = STIPPLE_BYTES_PER_PIXEL_EXTRA_TABLES if sp.size_model in ("variance", "map") \
        else STIPPLE_BYTES_PER_PIXEL
    if any(Path(o).suffix.lower() == ".png" for o in args.output):
        work += 5 * rp.scale ** 2
    if cp.is_colour:
        return _run_colour(args, sp, dp, rp, cp, pp, work_per_pixel=work)
    grey = D.to_grey(D.read_image(args.input, work_per_pixel=work))
    if pp.plotter:
        from ..plotter.svg import fit

        fit(grey.shape[1], grey.shape[0], pp)  # page, margin and pen checked before any work
    if np.all(grey >= 1.0 - 1e-6) and not dp.invert:
        C.warn(f"{args.input} is blank (all white): only the minimal darkness "
               f"{dp.epsilon} is stippled")
    rho = D.darkness(grey, dp)
    mass = float(rho.sum(dtype=np.float64))
    check_dots(sp, rho.shape[1], rho.shape[0], mass, what=str(args.input))
    if pp.plotter and any(Path(o).suffix.lower() == ".svg" for o in args.output):
        from ..plotter.svg import check_plot_before, fit

        check_plot_before(mass, sp, fit(grey.shape[1], grey.shape[0], pp), pp.pen_width, rp.dot_scale)
    smap = D.load_map(sp.size_map, rho.shape) if sp.size_model == "map" else None
    warmup()
    st = Stippler(rho, sp, size_map=smap)
    bar = _progress(args, sp)
    # the outputs hold points, ids and sizes only: no statistics pass over the final points
    res = st.run(callback=bar.update if bar else None, final_cells=False)
    if bar:
        bar.close()
    from ..io.transaction import Transaction

    with Transaction(args.output, config=config_out):  # all outputs or none, the config last
        write_outputs(res, args.output, rp, args.input, plotter=pp, quiet=args.quiet)
        save_config(args, [sp, dp, rp, cp, pp])
    if not args.quiet:
        print(f"{len(res)} dots, {len(res.history)} iterations -> {', '.join(args.output)}")
    return 0


def save_config(args, groups):
    """The parameters used, as TOML beside the first output (NAME.config.toml)."""
    if not args.no_config_file:
        from ..io.atomic import write_text

        write_text(C.sidecar(args.output[0]), P.to_toml(groups, header=f"lbganim image {args.input}"))


def write_outputs(res, outputs, rp: P.RenderParams, source="", *, plotter=None, quiet=True):
    from ..io.atomic import write_text
    from ..io.points import save_points
    from ..io.sinks import write_png
    from ..render import raster, svg
    from ..styles import make

    style = make(rp)
    for out in outputs:
        ext = Path(out).suffix.lower()
        if ext == ".png":
            img = raster(res.xy, res.diameter, res.width, res.height, scale=rp.scale,
                         dot_scale=rp.dot_scale, style=style, ids=res.id)
            write_png(out, img)
        elif ext == ".svg" and plotter is not None and plotter.plotter:
            from ..plotter.svg import PenLayer, plot

            pl = plot([PenLayer(res.xy, res.diameter, ids=res.id)], res.width, res.height, plotter,
                      dot_scale=rp.dot_scale, title=f"lbganim stipple of {Path(str(source)).name}",
                      style=style)
            write_text(out, pl.svg)
            if not quiet:
                print(f"{out}: {pl.summary()}")
        elif ext == ".svg":
            write_text(out, svg(res.xy, res.diameter, res.width, res.height, dot_scale=rp.dot_scale,
                                title=f"lbganim stipple of {Path(str(source)).name}", style=style,
                                ids=res.id))
        elif ext == ".npz":
            save_points(out, res.xy, res.diameter, res.id, res.width, res.height, next_id=res.next_id)
        else:  # check_outputs ran first
            raise LbganimError(f"unknown output type {ext}")


class _Bar:
    """A one-line progress display: iteration, points, splits, removals."""

    def __init__(self):
        from tqdm import tqdm

        # the iteration count is not known in advance (convergence decides): no total
        self.t = tqdm(unit="it", desc="stippling", dynamic_ncols=True, leave=False)

    def update(self, st):
        h = st.history
        self.t.update(1)
        self.t.set_postfix_str(f"points {len(st.xy)}  split {h.splits[-1]}  removed {h.removals[-1]}")

    def close(self):
        self.t.close()


def _progress(args, sp):
    if not C.show_progress(args):
        return None
    return _Bar()


def _run_colour(args, sp, dp, rp, cp, pp, *, work_per_pixel: float = 0.0) -> int:
    """``lbganim image`` with colour inks: all outputs of every ink."""
    from ..colour import gamut_warning, stipple_colour
    from ..io.image import to_rgb
    from ..warmup import warmup

    img = D.read_image(args.input, work_per_pixel=len(cp.inks()) * work_per_pixel)  # one per ink
    rgb = to_rgb(img)
    if pp.plotter:
        from ..plotter.svg import fit

        fit(rgb.shape[1], rgb.shape[0], pp)
    msg = gamut_warning(rgb, cp)
    if msg:
        C.warn(msg)
    smap = D.load_map(sp.size_map, rgb.shape[:2]) if sp.size_model == "map" else None
    warmup()
    bar = _progress(args, sp)
    res = stipple_colour(rgb, cp, sp, dp, size_map=smap, callback=bar.update if bar else None)
    if bar:
        bar.close()
    from ..io.transaction import Transaction

    with Transaction(args.output, config=C.run_sidecar(args.output, args.no_config_file)):
        _write_colour(args, res, rp, pp)
        save_config(args, [sp, dp, rp, cp, pp])
    if not args.quiet:
        counts = ", ".join(f"{n} {len(r)}" for n, r in zip(res.names, res.layers))
        print(f"dots per ink: {counts} -> {', '.join(args.output)}")
    return 0


def _write_colour(args, res, rp, pp):
    from ..colour import render, save_points, svg
    from ..io.atomic import write_text
    from ..io.sinks import write_png
    from ..styles import make

    style = make(rp)
    for out in args.output:
        ext = Path(out).suffix.lower()
        if ext == ".png":
            write_png(out, render(res.layers, res.inks, scale=rp.scale, dot_scale=rp.dot_scale, style=style))
        elif ext == ".svg" and pp.plotter:
            from ..plotter.svg import PenLayer, plot

            pl = plot([PenLayer(r.xy, r.diameter, c, n, ids=r.id)
                       for r, c, n in zip(res.layers, res.colours, res.names)],
                      res.layers[0].width, res.layers[0].height, pp, dot_scale=rp.dot_scale,
                      title=f"lbganim colour stipple of {Path(str(args.input)).name}", style=style)
            write_text(out, pl.svg)
            if not args.quiet:
                print(f"{out}: {pl.summary()}")
        elif ext == ".svg":
            write_text(out, svg(res, dot_scale=rp.dot_scale,
                                title=f"lbganim colour stipple of {Path(str(args.input)).name}", style=style))
        elif ext == ".npz":
            save_points(out, res)
        else:  # check_outputs ran first
            raise LbganimError(f"unknown output type {ext}")


# -- video ------------------------------------------------------------------------------
