"""Deep Mandelbrot views: exact decimal centres, widths past float64, counts by perturbation.

A :class:`DeepView` is a :class:`~lbganim.mandelbrot.MandelbrotView` whose centre is kept
as exact decimal strings and whose width is a :class:`decimal.Decimal` (any exponent), so
it can describe views down to ``DEEP_LIMIT``. Its smooth counts come from
:func:`deep_counts`: one reference orbit at the centre (``lbganim.mandelbrot.reference``),
every sample a float64 offset from it (``lbganim.kernels.perturbation``).

Geometry is that of ``MandelbrotView``: the frame spans ``width`` along the real axis,
centred on the centre, imaginary axis up, square pixels; pixel (r, c) covers
``[c, c+1) x [r, r+1)`` in image coordinates and its centre is ``(c + 0.5, r + 0.5)``.
"""
from __future__ import annotations

import dataclasses
import decimal
import math
from decimal import Decimal

import numpy as np

from ..errors import LbganimError

#: the narrowest view supported (the extended exponent range goes further, but the
#: reference orbit's cost grows with the digits it carries)
DEEP_LIMIT = Decimal("1e-1500")
#: views at least this wide keep the bulb test of the float64 kernel (float64 ``c`` is
#: exact enough there)
BULB_TEST_WIDTH = 1e-10
#: smooth-count tolerance the samples are held to (against a direct arbitrary-precision
#: iteration of the same point)
COUNT_TOLERANCE = 1e-6
#: the float64 perturbation's count error is below ``gpx * mu * 2^-53`` times this (measured
#: up to 29 times at 1e-60 against the double-double redo); samples whose bound passes
#: ``COUNT_TOLERANCE`` are redone in double-double
REDO_SAFETY = 64.0

_CTX = decimal.Context(prec=60, Emin=-999_999_999, Emax=999_999_999)


def parse_decimal(value, name) -> Decimal:
    """A finite decimal from a string, int or float, or a one-line ``LbganimError``."""
    if isinstance(value, bool):
        raise LbganimError(f"{name} must be a number, got {value!r}")
    try:
        if isinstance(value, Decimal):
            d = value
        elif isinstance(value, float):
            d = Decimal(repr(value))
        elif isinstance(value, (int, str)):
            d = _CTX.create_decimal(str(value).strip())
        else:
            raise TypeError
    except (decimal.InvalidOperation, TypeError, ValueError):
        raise LbganimError(f"{name} must be a decimal number, got {value!r}") from None
    if not d.is_finite():
        raise LbganimError(f"{name} must be finite, got {value!r}")
    return d


def decimal_text(value) -> str:
    """The exact decimal text of a centre coordinate (a float's shortest repr)."""
    return repr(float(value)) if isinstance(value, float) else str(value).strip()


def split_binary(d: Decimal) -> tuple[float, int]:
    """``(m, e)`` with ``d = m * 2**e`` and ``0.5 <= m < 1`` (``d > 0``), any exponent."""
    e10 = d.adjusted()
    e2 = int(math.floor(e10 * math.log2(10.0)))
    m = float(_CTX.divide(d, _CTX.power(Decimal(2), e2)))
    fm, fe = math.frexp(m)
    return fm, e2 + fe


def log10_of(d: Decimal) -> float:
    """``log10(d)`` for a positive decimal of any exponent."""
    m, e = split_binary(d)
    return (math.log2(m) + e) * math.log10(2.0)


def check_width(width, what="Mandelbrot view") -> Decimal:
    """A view width as a positive decimal at least ``DEEP_LIMIT``, or a one-line error."""
    d = parse_decimal(width, f"{what} width")
    if d <= 0:
        raise LbganimError(f"{what} width must be > 0, got {width!r}")
    if d < DEEP_LIMIT:
        raise LbganimError(f"{what} is {d:.3e} wide, narrower than the precision limit "
                           f"{DEEP_LIMIT:.0e} of the deep Mandelbrot renderer")
    return d


