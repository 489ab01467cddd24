"""Pen strokes of styled dots for the plotter SVG (mm): each dash, glyph or the line as
polylines a pen of a given width fills them with.

- a dash: strokes along its axis, side by side at most 0.9 pen widths apart, joined end
  to end (one pen-down), each as long as the dash is at that offset less the pen's
  round tip; a dash no wider than the pen is one stroke on its axis;
- a glyph: its outline shrunk towards its centre by 0.9 pen widths a turn, the turns
  joined into one stroke (the ring stops at its hole);
- a glyph file of several contours (holes, islands): hatched, strokes along the glyph's
  x axis at most 0.9 pen widths apart, each inside the fill (non-zero winding of the
  contours, which the reader wound as the file's fill rule says) and half a pen width
  short of its edges; consecutive strokes joined where the join crosses no edge, so a
  stroke never crosses a hole;
- the line: one closed polyline through every dot in tour order, no pen-up at all (the
  pen's width is fixed, so the dots' density alone carries the tone).
"""
from __future__ import annotations

import math

import numpy as np

from ..plotter.svg import PITCH


def dash_stroke(cx, cy, length, width, angle, pen) -> np.ndarray:
    """float64 (K, 2) polyline filling a round-ended stroke (mm) with a pen."""
    r = 0.5 * width
    h = 0.5 * (length - width)  # half the straight part
    co, si = math.cos(angle), math.sin(angle)
    rc = r - 0.5 * pen  # the pen centre's reach across the axis
    if rc <= 1e-9:
        offs = np.zeros(1)
    else:
        k = max(math.ceil(2 * rc / (PITCH * pen)), 1)
        offs = np.linspace(-rc, rc, k + 1)
    pts = []
    for j, o in enumerate(offs.tolist()):
        half = h + math.sqrt(max((r - 0.5 * pen) ** 2 - o * o, 0.0))
        a, b = (-half, half) if j % 2 == 0 else (half, -half)
        pts.append((a, o))
        pts.append((b, o))
    p = np.asarray(pts)
    return np.column_stack([cx + co * p[:, 0] - si * p[:, 1], cy + si * p[:, 0] + co * p[:, 1]])


def glyph_stroke(shape, cx, cy, size, angle, pen) -> np.ndarray:
    """float64 (K, 2) polyline filling a glyph of diameter ``size`` (mm) with a pen."""
    rho = 0.5 * size  # the radius of the disk of the same area
    outline = shape.contours[0]
    hole = 0.0
    if len(shape.contours) > 1:  # the ring: the inner contour's reach relative to the outer
        hole = float(np.hypot(*shape.contours[1].T).max() / np.hypot(*outline.T).max())
    if rho <= 0.5 * pen:
        return np.array([[cx, cy], [cx, cy]])
    first = 1.0 - 0.5 * pen / rho
    step = PITCH * pen / rho
    lo = hole + 0.5 * pen / rho if hole else 0.0
    scales = np.arange(first, lo, -step) if first > lo else np.array([max(first, lo)])
    co, si = math.cos(angle), math.sin(angle)
    ring = np.vstack([outline, outline[:1]])
    parts = [ring * s for s in scales.tolist()]
    if not hole:
        parts.append(np.zeros((1, 2)))
    p = np.vstack(parts) * size
    return np.column_stack([cx + co * p[:, 0] - si * p[:, 1], cy + si * p[:, 0] + co * p[:, 1]])


def _crosses(p, q, a, b) -> bool:
    """Whether segment p-q properly crosses any of the edges a[k]-b[k]."""
    def side(o, u, v):
        return (u[..., 0] - o[..., 0]) * (v[..., 1] - o[..., 1]) - (u[..., 1] - o[..., 1]) * (v[..., 0] - o[..., 0])

    d1, d2 = side(a, b, p), side(a, b, q)
    d3, d4 = side(p, q, a), side(p, q, b)
    return bool(np.any((d1 * d2 < 0) & (d3 * d4 < 0)))


def hatch_strokes(shape, cx, cy, size, angle, pen, cache=None) -> list:
    """Polylines (mm) filling a glyph of several contours (holes, islands) of diameter
    ``size``: the fill by the non-zero rule, hatched along the glyph's x axis. ``cache``
    (a dict) keeps the unturned polylines of each (shape, size) for the next dot."""
    key = (id(shape), float(size), float(pen))
    polys = None if cache is None else cache.get(key)
    if polys is None:
        polys = _hatch(shape, size, pen)
        if cache is not None:
            cache[key] = polys
    co, si = math.cos(angle), math.sin(angle)
    return [np.column_stack([cx + co * p[:, 0] - si * p[:, 1], cy + si * p[:, 0] + co * p[:, 1]]) for p in polys]


