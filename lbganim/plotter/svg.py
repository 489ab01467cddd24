"""Plotter-ready SVG: the drawing fitted to a page in mm, each dot as pen strokes that fill
its disk for the pen width, the dots of each pen in a short pen-up order.

A dot no wider than the pen is one point-like stroke (the pen touches down and lifts).
A wider dot is an Archimedean spiral from its centre out to the circle where the pen's
edge meets the dot's edge, one closing turn on that circle and a line back to the
centre: its turns are at most 0.9 pen widths apart, so the pen covers the whole disk,
and every stroke starts and ends at its dot's centre, so the pen-up order is a path
over the centres (:mod:`lbganim.plotter.tour`). Each pen is an Inkscape layer
(``inkscape:groupmode="layer"``), which vpype reads as one layer per pen.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from .. import params as P
from ..errors import LbganimError
from ..params import option

#: page sizes in mm, portrait (width, height)
PAGES = {"a5": (148.0, 210.0), "a4": (210.0, 297.0), "a3": (297.0, 420.0), "a2": (420.0, 594.0),
         "letter": (215.9, 279.4), "legal": (215.9, 355.6), "tabloid": (279.4, 431.8)}

ORDERS = ("tour", "nearest", "none")

#: spiral turns at most this many pen widths apart (overlap hides the pen's wobble)
PITCH = 0.9


@P.register
@dataclass(frozen=True)
class PlotterParams(P.ParamGroup):
    """SVG for pen plotters (mm units, pen strokes, short pen-up travel)."""

    section = "plotter"
    plotter: bool = option(False, help="write .svg outputs for a pen plotter: page in mm, dots as "
                                       "filling pen strokes in a short pen-up order, one layer per pen")
    page: str = option("A4", help="page size: " + ", ".join(k.upper() if k[0] == "a" else k for k in PAGES)
                                  + ", or WxHmm (e.g. 300x200mm)")
    orientation: str = option("auto", choices=("auto", "portrait", "landscape"),
                              help="page orientation (auto: the one that fits the drawing larger)")
    margin: float = option(10.0, lo=0.0, help="blank border on every side, mm")
    pen_width: float = option(0.3, gt=0.0, hi=100.0, help="width of the pen's line, mm")
    plot_speed: float = option(40.0, gt=0.0, hi=10_000.0, help="pen speed for the plot-time estimate, mm/s")
    pen_lift: float = option(0.15, lo=0.0, hi=10.0, help="seconds per pen lift and drop, for the estimate")
    order: str = option("tour", choices=ORDERS,
                        help="pen order of each pen's dots: tour (nearest neighbour improved by "
                             "2-opt / Or-opt), nearest (nearest neighbour only), none (creation order)")


def parse_page(text: str) -> tuple[float, float]:
    """(width, height) in mm of a page name or ``WxH[mm]``."""
    s = str(text).strip().lower()
    if s in PAGES:
        return PAGES[s]
    m = re.fullmatch(r"(\d+(?:\.\d*)?)\s*x\s*(\d+(?:\.\d*)?)\s*(mm)?", s)
    if not m:
        raise LbganimError(f"unknown page size {text!r} (use {', '.join(k.upper() for k in PAGES)} "
                           f"or WxHmm, e.g. 300x200mm)")
    w, h = float(m.group(1)), float(m.group(2))
    if not (0 < w <= 10_000 and 0 < h <= 10_000):
        raise LbganimError(f"page size {text!r} must be between 0 and 10000 mm on each side")
    return w, h


@dataclass(frozen=True)
class Layout:
    """Where the drawing lies on the page: mm = offset + scale * pixels."""

    page_w: float
    page_h: float
    scale: float
    ox: float
    oy: float

    def to_mm(self, xy) -> np.ndarray:
        return np.asarray(xy, np.float64) * self.scale + (self.ox, self.oy)


def fit(width, height, params: PlotterParams) -> Layout:
    """Fit a width x height pixel drawing into the page's margins, centred."""
    pw, ph = parse_page(params.page)
    if params.orientation == "landscape" or (
            params.orientation == "auto" and (width > height) != (pw > ph) and width != height):
        pw, ph = max(pw, ph), min(pw, ph)
    elif params.orientation == "portrait":
        pw, ph = min(pw, ph), max(pw, ph)
    aw, ah = pw - 2 * params.margin, ph - 2 * params.margin
    if aw <= 0 or ah <= 0:
        raise LbganimError(f"margin {params.margin:g} mm leaves no room on a {pw:g}x{ph:g} mm page")
    if params.pen_width >= min(aw, ah):
        raise LbganimError(f"pen width {params.pen_width:g} mm is not smaller than the drawing area "
                           f"{aw:g}x{ah:g} mm")
    s = min(aw / width, ah / height)
    return Layout(pw, ph, s, params.margin + 0.5 * (aw - s * width), params.margin + 0.5 * (ah - s * height))