@dataclasses.dataclass(frozen=True)
class DeepView:
    """The part of the complex plane shown by an ``out_w`` x ``out_h`` image, at any depth.

    Parameters
    ----------
    center : (str, str)
        Exact decimal text of the centre (floats are taken at their shortest repr).
    width : Decimal
        Complex-plane width of the image, ``DEEP_LIMIT`` .. any.
    out_w, out_h : int
    """

    center: tuple
    width: Decimal
    out_w: int
    out_h: int

    def __post_init__(self):
        try:
            re_, im_ = self.center
        except (TypeError, ValueError):
            raise LbganimError(f"centre must be a pair (re, im), got {self.center!r}") from None
        for v, n in ((re_, "centre real part"), (im_, "centre imaginary part")):
            parse_decimal(v, n)
        object.__setattr__(self, "center", (decimal_text(re_), decimal_text(im_)))
        object.__setattr__(self, "width", check_width(self.width))
        for n in ("out_w", "out_h"):
            v = getattr(self, n)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise LbganimError(f"{n} must be an integer >= 1, got {v!r}")

    def step_binary(self) -> tuple[float, int]:
        """The pixel size as ``(m, e)``: ``step = m * 2**e``."""
        return split_binary(_CTX.divide(self.width, Decimal(self.out_w)))

    @property
    def log2_step(self) -> float:
        m, e = self.step_binary()
        return math.log2(m) + e

    @property
    def float_center(self) -> tuple[float, float]:
        return float(self.center[0]), float(self.center[1])


def deep_counts(view: DeepView, ref, *, max_iter: int, supersample: int = 1, bailout2: float,
                epsilon: float | None = None, redo: bool = True):
    """Smooth counts of a deep view by perturbation against ``ref``.

    Samples of pixel (r, c) sit at ``(c + (sx + 0.5) / ss, r + (sy + 0.5) / ss)``
    (``supersample = 1``: the pixel centres).

    Parameters
    ----------
    view : DeepView
    ref : ReferenceOrbit
        The orbit of ``view.center``, computed to at least ``max_iter`` (or escaped).
    max_iter : int
    supersample : int
    bailout2 : float
    epsilon : float, optional
        BLA tolerance (default ``lbganim.kernels.perturbation.EPSILON``; 0 skips nothing).
    redo : bool
        Redo in double-double the escaped samples whose float64 error bound
        ``gpx * mu * 2^-53 * REDO_SAFETY`` passes ``COUNT_TOLERANCE`` (those within about
        1e-4 pixel of the set, at most a few per thousand; ``gpx`` stays the float64 one).

    Returns
    -------
    mu : float64 (H ss, W ss)
        Smooth counts, ``-1.0`` inside.
    gpx : float64 (H ss, W ss)
        ``|grad mu| * step``.
    work : (int, int, int)
        Iterations computed and iterations skipped (float64 pass), samples redone.
    """
    from ..kernels import perturbation as _p

    if tuple(ref.center) != view.center:
        raise LbganimError("the reference orbit is not the view's centre")
    ss = int(supersample)
    sm, se = view.step_binary()
    half_w, half_h = view.out_w / 2, view.out_h / 2
    cm, ce = math.frexp(math.hypot(half_w, half_h) * sm)
    eps = _p.EPSILON if epsilon is None else float(epsilon)
    n_bla = min(ref.n_bla, ref.n_ref)
    tables = _p.bla_table(ref.zr, ref.zi, n_bla if eps > 0 else 0, cm, ce + se, eps)
    mu = np.empty((view.out_h * ss, view.out_w * ss))
    gpx = np.empty_like(mu)
    work = np.zeros((mu.shape[0], 2), dtype=np.int64)
    cre, cim = view.float_center
    bulbs = float(view.width) >= BULB_TEST_WIDTH
    _p.perturb_grid(ref.zr, ref.zi, ref.n_ref, n_bla if eps > 0 else 0, *tables, sm, se,
                    half_w, half_h, 1.0 / ss, cre, cim, bulbs, int(max_iter), float(bailout2),
                    mu, gpx, work)
    redone = 0
    if redo and ref.zr_lo is not None:
        from ..kernels.perturbation_dd import dd_samples

        bound = gpx * mu * (2.0 ** -53 * REDO_SAFETY)
        rows, cols = np.nonzero((mu >= 0.0) & (bound > COUNT_TOLERANCE))
        redone = int(rows.size)
        dd_samples(rows.astype(np.int64), cols.astype(np.int64), sm, se, half_w, half_h,
                   1.0 / ss, ref.zr, ref.zi, ref.zr_lo, ref.zi_lo, ref.n_ref, int(max_iter),
                   float(bailout2), mu)
    return mu, gpx, (int(work[:, 0].sum()), int(work[:, 1].sum()), redone)
