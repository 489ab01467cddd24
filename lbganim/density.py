"""Any input image to a C-contiguous float32 darkness map (docs/formats.md: density and ink).

Darkness rho = 1 - grey, optionally raised to a gamma, floored at epsilon so white
areas still carry a little ink (the paper's "minimal grey level", section 3.3).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import LbganimError
from .io.image import read_image, to_grey  # noqa: F401 - the one reader and grey, re-exported
from .limits import STIPPLE_BYTES_PER_PIXEL
from .params import DensityParams


def darkness_table(params: DensityParams = DensityParams()) -> np.ndarray:
    """Darkness of the 256 grey levels of an 8-bit frame (the fast path of animations)."""
    return darkness(np.arange(256, dtype=np.float32) / 255.0, params)


def darkness(grey: np.ndarray, params: DensityParams = DensityParams()) -> np.ndarray:
    """float32 (H, W) C-contiguous darkness map in [epsilon, 1]."""
    g = np.asarray(grey, dtype=np.float32)
    rho = g if params.invert else 1.0 - g
    if params.gamma != 1.0:
        rho = np.power(rho, np.float32(params.gamma))
    return np.ascontiguousarray(np.maximum(rho, np.float32(params.epsilon)), dtype=np.float32)


def check_density(rho) -> np.ndarray:
    """Validate a density given directly (API users): 2-D, finite, non-negative, some ink."""
    a = np.asarray(rho)
    if a.ndim != 2 or a.shape[0] == 0 or a.shape[1] == 0:
        raise LbganimError(f"density must be a non-empty 2-D array (got shape {a.shape})")
    if not np.issubdtype(a.dtype, np.number):
        raise LbganimError(f"density must be numeric (got {a.dtype})")
    lo, hi = float(np.min(a)), float(np.max(a))  # NaN propagates through both
    if not (np.isfinite(lo) and np.isfinite(hi)):
        raise LbganimError("density contains NaN or infinite values")
    if lo < 0:
        raise LbganimError("density has negative values")
    if hi <= 0:
        raise LbganimError("density is zero everywhere: nothing to stipple")
    out = np.ascontiguousarray(a, dtype=np.float32)
    # readers hand out read-only buffers; one writable dtype keeps one compiled kernel
    return out if out.flags.writeable else out.copy()


def load_density(source, params: DensityParams = DensityParams()) -> np.ndarray:
    """Darkness map from a path or an image array (see :func:`to_grey`)."""
    img = read_image(source, work_per_pixel=STIPPLE_BYTES_PER_PIXEL) \
        if isinstance(source, (str, Path)) else source
    return darkness(to_grey(img), params)


def load_map(source, shape) -> np.ndarray:
    """A size map image as float32 brightness in [0, 1], resized to ``shape`` (H, W)."""
    import cv2

    img = read_image(source, work_per_pixel=8) if isinstance(source, (str, Path)) else source
    g = to_grey(img)
    if g.shape != tuple(shape):
        g = cv2.resize(g, (shape[1], shape[0]), interpolation=cv2.INTER_LINEAR)
    return np.ascontiguousarray(g, dtype=np.float32)


def frame_density(frame, params: DensityParams = DensityParams(), table=None):
    """(darkness float32 (H, W), grey uint8 (H, W)) of an animation frame.

    uint8 RGB frames (the frame sources' contract) take the fast path: the 8-bit grey of
    :func:`lbganim.io.image.grey_u8` indexes ``table`` (:func:`darkness_table`, built when
    not given). Other arrays go through :func:`to_grey`.
    """
    a = np.asarray(frame)
    if a.dtype == np.uint8 and a.ndim == 3 and a.shape[2] == 3:
        import cv2

        from .io.image import grey_u8

        g = grey_u8(a)
        lut = darkness_table(params) if table is None else table
        # OpenCV's table lookup: the same values, a tenth of the time of numpy's indexing
        # (0.5 against 4.4 ms a 1280x720 frame)
        return cv2.LUT(g, np.ascontiguousarray(lut, np.float32)), g
    grey = to_grey(a)
    return darkness(grey, params), (grey * 255.0 + 0.5).astype(np.uint8)
