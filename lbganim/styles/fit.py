"""Long and hollow shapes that keep to their cells, so that dark pictures keep their tone.

A dash or a ring of a dot's ink reaches further than the dot's disk: a dash of ratio 3
is 1.9 diameters long, a ring's outer circle 1.12 diameters wide. Where the dot's ink is
a large share of its Voronoi cell (dark tone) such a shape overlaps its neighbours, and
where shapes overlap ink is lost. So each dot's shape is fitted to its cell (the cell of
the dots alone, uniform density: area and central second moments):

- a dash is at most :data:`DASH_REACH` times its cell's extent along the stroke
  (sqrt(12 var), the length of a bar of the cell's variance along that direction) and
  never longer than ``--dash-ratio`` asks: where there is room (light tone) it has the
  requested ratio, in dark tone it gets shorter, down to a disk where the ink fills the
  cell;
- a ring's outer circle is no larger than its cell (area): its hole shrinks where the
  ink is a large share of the cell, down to none.

The ink of every shape stays exact (each is a unit shape of area pi/4 scaled by the
dot's diameter). Ratios and holes take one of :data:`LEVELS` steps (rounded down), so
the SVG writes each step's shape once.
"""
from __future__ import annotations

import math

import numpy as np

from . import shapes as S

#: steps between a disk and the requested dash ratio (or ring hole)
LEVELS = 16
#: longest dash, in its cell's extents along the stroke
DASH_REACH = 1.3


def cell_stats(xy, width, height) -> np.ndarray:
    """float64 (N, N_STATS): the Voronoi cells of the dots alone (uniform density) in a
    ``width`` x ``height`` frame (:mod:`lbganim.kernels.voronoi`'s columns), one row per
    dot (a dot outside the frame gets the cell of its nearest place inside)."""
    from ..params import StippleParams
    from ..stipple import Stippler

    h, w = max(int(round(height)), 1), max(int(round(width)), 1)
    st = Stippler(np.ones((h, w), np.float32), StippleParams(supersampling=1))
    st.set_points(np.clip(np.asarray(xy, np.float64).reshape(-1, 2), 0.0, [w, h]))
    return st.compute_stats()


def _level(t, top) -> np.ndarray:
    """int64 step of ``t`` in [0, top] (rounded down; 0 .. LEVELS)."""
    if top <= 0:
        return np.zeros(len(t), np.int64)
    return np.clip(np.floor(np.asarray(t) / top * LEVELS + 1e-9), 0, LEVELS).astype(np.int64)


def dash_ratio_of_length(ink, length, ratio) -> np.ndarray:
    """The ratio (1 .. ``ratio``) of a dash of area ``ink`` and length ``length``.

    A dash of ratio r and area A is L = r w long with w^2 (r - 1 + pi/4) = A, so
    A r^2 - L^2 r + L^2 (1 - pi/4) = 0; the larger root (no root: not even a disk of
    that ink fits, ratio 1)."""
    a = np.maximum(np.asarray(ink, np.float64), 1e-300)
    l2 = np.asarray(length, np.float64) ** 2
    disc = l2 * l2 - 4.0 * a * l2 * (1.0 - math.pi / 4)
    r = np.where(disc > 0, (l2 + np.sqrt(np.maximum(disc, 0.0))) / (2.0 * a), 1.0)
    return np.clip(r, 1.0, max(float(ratio), 1.0))


def dash_levels(stats, diameter, angle, ratio) -> np.ndarray:
    """int64 (N,) step of each dot's dash (0: a disk, LEVELS: ``ratio``)."""
    from ..kernels import voronoi as V

    co, si = np.cos(angle), np.sin(angle)
    var = stats[:, V.IXX] * co * co + 2.0 * stats[:, V.IXY] * co * si + stats[:, V.IYY] * si * si
    extent = np.sqrt(12.0 * np.maximum(var, 0.0))
    ink = math.pi / 4 * np.asarray(diameter, np.float64) ** 2
    r = dash_ratio_of_length(ink, DASH_REACH * extent, ratio)
    return _level(r - 1.0, max(float(ratio), 1.0) - 1.0)


def ring_levels(stats, diameter, hole=S.RING_HOLE) -> np.ndarray:
    """int64 (N,) step of each dot's ring hole (0: none, LEVELS: ``hole``): the outer
    circle, pi R^2 = ink / (1 - q^2), no larger than the cell, q <= sqrt(1 - ink / area)."""
    from ..kernels import voronoi as V

    ink = math.pi / 4 * np.asarray(diameter, np.float64) ** 2
    area = np.maximum(stats[:, V.AREA], 1e-300)
    q = np.minimum(hole, np.sqrt(np.maximum(1.0 - ink / area, 0.0)))
    return _level(q, hole)


def dash_family(ratio) -> tuple:
    """The dash of every step, 0 (a disk) .. LEVELS (``ratio``)."""
    top = max(float(ratio), 1.0)
    return tuple(S.dash(1.0 + (top - 1.0) * k / LEVELS) for k in range(LEVELS + 1))


def ring_family(hole=S.RING_HOLE) -> tuple:
    """The ring of every step, 0 (no hole) .. LEVELS (``hole``)."""
    return tuple(S.ring(hole * k / LEVELS) for k in range(LEVELS + 1))