def dot_stroke(cx: float, cy: float, diameter: float, pen: float) -> np.ndarray:
    """float64 (K, 2) polyline in mm that fills a disk of ``diameter`` with a ``pen``.

    Starts and ends at the centre. A dot no wider than the pen: the centre twice.
    """
    rc = 0.5 * (diameter - pen)  # centreline radius of the outermost turn
    if rc <= 1e-9:
        return np.array([[cx, cy], [cx, cy]])
    turns = max(math.ceil(rc / (PITCH * pen)), 1)
    # about 0.05 mm chord error on the outer turn, at least 12 segments a turn
    seg = max(12, math.ceil(2 * math.pi / math.sqrt(8 * 0.05 / max(rc, 0.05))))
    th = np.linspace(0.0, 2 * math.pi * turns, turns * seg + 1)
    r = rc * th / th[-1]
    ring = np.linspace(0.0, 2 * math.pi, seg + 1)[1:]  # the closing turn on the outer circle
    th = np.concatenate([th, 2 * math.pi * turns + ring])
    r = np.concatenate([r, np.full(len(ring), rc)])
    pts = np.column_stack([cx + r * np.cos(th), cy + r * np.sin(th)])
    return np.vstack([pts, [[cx, cy]]])


@dataclass
class PenLayer:
    """One pen's dots: xy (N, 2) and diameter (N,) in input pixels, its colour and name."""

    xy: np.ndarray
    diameter: np.ndarray
    colour: str = "#000000"
    name: str = "black"
    ids: np.ndarray | None = None  # the dots' ids (a style's random angles)


@dataclass
class Plot:
    """A plotter SVG and its travel: distances in mm, time in seconds."""

    svg: str
    layout: Layout
    strokes: int
    pen_down: float
    pen_up: float
    time: float
    orders: list

    def summary(self) -> str:
        m, s = divmod(int(round(self.time)), 60)
        h, m = divmod(m, 60)
        return (f"{self.strokes} strokes on {self.layout.page_w:g}x{self.layout.page_h:g} mm: "
                f"pen down {self.pen_down / 1000:.2f} m, pen up {self.pen_up / 1000:.2f} m, "
                f"about {h}:{m:02d}:{s:02d} to plot")


def pen_order(xy_mm, how: str = "tour") -> np.ndarray:
    """Stroke order of one pen's dots (int64 permutation), starting near the page origin."""
    from . import tour

    if how == "none" or len(xy_mm) < 2:
        return np.arange(len(xy_mm), dtype=np.int64)
    if how == "nearest":
        return tour.nearest_neighbour(xy_mm)
    return tour.order(xy_mm)


def stroke_vertices(diameter_mm, pen: float) -> np.ndarray:
    """int64: how many polyline vertices :func:`dot_stroke` gives each dot (vectorised)."""
    rc = 0.5 * (np.asarray(diameter_mm, np.float64) - pen)
    big = rc > 1e-9
    rcb = np.where(big, rc, 1.0)
    turns = np.maximum(np.ceil(rcb / (PITCH * pen)), 1.0)
    seg = np.maximum(12.0, np.ceil(2 * math.pi / np.sqrt(8 * 0.05 / np.maximum(rcb, 0.05))))
    return np.where(big, turns * seg + 1 + seg + 1, 2.0).astype(np.int64)


def check_strokes(diameters_mm, pen: float) -> None:
    """Refuse, before any stroke is made, a plot whose polylines would pass
    :data:`lbganim.limits.MAX_PLOT_VERTICES` (a pen far thinner than the dots)."""
    from ..limits import MAX_PLOT_VERTICES

    n = sum(float(stroke_vertices(d, pen).sum()) for d in diameters_mm)
    if n > MAX_PLOT_VERTICES:
        widest = max((float(np.max(d)) for d in diameters_mm if len(d)), default=0.0)
        raise LbganimError(f"pen width {pen:g} mm would fill the dots (up to {widest:.3g} mm wide) with "
                           f"{n:,.0f} stroke points, more than {MAX_PLOT_VERTICES:,} (an SVG of about "
                           f"{n * 12 / 2**30:.1f} GiB): use a wider pen (--pen-width) or fewer dots")


