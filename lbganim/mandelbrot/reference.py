"""The reference orbit of a perturbed Mandelbrot view, in arbitrary precision.

``Z_0 = 0, Z_{k+1} = Z_k^2 + C`` for the view centre ``C`` given as exact decimal strings,
computed with mpmath at a precision a little finer than the view's pixel and stored rounded
to float64, which is all the perturbation kernel (``lbganim.kernels.perturbation``) needs
of it. mpmath is pure Python, so it installs everywhere (the ``deep`` extra), and runs on
gmpy2's GMP arithmetic by itself when gmpy2 is installed (a few times faster).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import LbganimError

#: extra bits beyond the pixel size carried by the reference orbit: its rounding moves every
#: sample by about 2^-GUARD_BITS pixel, which must stay below 1e-6 in the count also where
#: the count changes by 1e20 per pixel (a pixel centre 1e-20 pixel from the set)
GUARD_BITS = 128


def require_mpmath():
    """The mpmath module, or a one-line ``LbganimError`` saying which extra to install."""
    try:
        import mpmath
    except ImportError:
        raise LbganimError("deep Mandelbrot views (narrower than 1e-11) need mpmath: "
                           "pip install 'lbganim[deep]'") from None
    return mpmath


@dataclasses.dataclass(frozen=True)
class ReferenceOrbit:
    """A reference orbit rounded to float64.

    Attributes
    ----------
    center : (str, str)
        The reference point ``C``, exact decimal strings.
    zr, zi : float64 (n_ref + 1,)
        ``Z_0 .. Z_{n_ref}``.
    zr_lo, zi_lo : float64 (n_ref + 1,)
        What rounding to float64 left off (``Z = zr + zr_lo`` to about 106 bits), for the
        double-double redo of the samples float64 cannot place.
    n_ref : int
        The iteration at which ``|Z|`` passed the escape radius, or the budget it was
        computed to when it did not escape.
    escaped : bool
    n_bla : int
        First index with ``|Z_k| > 2`` (or ``n_ref``): the approximations stop there.
    prec : int
        Bits it was computed with.
    """

    center: tuple
    zr: np.ndarray
    zi: np.ndarray
    n_ref: int
    escaped: bool
    n_bla: int
    prec: int
    zr_lo: np.ndarray = None
    zi_lo: np.ndarray = None

    def covers(self, center, prec, max_iter) -> bool:
        """Whether this orbit serves a view about ``center`` needing ``prec`` bits and
        ``max_iter`` iterations (reuse across the frames of a zoom)."""
        return (tuple(center) == self.center and prec <= self.prec
                and (self.escaped or self.n_ref >= max_iter))


def reference_orbit(center, *, prec: int, max_iter: int, bailout2: float) -> ReferenceOrbit:
    """Iterate the centre ``(re, im)`` (decimal strings) at ``prec`` bits.

    Raises
    ------
    LbganimError
        mpmath missing (names the extra to install).
    """
    mpmath = require_mpmath()
    re_s, im_s = (str(v) for v in center)
    zr = np.zeros(max_iter + 1)
    zi = np.zeros(max_iter + 1)
    zr_lo = np.zeros(max_iter + 1)
    zi_lo = np.zeros(max_iter + 1)
    n_bla = None
    escaped = False
    n = max_iter
    with mpmath.workprec(int(prec)):
        mpf = mpmath.mpf
        cr = mpf(re_s)
        ci = mpf(im_s)
        x = mpf(0)
        y = mpf(0)
        for k in range(1, max_iter + 1):
            xy = x * y
            x = x * x - y * y + cr
            y = xy + xy + ci
            fx = float(x)
            fy = float(y)
            zr[k] = fx
            zi[k] = fy
            zr_lo[k] = float(x - fx)
            zi_lo[k] = float(y - fy)
            m2 = fx * fx + fy * fy
            if n_bla is None and m2 > 4.0:
                n_bla = k
            if m2 > bailout2:
                n = k
                escaped = True
                break
    if n_bla is None:
        n_bla = n
    return ReferenceOrbit((re_s, im_s), zr[: n + 1].copy(), zi[: n + 1].copy(), n, escaped,
                          n_bla, int(prec), zr_lo[: n + 1].copy(), zi_lo[: n + 1].copy())


def precision_bits(log2_step: float) -> int:
    """Bits a reference needs for pixels ``2**log2_step`` wide."""
    return max(64, int(math.ceil(-log2_step)) + GUARD_BITS)
