"""Dot sizes: each cell's dot diameter by the size model (paper 4.1, 4.2) and its ink."""
from __future__ import annotations

import math

import numpy as np

from ..errors import LbganimError
from ..kernels import voronoi as V
from ..params import StippleParams


def cell_diameters(stats: np.ndarray, params: StippleParams, width: float, height: float,
                   scale: float = 1.0, image_variance: float = 1.0) -> np.ndarray:
    """Dot diameter of every cell from its statistics, by the size model (paper 4.1, 4.2).

    ``scale`` multiplies every size (used to reach a target point count);
    ``image_variance`` is the darkness variance of the whole image (variance model).
    """
    model = params.size_model
    n = len(stats)
    if model == "constant":
        return np.full(n, params.size * scale)
    lo, hi = params.size_min * scale, params.size_max * scale
    area = np.maximum(stats[:, V.AREA], 1e-12)
    mean = stats[:, V.MASS] / area
    if model == "greyscale":
        # larger dots in dark areas, by the square root of the mean darkness (authors' demo)
        t = np.sqrt(np.clip(mean, 0.0, 1.0))
    elif model == "variance":
        # a cell's darkness variance relative to the whole image's, so lambda keeps the
        # paper's range (0.05-0.8) whatever the image's contrast
        var = np.maximum(stats[:, V.RHO2] - mean * mean, 0.0) / max(image_variance, 1e-12)
        with np.errstate(divide="ignore"):
            t = np.sqrt(params.variance_lambda / var)
        t = np.clip(np.nan_to_num(t, nan=1.0, posinf=1.0), 0.0, 1.0)
    elif model == "radial":
        fx, fy, radius = focus_radius(params, width, height)
        d = np.hypot(stats[:, V.CX] - fx, stats[:, V.CY] - fy)
        t = np.clip(d / radius, 0.0, 1.0)
    elif model == "map":
        t = np.clip(stats[:, V.MAP], 0.0, 1.0)
    else:  # guarded by StippleParams
        raise LbganimError(f"unknown size model {model!r}")
    return lo + t * (hi - lo)


def focus_radius(params: StippleParams, width: float, height: float) -> tuple:
    """(fx, fy, radius) of the radial size model: the focus (default the centre) and the
    distance at which dots reach size_max (default half the diagonal)."""
    fx, fy = params.focus if params.focus is not None else (width / 2, height / 2)
    radius = params.radius if params.radius is not None else 0.5 * math.hypot(width, height)
    return fx, fy, radius


def ink(diameter: np.ndarray) -> np.ndarray:
    """Ink of a dot: its area pi d^2 / 4 (docs/formats.md)."""
    return np.pi * 0.25 * diameter * diameter