def check_plot_before(mass: float, sp, layout: Layout, pen: float, dot_scale: float = 1.0) -> None:
    """The refusal of :func:`check_strokes` before any stippling, from the density's total
    ink ``mass`` (pixel² units) and the stipple parameters ``sp``: as if every dot were of
    the largest size they allow, which gives the fewest stroke points for the ink (a
    spiral's points grow slower than its disk's area), so only a plot sure to pass the
    limit is refused."""
    from ..limits import MAX_PLOT_VERTICES

    if sp.points:
        d = math.sqrt(4.0 * mass / (math.pi * sp.points)) if mass > 0 else 0.0
        n_dots = sp.points
    else:
        d = sp.size if sp.size_model == "constant" else sp.size_max
        n_dots = mass / (math.pi / 4.0 * d * d)
    n = n_dots * float(stroke_vertices([d * layout.scale * dot_scale], pen)[0])
    if n > MAX_PLOT_VERTICES:
        raise LbganimError(f"pen width {pen:g} mm would fill about {n_dots:,.0f} dots of up to "
                           f"{d * layout.scale * dot_scale:.3g} mm with at least {n:,.0f} stroke points, "
                           f"more than {MAX_PLOT_VERTICES:,}: use a wider pen (--pen-width) or fewer dots")


def _fmt(v: float) -> str:
    s = f"{v:.2f}".rstrip("0").rstrip(".")
    return "0" if s == "-0" else s


def plot(layers: list[PenLayer], width, height, params: PlotterParams = PlotterParams(), *,
         dot_scale=1.0, title="lbganim stipple", progress=None, style=None) -> Plot:
    """Lay out the pens' dots on the page, order each pen's strokes, write the SVG.

    ``style`` (:class:`lbganim.styles.Style`): dashes and glyphs filled with pen strokes,
    or the line as one closed stroke per pen (:mod:`lbganim.styles.plot`)."""
    from ..render import xml_text
    from . import tour

    lay = fit(width, height, params)
    pen = params.pen_width
    check_strokes([np.asarray(layer.diameter, np.float64) * lay.scale * dot_scale for layer in layers], pen)
    groups, orders = [], []
    down = up = 0.0
    strokes = 0
    for li, layer in enumerate(layers, 1):
        xy = lay.to_mm(np.asarray(layer.xy, np.float64).reshape(-1, 2))
        dmm = np.asarray(layer.diameter, np.float64) * lay.scale * dot_scale
        if style is not None and style.kind == "line":
            # one closed stroke through every dot: no pen-up within the pen
            order = style.line(np.asarray(layer.xy, np.float64).reshape(-1, 2), layer.diameter,
                               layer.ids, li - 1) if len(xy) else np.zeros(0, np.int64)
            orders.append(order)
            pts = np.vstack([xy[order], xy[order[:1]]]) if len(order) else np.zeros((0, 2))
            paths = []
            if len(pts):
                down += float(np.hypot(*np.diff(pts, axis=0).T).sum())
                paths.append('<path d="M' + " ".join(f"{_fmt(x)},{_fmt(y)}" for x, y in pts.tolist())
                             + ' Z"/>')
                strokes += 1
        else:
            order = pen_order(xy, params.order)
            orders.append(order)
            paths = []
            if style is None:
                up += tour.travel(xy, order)
                polys = (dot_stroke(xy[i, 0], xy[i, 1], dmm[i], pen) for i in order.tolist())
            else:
                from ..styles.plot import strokes as style_strokes

                ang, shapes, index = style.geometry(np.asarray(layer.xy, np.float64).reshape(-1, 2),
                                                    layer.diameter, width, height, layer.ids, dot_scale)
                polys = style_strokes(style, xy[order], dmm[order], ang[order], pen, shapes, index[order])
            last = None
            n_paths = len(paths)
            for pts in polys:
                if style is not None and last is not None:
                    up += float(np.hypot(*(pts[0] - last)))
                last = pts[-1]
                down += float(np.hypot(*np.diff(pts, axis=0).T).sum())
                paths.append('<path d="M' + " ".join(f"{_fmt(x)},{_fmt(y)}" for x, y in pts.tolist()) + '"/>')
            strokes += len(paths) - n_paths
        label = f"{li} {layer.name}".replace('"', "'").replace("<", "").replace("&", "")
        groups.append(f'<g inkscape:groupmode="layer" inkscape:label="{label}" id="layer{li}" '
                      f'fill="none" stroke="{layer.colour}" stroke-width="{_fmt(pen)}" '
                      f'stroke-linecap="round" stroke-linejoin="round">\n' + "\n".join(paths) + "\n</g>\n")
        if progress is not None:
            progress(li)
    pw, ph = lay.page_w, lay.page_h
    svg = (f'<?xml version="1.0" encoding="UTF-8"?>\n'
           f'<svg xmlns="http://www.w3.org/2000/svg" '
           f'xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" version="1.1" '
           f'width="{_fmt(pw)}mm" height="{_fmt(ph)}mm" viewBox="0 0 {_fmt(pw)} {_fmt(ph)}">\n'
           f"<title>{xml_text(title)}</title>\n" + "".join(groups) + "</svg>\n")
    t = (down + up) / params.plot_speed + strokes * params.pen_lift
    return Plot(svg, lay, strokes, down, up, t, orders)
