"""``vpype lbganim IMAGE``: a stipple as a vpype generator (the ``vpype.plugins`` entry point).

    vpype lbganim IMAGE --size 3 --style dashes linesort write out.svg

The image is stippled as ``lbganim image`` would (default density and stipple
parameters, the dot size and count from the options) and every dot becomes the pen
strokes of the plotter SVG (:mod:`lbganim.plotter.svg`, :mod:`lbganim.styles.plot`), in
vpype's pixel units (1/96 inch): one image pixel is ``--scale`` vpype pixels. A thin
adapter over the library: the strokes are those ``lbganim image --plotter`` writes.
"""
from __future__ import annotations

import click
import numpy as np
import vpype as vp
import vpype_cli


def strokes(res, style, pen: float, scale: float = 1.0) -> list:
    """The pen strokes (complex arrays, vpype pixels) of a stipple result in a style."""
    from ..plotter.svg import dot_stroke

    xy = np.asarray(res.xy, np.float64) * scale
    d = np.asarray(res.diameter, np.float64) * scale
    if style is None:
        polys = [dot_stroke(x, y, q, pen) for (x, y), q in zip(xy.tolist(), d.tolist())]
    elif style.kind == "line":
        t = style.line(res.xy, res.diameter, res.id)
        polys = [np.vstack([xy[t], xy[t[:1]]])] if len(t) else []
    else:
        from ..styles.plot import strokes as style_strokes

        ang, shapes, index = style.geometry(res.xy, res.diameter, res.width, res.height, res.id)
        polys = style_strokes(style, xy, d, ang, pen, shapes, index)
    return [p[:, 0] + 1j * p[:, 1] for p in polys]


class _Command(click.Command):
    """Options after IMAGE too (``vpype lbganim IMAGE --size 3 ...``): a chained vpype
    command stops parsing at its first argument, so the options that follow IMAGE are
    moved before it, up to the next command's name."""

    def parse_args(self, ctx, args):
        opts, flags = set(ctx.help_option_names), set(ctx.help_option_names)
        for p in self.params:
            if isinstance(p, click.Option):
                opts.update(p.opts)
                if p.is_flag:
                    flags.update(p.opts)
        head, image, i = [], [], 0
        while i < len(args):
            a = args[i]
            key = a.split("=", 1)[0]
            if key in opts:
                head.append(a)
                if "=" not in a and key not in flags and i + 1 < len(args):
                    i += 1
                    head.append(args[i])
            elif not image and not a.startswith("-"):
                image.append(a)
            else:
                break
            i += 1
        return super().parse_args(ctx, head + image + list(args[i:]))


@click.command("lbganim", cls=_Command)
@click.argument("image", type=click.Path(exists=True, dir_okay=False))
@click.option("--size", type=float, default=4.0, show_default=True, help="dot diameter, image pixels")
@click.option("--points", type=int, default=0, show_default=True, help="target number of dots (0: from --size)")
@click.option("--style", default="dots", show_default=True,
              help="dots, dashes, square, triangle, star, cross, hexagon, ring, line or glyph:FILE.svg")
@click.option("--orientation", default="structure", show_default=True,
              help="stroke direction: structure, cell, random or degrees")
@click.option("--dash-ratio", type=float, default=3.0, show_default=True, help="dash length / width")
@click.option("--pen-width", type=vpype_cli.LengthType(), default="0.3mm", show_default=True,
              help="pen width (vpype units)")
@click.option("--scale", type=float, default=1.0, show_default=True, help="vpype pixels per image pixel")
@vpype_cli.generator
def lbganim(image, size, points, style, orientation, dash_ratio, pen_width, scale):
    """Stipple IMAGE with Weighted LBG and draw its dots in a style."""
    from .. import density as D
    from ..errors import LbganimError
    from ..params import DensityParams, RenderParams, StippleParams
    from ..stipple import Stippler
    from ..styles import make

    try:
        rp = RenderParams(style=style, stroke_orientation=orientation, dash_ratio=dash_ratio)
        sp = StippleParams(size=size, points=points)
        rho = D.darkness(D.to_grey(D.read_image(image)), DensityParams())
    except LbganimError as e:
        raise click.BadParameter(str(e)) from None
    res = Stippler(rho, sp).run()
    lc = vp.LineCollection()
    for line in strokes(res, make(rp), float(pen_width), scale):
        lc.append(line)
    return lc
