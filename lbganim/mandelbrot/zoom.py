"""A zoom at any depth: its frames' widths, budgets and checks, and the band origin that
follows the view.

Frame ``k`` of a zoom is ``start_width / zoom**k`` wide (as decimals: the widths go past
float64). A zoom whose frames all stay at least ``PRECISION_LIMIT`` wide is drawn by the
float64 kernels exactly as before; a deeper one by perturbation (``lbganim.mandelbrot.deep``).
"""
from __future__ import annotations

import math
from decimal import Decimal

import numpy as np

from ..errors import LbganimError
from . import DEFAULT_START_WIDTH, MAX_ITER_LIMIT, PRECISION_LIMIT
from .deep import _CTX, DEEP_LIMIT, log10_of, parse_decimal

#: share of the way to its target the band origin moves per frame (``bands = follow``)
BAND_FOLLOW_RATE = 0.2
#: the band origin sits this many iterations below the frame's low quantile of counts: the
#: frame's lowest counts then map as counts of about 16 do in the fixed mapping (the
#: outskirts of a shallow view), and the origin moves as the counts do (about as fast as the
#: picture itself changes under the zoom)
BAND_MARGIN = 16.0
#: the quantile of the frame's escaped counts the origin follows
BAND_QUANTILE = 0.02


def frame_width(mp, k: int) -> Decimal:
    """Width of frame ``k`` of the zoom ``mp`` as a decimal."""
    start = parse_decimal(mp.start_width, "mandelbrot.start_width")
    return _CTX.divide(start, _CTX.power(Decimal(mp.zoom), int(k)))


def log10_width(mp, k: int) -> float:
    return log10_of(parse_decimal(mp.start_width, "mandelbrot.start_width")) - k * math.log10(mp.zoom)


def frames_to(mp, end_width) -> int:
    """Frames of the zoom ``mp`` up to the first one at or below ``end_width``."""
    end = parse_decimal(end_width, "mandelbrot.end_width")
    decades = log10_width(mp, 0) - log10_of(end)
    if decades <= 0.0:
        return 1
    k = max(0, math.ceil(decades / math.log10(mp.zoom) - 1e-9))
    return k + 1


def check_deep_zoom(mp) -> int:
    """The zoom's frame count (from ``end_width`` when set), after checking its depth.

    Raises
    ------
    LbganimError
        One line: the deepest frame past ``DEEP_LIMIT``, too many frames, or a deep zoom
        without mpmath (naming the extra to install).
    """
    frames = mp.frames
    if mp.end_width is not None:
        frames = frames_to(mp, mp.end_width)
        if frames > 100_000:
            raise LbganimError(f"mandelbrot.end_width {mp.end_width} takes {frames} frames at zoom "
                               f"{mp.zoom:g}, more than 100000 (zoom faster)")
    last = frames - 1
    deepest = log10_width(mp, last)
    limit = log10_of(DEEP_LIMIT)
    if deepest < limit:
        fit = int((log10_width(mp, 0) - limit) / math.log10(mp.zoom)) + 1
        raise LbganimError(
            f"Mandelbrot zoom too deep: frame {last} of {frames} would be 1e{deepest:.0f} wide, "
            f"narrower than the precision limit {DEEP_LIMIT:.0e} of the deep renderer "
            f"(at most {max(fit, 0)} frames fit at zoom {mp.zoom:g})")
    if deepest < math.log10(PRECISION_LIMIT):
        from .reference import require_mpmath

        require_mpmath()
    return frames


def is_deep(mp) -> bool:
    """Whether some frame of ``mp`` is narrower than ``PRECISION_LIMIT``."""
    return log10_width(mp, mp.frames - 1) < math.log10(PRECISION_LIMIT)


def follows(mp) -> bool:
    """Whether the band origin follows the view (``bands``: follow, or auto and deep)."""
    return mp.bands == "follow" or (mp.bands == "auto" and is_deep(mp))


def frame_budget(mp, k: int) -> int:
    """Iteration budget of frame ``k``: ``max_iterations``, or ``escape_base`` more per
    decade of depth below ``DEFAULT_START_WIDTH`` (the whole set), so that a zoom, or a
    single frame, that starts deep gets the budget of its depth."""
    if mp.max_iterations:
        return int(mp.max_iterations)
    decades = math.log10(DEFAULT_START_WIDTH) - log10_width(mp, k)
    if decades <= 0.0:
        return int(mp.escape_base)
    return min(MAX_ITER_LIMIT, math.ceil(mp.escape_base * (1.0 + decades)))


class BandOrigin:
    """The count subtracted before the band mapping, following the frame's counts.

    Target: ``max(0, q - BAND_MARGIN)`` with ``q`` the ``BAND_QUANTILE`` quantile of the
    escaped samples' counts; the origin moves ``BAND_FOLLOW_RATE`` of the way to it per frame
    (the first frame takes it at once), so the mapping changes slowly and smoothly; the
    renderer may take a shorter step (``step``) so that the mapping never changes the frame
    more than the zoom does. Deterministic in the frame sequence: a resumed render, which
    reads every frame again from the first, gets the same origins.
    """

    def __init__(self):
        self.value = None

    @staticmethod
    def target(mu: np.ndarray):
        """The origin the counts ``mu`` ask for (None when no sample escaped)."""
        esc = mu[mu >= 0.0]
        if not esc.size:
            return None
        return max(0.0, float(np.quantile(esc, BAND_QUANTILE)) - BAND_MARGIN)

    def proposal(self, mu: np.ndarray, share: float = 1.0) -> float:
        """The next origin for ``mu``, ``share`` of the usual step (not taken yet)."""
        t = self.target(mu)
        if self.value is None:
            return 0.0 if t is None else t
        if t is None:
            return self.value
        return self.value + share * BAND_FOLLOW_RATE * (t - self.value)

    def update(self, mu: np.ndarray) -> float:
        """Take the usual step towards ``mu``'s target; returns the new origin."""
        self.value = self.proposal(mu)
        return self.value
