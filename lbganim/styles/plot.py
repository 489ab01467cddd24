"""Pen strokes of styled dots for the plotter SVG (mm): each dash, glyph or the line as
polylines a pen of a given width fills them with.

- a dash: strokes along its axis, side by side at most 0.9 pen widths apart, joined end
  to end (one pen-down), each as long as the dash is at that offset less the pen's
  round tip; a dash no wider than the pen is one stroke on its axis;
- a glyph: its outline shrunk towards its centre by 0.9 pen widths a turn, the turns
  joined into one stroke (a glyph with a hole, the ring, stops at the hole);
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


def strokes(style, xy_mm, d_mm, angles, pen) -> list:
    """One polyline (mm) per dot, in the dots' order (dashes and glyphs)."""
    out = []
    if style.kind == "dashes":
        from .shapes import UNIT_AREA

        ratio = style.dash_ratio
        w_unit = math.sqrt(UNIT_AREA / (ratio - 1.0 + math.pi / 4))
        for (x, y), d, a in zip(xy_mm.tolist(), d_mm.tolist(), angles.tolist()):
            w = w_unit * d
            out.append(dash_stroke(x, y, ratio * w, w, a, pen))
        return out
    for (x, y), d, a in zip(xy_mm.tolist(), d_mm.tolist(), angles.tolist()):
        out.append(glyph_stroke(style.shape, x, y, d, a, pen))
    return out

