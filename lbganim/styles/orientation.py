"""Stroke directions: along the contours of the darkness, the dot's cell, fixed, or random.

``structure``: the structure tensor of the dots' own ink density (each dot's ink splatted
on a grid of half a dot spacing, smoothed over 0.75 spacings), its gradient products
smoothed over 3 spacings; a stroke lies along the eigenvector of the smaller eigenvalue,
i.e. along the edges and contours of the darkness. Where the picture is flat the tensor
is no more than the dots' own discreteness and its direction is noise, so a weak fixed
tensor about that strong (45 degrees) is added: flat areas get parallel strokes that
stay put, and a dot's stroke turns only where the picture has structure. The field is
a smooth function of the dots alone, so a video whose dots move a little turns its
strokes a little, and a points file re-rendered later gets the same strokes.

``cell``: the long axis of the dot's Voronoi cell (its central second moments, of the
cell's geometry). ``random``: an angle hashed from the dot's id. A number: that angle.
Angles are radians from +x towards +y (image axes, y down).
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import LbganimError

MODES = ("structure", "cell", "random")

#: density grid step and smoothing radii, in mean dot spacings
GRID = 0.5
SIGMA_DENSITY = 0.75
SIGMA_TENSOR = 3.0
#: weight of the fixed direction in units of (density / spacing)^2 (grid units): a flat
#: stipple's own tensor trace averages 0.016 of that (measured on 2.5 px dots); at this
#: weight 0.05 px of jitter turns the strokes of a flat stipple by 0.7 degrees (95th
#: percentile) while strokes on stripes keep within 3 degrees of them (median)
NOISE = 0.016
#: stroke angle where the picture is flat (degrees from +x)
DEFAULT_DEG = 45.0


def parse(text: str):
    """A mode name, or a float angle in degrees; a one-line error otherwise."""
    t = str(text).strip().lower()
    if t in MODES:
        return t
    try:
        v = float(t)
    except ValueError:
        raise LbganimError(f"unknown stroke orientation {text!r} (structure, cell, random or an angle "
                           f"in degrees)") from None
    if not math.isfinite(v):
        raise LbganimError(f"stroke orientation {text!r} must be a finite angle")
    return v


def _hash_angle(ids) -> np.ndarray:
    """A fixed pseudo-random angle per id (splitmix64), so a dot keeps it in every frame."""
    z = np.asarray(ids, np.uint64) + np.uint64(0x9E3779B97F4A7C15)
    with np.errstate(over="ignore"):
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(11)).astype(np.float64) * (math.pi / float(1 << 53))


def _blur(a, sigma):
    import cv2

    return cv2.GaussianBlur(a, (0, 0), sigmaX=float(sigma), borderType=cv2.BORDER_REPLICATE)


def _sample(grid, u):
    """Bilinear samples of ``grid`` (gh, gw) at grid coordinates ``u`` (N, 2) = (x, y)."""
    gh, gw = grid.shape
    x = np.clip(u[:, 0], 0, gw - 1)
    y = np.clip(u[:, 1], 0, gh - 1)
    x0 = np.minimum(np.floor(x).astype(np.int64), gw - 2)
    y0 = np.minimum(np.floor(y).astype(np.int64), gh - 2)
    fx, fy = x - x0, y - y0
    return ((grid[y0, x0] * (1 - fx) + grid[y0, x0 + 1] * fx) * (1 - fy)
            + (grid[y0 + 1, x0] * (1 - fx) + grid[y0 + 1, x0 + 1] * fx) * fy)


def structure_tensor(xy, diameter, width, height):
    """(Jxx, Jxy, Jyy, floor) float64 (N,) at each dot: the structure tensor of the dots'
    ink density (grid units) and the strength of a flat stipple's own noise there."""
    n = len(xy)
    spacing = math.sqrt(width * height / max(n, 1))
    g = max(GRID * spacing, 1.0)
    gw, gh = int(math.ceil(width / g)) + 2, int(math.ceil(height / g)) + 2
    ink = math.pi / 4 * np.asarray(diameter, np.float64) ** 2 / (g * g)
    # bilinear splat of each dot's ink (grid nodes at (i + 0.5) * g)
    u = np.asarray(xy, np.float64) / g - 0.5
    i0 = np.clip(np.floor(u).astype(np.int64), 0, [gw - 2, gh - 2])
    f = np.clip(u - i0, 0.0, 1.0)
    rho = np.zeros((gh, gw))
    for dx in (0, 1):
        for dy in (0, 1):
            wgt = (f[:, 0] if dx else 1 - f[:, 0]) * (f[:, 1] if dy else 1 - f[:, 1])
            np.add.at(rho, (i0[:, 1] + dy, i0[:, 0] + dx), ink * wgt)
    s = spacing / g
    rho = _blur(rho, SIGMA_DENSITY * s)
    gy, gx = np.gradient(rho)
    comps = [_blur(a, SIGMA_TENSOR * s) for a in (gx * gx, gx * gy, gy * gy)]
    at = [_sample(c, u) for c in comps]
    # the tensor a flat field of dots has from their discreteness alone grows with the
    # local ink: (density / spacing)^2 times a constant measured on flat stipples
    floor = NOISE * (_sample(rho, u) / s) ** 2
    return at[0], at[1], at[2], floor


def cell_moments(xy, width, height):
    """(Ixx, Ixy, Iyy) float64 (N,): each dot's Voronoi cell's central second moments
    (uniform density: the cell's geometry alone)."""
    from ..kernels import voronoi as V
    from .fit import cell_stats

    n = len(xy)
    if n == 0:
        z = np.zeros(0)
        return z, z, z
    stats = cell_stats(xy, width, height)
    return stats[:, V.IXX].copy(), stats[:, V.IXY].copy(), stats[:, V.IYY].copy()


def _axis(a, b, c) -> np.ndarray:
    """Angle of the major axis of the symmetric tensor [[a, b], [b, c]]."""
    return 0.5 * np.arctan2(2 * b, a - c)


#: the ``cell`` mode's angle from a cell's moments (Ixx, Ixy, Iyy)
cell_axis = _axis


def angles(xy, diameter, width, height, mode, ids=None) -> np.ndarray:
    """float64 (N,) stroke angles in radians from +x towards +y (image axes).

    ``mode``: from :func:`parse`. ``ids`` (stable dot ids) seed ``random``.
    """
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    n = len(xy)
    if n == 0:
        return np.zeros(0)
    if not isinstance(mode, str):
        return np.full(n, math.radians(float(mode)))
    if mode == "random":
        return _hash_angle(np.arange(n) if ids is None else ids)
    if mode == "cell":
        return _axis(*cell_moments(xy, width, height))
    jxx, jxy, jyy, floor = structure_tensor(xy, diameter, width, height)
    # the stroke runs across the gradient: the tensor turned a quarter; where the picture
    # is flat a weak fixed direction (about the tensor of the dots' own noise) wins
    a, b, c = _stroke_tensor(jxx, jxy, jyy)
    t = math.radians(DEFAULT_DEG)
    a = a + floor * math.cos(t) ** 2
    b = b + floor * math.cos(t) * math.sin(t)
    c = c + floor * math.sin(t) ** 2
    return _axis(a, b, c)


def _stroke_tensor(jxx, jxy, jyy):
    """The gradient tensor turned a quarter: same strength, major axis along the contour."""
    return jyy, -jxy, jxx
