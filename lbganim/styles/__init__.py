"""Drawing styles beyond round dots: dashes, glyphs and one continuous line.

Every style keeps each dot's ink (its disk's area, pi d^2 / 4): a dash or glyph is a unit
shape of area pi/4 (:mod:`.shapes`) scaled by the dot's diameter and turned by the
orientation field (:mod:`.orientation`); the line (:mod:`.line`) gives each dot the two
half-edges of the closed tour next to it, as wide as its ink needs. ``dots`` is not a
style object: the round-dot renderer draws it, unchanged.

:func:`make` builds a :class:`Style` from the render parameters; its ``raster`` and
``svg`` take the same arguments as :func:`lbganim.render.raster` / ``svg`` plus the dots'
ids (for ``random`` angles and the line's repair between frames). Dashes and the ring are
fitted to their dots' cells (:mod:`.fit`): shorter dashes and smaller holes in dark tone.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import LbganimError
from . import orientation as O
from . import shapes as S

NAMES = ("dots", "dashes", *S.BUILTIN, "line")


def parse(style: str):
    """(kind, shape-or-None): kind in dots / dashes / glyph / line; one-line errors."""
    s = str(style).strip()
    if s in ("dots", "dashes", "line"):
        return s, None
    if s in S.BUILTIN:
        return "glyph", S.builtin(s)
    if s.startswith("glyph:"):
        return "glyph", S.read_glyph(s[len("glyph:"):])
    raise LbganimError(f"unknown style {style!r} (choose from {', '.join(NAMES)}, or glyph:FILE.svg)")


def check_style(style: str, orientation: str) -> None:
    parse(style)
    O.parse(orientation)


def make(rp):
    """The :class:`Style` of RenderParams ``rp``, or None for round dots."""
    if getattr(rp, "style", "dots") == "dots":
        return None
    return Style(rp.style, rp.stroke_orientation, rp.dash_ratio)


class Style:
    """A drawing style: raster and SVG of a frame's dots. Holds the line's tour between
    frames (one per ``layer`` key), so one object should draw one sequence."""

    def __init__(self, style: str = "dashes", orientation: str = "structure", dash_ratio: float = 3.0):
        self.name = str(style)
        self.kind, shape = parse(style)
        self.orientation = O.parse(orientation)
        self.dash_ratio = float(dash_ratio)
        self.shape = S.dash(dash_ratio) if self.kind == "dashes" else shape
        self.family = None  # the fitted steps of a dash or the ring (.fit), from a disk up
        if self.kind == "dashes":
            from .fit import dash_family

            self.family = dash_family(self.dash_ratio)
        elif self.kind == "glyph" and shape is not None and shape.name == "ring" and _is_builtin(style):
            from .fit import ring_family

            self.family = ring_family()
        self._lines = {}

    # -- geometry ------------------------------------------------------------------------
    def angles(self, xy, diameter, width, height, ids=None):
        if self.kind == "glyph" and self.orientation == "structure" and self.shape.name in ("ring",):
            return np.zeros(len(xy))  # a round glyph: no direction to show
        return O.angles(xy, diameter, width, height, self.orientation, ids)

    def geometry(self, xy, diameter, width, height, ids=None, dot_scale=1.0):
        """(angles, shapes, index): each dot's angle and its shape ``shapes[index[i]]``
        (dashes and glyphs), fitted to the cells of dots drawn ``dot_scale`` times
        ``diameter`` wide (input pixels)."""
        xy = np.asarray(xy, np.float64).reshape(-1, 2)
        if self.family is None or len(xy) == 0:
            return self.angles(xy, diameter, width, height, ids), (self.shape,), np.zeros(len(xy), np.int64)
        from . import fit
        from ..kernels import voronoi as V

        stats = fit.cell_stats(xy, width, height)
        if isinstance(self.orientation, str) and self.orientation == "cell":
            # the angles of the same cells (O.angles would compute them again)
            ang = O.cell_axis(stats[:, V.IXX], stats[:, V.IXY], stats[:, V.IYY])
        else:
            ang = self.angles(xy, diameter, width, height, ids)
        d = np.asarray(diameter, np.float64) * dot_scale
        if self.kind == "dashes":
            return ang, self.family, fit.dash_levels(stats, d, ang, self.dash_ratio)
        return ang, self.family, fit.ring_levels(stats, d)

    def line(self, xy, diameter, ids=None, layer=0):
        """The closed tour through the dots (int64 (N,)), repaired from the last call's."""
        from .line import LineState

        st = self._lines.get(layer)
        if st is None:
            st = self._lines[layer] = LineState()
        return st.update(xy, ids)

    # -- drawing -------------------------------------------------------------------------
    def polygons(self, xy, diameter, width, height, *, ids=None, scale=1.0, dot_scale=1.0, layer=0):
        """(verts, cstart, dstart) in output pixels (``scale`` per input pixel)."""
        from .raster import place, place_family

        xy = np.asarray(xy, np.float64).reshape(-1, 2)
        d = np.asarray(diameter, np.float64) * dot_scale
        if self.kind == "line":
            from .line import pieces

            tour = self.line(xy, diameter, ids, layer)
            return pieces(xy * scale, d * scale, tour)
        ang, shapes, index = self.geometry(xy, diameter, width, height, ids, dot_scale)
        if len(shapes) == 1:
            return place(self.shape, xy * scale, d * scale, ang)
        return place_family(shapes, index, xy * scale, d * scale, ang)

    def raster(self, xy, diameter, width, height, *, ids=None, scale=1.0, dot_scale=1.0, layer=0):
        """uint8 (round(H*scale), round(W*scale)) image, black on white."""
        from .raster import draw_polygons

        w = max(int(round(width * scale)), 1)
        h = max(int(round(height * scale)), 1)
        if len(xy) == 0:
            return np.full((h, w), 255, np.uint8)
        return draw_polygons(*self.polygons(xy, diameter, width, height, ids=ids, scale=scale,
                                            dot_scale=dot_scale, layer=layer), w, h)

    def svg_body(self, xy, diameter, width, height, *, ids=None, dot_scale=1.0, layer=0,
                 prefix="s") -> tuple[str, str]:
        """(defs, body): the shape once in ``<defs>`` and one ``<use>`` per dot, or the
        line as one closed path."""
        from .svg import line_path, uses, uses_family

        xy = np.asarray(xy, np.float64).reshape(-1, 2)
        d = np.asarray(diameter, np.float64) * dot_scale
        if self.kind == "line":
            tour = self.line(xy, diameter, ids, layer)
            return "", line_path(xy, d, tour)
        ang, shapes, index = self.geometry(xy, diameter, width, height, ids, dot_scale)
        if len(shapes) == 1:
            return uses(self.shape, xy, d, ang, f"{prefix}{layer}")
        return uses_family(shapes, index, xy, d, ang, f"{prefix}{layer}")

    def svg(self, xy, diameter, width, height, *, ids=None, dot_scale=1.0, title="lbganim stipple") -> str:
        from ..render import xml_text

        defs, body = self.svg_body(xy, diameter, width, height, ids=ids, dot_scale=dot_scale)
        return (f'<?xml version="1.0" encoding="UTF-8"?>\n'
                f'<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" '
                f'version="1.1" width="{width}" height="{height}" viewBox="0 0 {width} {height}">\n'
                f"<title>{xml_text(title)}</title>\n" + defs +
                f'<rect width="{width}" height="{height}" fill="white"/>\n<g fill="black">\n'
                + body + "</g>\n</svg>\n")


def _is_builtin(style) -> bool:
    """Whether ``style`` names a built-in glyph (not a glyph file)."""
    return str(style).strip() in S.BUILTIN


def ink_of(diameter) -> np.ndarray:
    """The ink (area) of each dot: pi d^2 / 4."""
    return math.pi / 4 * np.asarray(diameter, np.float64) ** 2
