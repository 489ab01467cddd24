"""Stroke directions: along the contours of the darkness, the dot's cell, fixed, or random.

``structure``: the structure tensor of the dots' own ink density (each dot's ink splatted
on a grid of half a dot spacing, smoothed over 1.5 spacings), its gradient products
smoothed over 3 spacings; a stroke lies along the eigenvector of the smaller eigenvalue,
i.e. along the edges and contours of the darkness. Where the picture is flat the tensor
is weak and its direction noise, so a weak tensor of the cells' own second moments (in
``structure`` mode scaled to a few percent of the picture's typical structure) takes
over there: the stroke follows the cell's long axis, and where the cell is round too a
fixed 45 degrees. The field is a smooth function of the dots alone, so a video whose
dots move a little turns its strokes a little, and a points file re-rendered later
gets the same strokes.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import LbganimError

MODES = ("structure", "cell", "random")

#: density grid step and smoothing radii, in mean dot spacings
GRID = 0.5
SIGMA_DENSITY = 1.5
SIGMA_TENSOR = 3.0
#: weight of the flat-region fallback against the picture's mean structure (trace)
FLAT = 0.05
#: stroke angle where both the picture and the cell are round (degrees from +x)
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


def structure_tensor(xy, diameter, width, height):
    """(Jxx, Jxy, Jyy) float64 (N,) at each dot, and the mean trace over the grid."""
    from scipy import ndimage

    n = len(xy)
    spacing = math.sqrt(width * height / max(n, 1))
    g = max(GRID * spacing, 1.0)
    gw, gh = int(math.ceil(width / g)) + 1, int(math.ceil(height / g)) + 1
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
    rho = ndimage.gaussian_filter(rho, SIGMA_DENSITY * s, mode="nearest")
    gy, gx = np.gradient(rho)
    comps = [ndimage.gaussian_filter(a, SIGMA_TENSOR * s, mode="nearest") for a in (gx * gx, gx * gy, gy * gy)]
    coords = [u[:, 1], u[:, 0]]
    at = [ndimage.map_coordinates(c, coords, order=1, mode="nearest") for c in comps]
    return at[0], at[1], at[2], float(np.mean(comps[0] + comps[2]))


def cell_moments(xy, width, height):
    """(Ixx, Ixy, Iyy) float64 (N,): each dot's Voronoi cell's central second moments
    (uniform density: the cell's geometry alone)."""
    from ..params import StippleParams
    from ..stipple import Stippler
    from ..kernels import voronoi as V

    n = len(xy)
    if n == 0:
        z = np.zeros(0)
        return z, z, z
    st = Stippler(np.ones((int(height), int(width)), np.float32), StippleParams(supersampling=1))
    st.set_points(np.asarray(xy, np.float64))
    stats = st.compute_stats()
    return stats[:, V.IXX].copy(), stats[:, V.IXY].copy(), stats[:, V.IYY].copy()


def _axis(a, b, c) -> np.ndarray:
    """Angle of the major axis of the symmetric tensor [[a, b], [b, c]]."""
    return 0.5 * np.arctan2(2 * b, a - c)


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
    ixx, ixy, iyy = cell_moments(xy, width, height)
    if mode == "cell":
        return _axis(ixx, ixy, iyy)
    jxx, jxy, jyy, mean_tr = structure_tensor(xy, diameter, width, height)
    # the stroke runs across the gradient: the tensor's minor axis, i.e. the major axis
    # of (trace I - J); the cell's moments (normalised to unit trace) and a fixed
    # direction fill in where the picture is flat
    tr = jxx + jyy
    ca, cb, cc = _stroke_tensor(jxx, jxy, jyy, tr)
    it = np.maximum(ixx + iyy, 1e-300)
    anis = np.hypot(ixx - iyy, 2 * ixy) / it  # 0 round .. 1 a line
    w_cell = FLAT * mean_tr * np.clip(anis / 0.2, 0.0, 1.0)
    w_fix = 0.2 * FLAT * mean_tr + 1e-300
    t = math.radians(DEFAULT_DEG)
    a = ca + w_cell * ixx / it + w_fix * math.cos(t) ** 2
    b = cb + w_cell * ixy / it + w_fix * math.cos(t) * math.sin(t)
    c = cc + w_cell * iyy / it + w_fix * math.sin(t) ** 2
    return _axis(a, b, c)


def _stroke_tensor(jxx, jxy, jyy, tr):
    """The gradient tensor turned a quarter: same strength, major axis along the contour."""
    return jyy, -jxy, jxx