def _hatch(shape, size, pen) -> list:
    cs = [np.asarray(c, np.float64) * size for c in shape.contours]
    a = np.vstack(cs)
    b = np.vstack([np.roll(c, -1, axis=0) for c in cs])
    ylo, yhi = a[:, 1].min() + 0.5 * pen, a[:, 1].max() - 0.5 * pen
    if yhi > ylo:
        k = max(math.ceil((yhi - ylo) / (PITCH * pen)), 1)
        ys = np.linspace(ylo, yhi, k + 1)
    else:
        ys = np.array([0.5 * (a[:, 1].min() + a[:, 1].max())])
    rows = []
    for y in ys.tolist():
        up = (a[:, 1] <= y) & (b[:, 1] > y)
        down = (b[:, 1] <= y) & (a[:, 1] > y)
        hit = up | down
        t = (y - a[hit, 1]) / (b[hit, 1] - a[hit, 1])
        xs = a[hit, 0] + t * (b[hit, 0] - a[hit, 0])
        wind = np.where(up[hit], 1, -1)
        o = np.argsort(xs, kind="stable")
        xs, run = xs[o], np.cumsum(wind[o])
        spans = []
        for j in range(len(xs) - 1):  # inside between crossing j and j + 1 where the winding is not 0
            if run[j] != 0 and xs[j + 1] > xs[j]:
                lo, hi = xs[j] + 0.5 * pen, xs[j + 1] - 0.5 * pen
                if hi < lo:
                    lo = hi = 0.5 * (xs[j] + xs[j + 1])
                spans.append((lo, hi))
        rows.append([(np.array([lo, y]), np.array([hi, y])) for lo, hi in spans])
    polys = []
    for r0 in range(len(rows)):
        while rows[r0]:
            lo, hi = rows[r0].pop(0)
            cur = [lo, hi]
            r = r0 + 1
            while r < len(rows) and rows[r]:
                end = cur[-1]
                best = None
                for j, (u, v) in enumerate(rows[r]):
                    for near, far in ((u, v), (v, u)):
                        dist = float(np.hypot(*(near - end)))
                        if (best is None or dist < best[0]) and not _crosses(end, near, a, b):
                            best = (dist, j, near, far)
                if best is None:
                    break
                rows[r].pop(best[1])
                cur += [best[2], best[3]]
                r += 1
            polys.append(np.asarray(cur))
    return polys


def _holed(shape) -> bool:
    """A glyph file's shape of several contours (the built-in ring has its own fill)."""
    return len(shape.contours) > 1 and shape.name != "ring"


def strokes(style, xy_mm, d_mm, angles, pen, shapes=None, index=None) -> list:
    """Polylines (mm) in the dots' order (dashes and glyphs): one per dot, or a few for
    a glyph file of several contours. Dot i is ``shapes[index[i]]`` (the fitted shapes
    of :meth:`lbganim.styles.Style.geometry`; default the style's own shape)."""
    out = []
    n = len(d_mm)
    if shapes is None:
        shapes, index = (style.shape,), np.zeros(n, np.int64)
    index = np.asarray(index, np.int64)
    if style.kind == "dashes":
        from .shapes import UNIT_AREA

        ratios = np.array([max(sh.ratio, 1.0) for sh in shapes])[index] if n else np.zeros(0)
        for (x, y), d, a, ratio in zip(xy_mm.tolist(), d_mm.tolist(), angles.tolist(), ratios.tolist()):
            w = math.sqrt(UNIT_AREA / (ratio - 1.0 + math.pi / 4)) * d
            out.append(dash_stroke(x, y, ratio * w, w, a, pen))
        return out
    cache = {}  # the dots of one size share their hatching (the constant size model: all)
    for (x, y), d, a, k in zip(xy_mm.tolist(), d_mm.tolist(), angles.tolist(), index.tolist()):
        if _holed(shapes[k]):
            out.extend(hatch_strokes(shapes[k], x, y, d, a, pen, cache))
        else:
            out.append(glyph_stroke(shapes[k], x, y, d, a, pen))
    return out

