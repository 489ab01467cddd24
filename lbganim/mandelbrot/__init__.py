"""Mandelbrot escape-time density: the darkness source of a Mandelbrot zoom animation.

A ``MandelbrotView`` says which part of the complex plane an image shows; ``render_density``
turns it into a darkness map with a mapping that involves no per-frame normalisation, so
the density of consecutive zoom frames agrees wherever the frames overlap and the analytic
zoom flow ``F(p) = (s - 1)(p - c)`` about ``zoom_center_pixel(view)`` predicts frame k + 1
from frame k. The double-precision guard (``PRECISION_LIMIT``, ``check_view``,
``check_zoom``, ``max_frames``) refuses views deeper than the arithmetic can draw; views
past it are drawn by perturbation (:mod:`lbganim.mandelbrot.deep`). The zoom as a frame
source, with its flow, is :mod:`lbganim.mandelbrot.source`.

Image coordinates follow docs/formats.md: pixel (r, c) covers [c, c+1) x [r, r+1), its centre is
(c + 0.5, r + 0.5); x grows to the right along the real axis and y grows downwards while
the imaginary part decreases (the usual picture, imaginary axis pointing up).
"""
from __future__ import annotations

import dataclasses
import math
import numbers

import numpy as np

from ..errors import LbganimError
from ..kernels import mandelbrot as _k

#: Narrowest view (complex-plane width) that double precision draws faithfully: below
#: about 1e-11 the smooth iteration count drifts (a measured limit).
PRECISION_LIMIT = 1e-11
#: Default zoom target: the Misiurewicz point M(24, 1) near -0.77568377 + 0.13646737i,
#: refined by Newton's method on z_25(c) = z_24(c). The set is asymptotically
#: self-similar there (a double spiral that repeats at every depth), no mini-brot sits
#: on the zoom path, and iteration counts grow only linearly with depth (about 60 per
#: decade), so frames stay cheap down to the precision limit.
DEFAULT_CENTER = (-0.7756837680090538, 0.1364673682946901)
#: Default width of the first frame: the whole set around DEFAULT_CENTER at 16:9.
DEFAULT_START_WIDTH = 4.5
#: Escape radius; large so that the smooth count's error (~ 1 / ln R) is invisible.
ESCAPE_RADIUS = 256.0
#: Largest iteration budget accepted (a frame at this budget already takes minutes).
MAX_ITER_LIMIT = 10_000_000


def _finite_float(value, name):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise LbganimError(f"{name} must be a real number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise LbganimError(f"{name} must be finite, got {value!r}")
    return value


def _positive_float(value, name):
    value = _finite_float(value, name)
    if value <= 0.0:
        raise LbganimError(f"{name} must be > 0, got {value!r}")
    return value


def _int_in(value, name, lo, hi=None):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise LbganimError(f"{name} must be an integer, got {value!r}")
    value = int(value)
    if value < lo or (hi is not None and value > hi):
        bounds = f">= {lo}" if hi is None else f"in {lo}..{hi}"
        raise LbganimError(f"{name} must be {bounds}, got {value}")
    return value


def _unit(value, name):
    value = _finite_float(value, name)
    if not 0.0 <= value <= 1.0:
        raise LbganimError(f"{name} must be in [0, 1], got {value!r}")
    return value


@dataclasses.dataclass(frozen=True)
class MandelbrotView:
    """The part of the complex plane shown by an ``out_w`` x ``out_h`` image.

    Parameters
    ----------
    center_re, center_im : float
        The complex point at the image centre, image point ``(out_w / 2, out_h / 2)``.
    width : float
        Complex-plane width of the image (> 0); the height follows the aspect ratio,
        ``width * out_h / out_w``, so pixels are square.
    out_w, out_h : int
        Image size in pixels (>= 1).

    Raises
    ------
    LbganimError
        Non-finite centre, non-positive or non-finite width, or a size below 1.
        (A view narrower than ``PRECISION_LIMIT`` can be built, to reason about it, but
        ``render_density`` refuses it: see ``check_view``.)
    """

    center_re: float
    center_im: float
    width: float
    out_w: int
    out_h: int

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "center_re", _finite_float(self.center_re, "center_re"))
        set_(self, "center_im", _finite_float(self.center_im, "center_im"))
        set_(self, "width", _positive_float(self.width, "view width"))
        set_(self, "out_w", _int_in(self.out_w, "out_w", 1))
        set_(self, "out_h", _int_in(self.out_h, "out_h", 1))

    @property
    def step(self) -> float:
        """Complex-plane size of one pixel."""
        return self.width / self.out_w

    @property
    def height(self) -> float:
        """Complex-plane height of the image."""
        return self.step * self.out_h

    def zoomed(self, factor: float) -> MandelbrotView:
        """The same view magnified ``factor`` times about its centre (width / factor)."""
        factor = _positive_float(factor, "zoom factor")
        return dataclasses.replace(self, width=self.width / factor)

    def to_complex(self, x, y):
        """Complex-plane coordinates of image points.

        Parameters
        ----------
        x, y : float or array_like
            Image coordinates (pixel centres at c + 0.5, r + 0.5).

        Returns
        -------
        re, im : float64 arrays (broadcast shape of x and y)
        """
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        re = self.center_re + (x - self.out_w / 2) * self.step
        im = self.center_im - (y - self.out_h / 2) * self.step
        return re, im

    def to_pixel(self, re, im):
        """Image coordinates of complex points (the inverse of ``to_complex``).

        Returns
        -------
        x, y : float64 arrays (broadcast shape of re and im)
        """
        re = np.asarray(re, dtype=np.float64)
        im = np.asarray(im, dtype=np.float64)
        x = self.out_w / 2 + (re - self.center_re) / self.step
        y = self.out_h / 2 - (im - self.center_im) / self.step
        return x, y


def zoom_center_pixel(view: MandelbrotView) -> tuple[float, float]:
    """Image coordinates ``(out_w / 2, out_h / 2)`` of the view centre.

    A zoom by ``s`` per frame about the view centre moves image point ``p`` by the forward
    flow ``F(p) = (s - 1)(p - c)`` with ``c`` this point.
    """
    return view.out_w / 2, view.out_h / 2


def _frame_width(start_width, zoom, k):
    # the one expression for a frame's width, shared by zoom_view, check_zoom and max_frames
    try:
        return start_width / zoom ** k
    except (OverflowError, ZeroDivisionError):  # zoom**k out of the float range
        return 0.0 if zoom > 1.0 else math.inf


def zoom_view(k: int, *, zoom: float, out_w: int, out_h: int,
              center=DEFAULT_CENTER, start_width: float = DEFAULT_START_WIDTH) -> MandelbrotView:
    """View of frame ``k`` of a zoom: width ``start_width / zoom**k`` about ``center``."""
    k = _int_in(k, "frame index", 0)
    zoom = _positive_float(zoom, "zoom")
    try:
        center_re, center_im = center
    except (TypeError, ValueError):
        raise LbganimError(f"zoom centre must be a pair (re, im), got {center!r}") from None
    start_width = _positive_float(start_width, "start width")
    return MandelbrotView(center_re, center_im, _frame_width(start_width, zoom, k), out_w, out_h)


def escape_budget(width: float, start_width: float = DEFAULT_START_WIDTH, base: int = 256) -> int:
    """Iteration budget for a view ``width`` wide, growing with the zoom depth.

    ``max_iter = ceil(base * (1 + log10(start_width / width)))`` for views narrower than
    ``start_width``, ``base`` otherwise: ``base`` more iterations per decade of zoom.
    Escape times grow with depth (linearly in the number of decades near a Misiurewicz
    point such as ``DEFAULT_CENTER``, about 60 more per decade; much faster next to
    mini-brots, where points near the boundary escape slowly). From the default start
    width 4.5 this gives 256 at the start, 2728 at width 1e-9 and 3240 at the precision
    limit, about four times the slowest escape in a ``DEFAULT_CENTER`` frame (870 at
    1e-11, measured); zooms that pass close to mini-brots want a larger ``base``.

    Raises
    ------
    LbganimError
        Non-positive or non-finite widths, or ``base`` < 1.
    """
    width = _positive_float(width, "view width")
    start_width = _positive_float(start_width, "start width")
    base = _int_in(base, "escape budget base", 1, MAX_ITER_LIMIT)
    if width >= start_width:
        return base
    return min(MAX_ITER_LIMIT, math.ceil(base * (1.0 + math.log10(start_width / width))))


def _too_deep(width, what):
    return LbganimError(
        f"{what} is {width:.3g} wide, narrower than the double-precision limit "
        f"{PRECISION_LIMIT:g} of the Mandelbrot renderer")


def check_view(view: MandelbrotView) -> None:
    """Raise ``LbganimError`` if ``view`` is narrower than ``PRECISION_LIMIT``."""
    if view.width < PRECISION_LIMIT:
        raise _too_deep(view.width, "Mandelbrot view")


def max_frames(start_width: float, zoom: float) -> int:
    """How many frames ``k = 0, 1, ...`` of a zoom by ``zoom`` per frame stay within
    ``PRECISION_LIMIT`` (frame k is ``start_width / zoom**k`` wide); 0 if even the first
    frame is too narrow.

    Raises
    ------
    LbganimError
        Non-positive or non-finite arguments, or ``zoom`` <= 1 (a zoom that does not
        zoom in never reaches the limit).
    """
    start_width = _positive_float(start_width, "start width")
    zoom = _positive_float(zoom, "zoom")
    if zoom <= 1.0:
        raise LbganimError(f"max_frames needs zoom > 1 (zooming in), got {zoom!r}")
    if start_width < PRECISION_LIMIT:
        return 0
    n = int(math.log(start_width / PRECISION_LIMIT) / math.log(zoom)) + 1
    # the logarithms may round either way: settle n on the exact width expression
    while n > 1 and _frame_width(start_width, zoom, n - 1) < PRECISION_LIMIT:
        n -= 1
    while _frame_width(start_width, zoom, n) >= PRECISION_LIMIT:
        n += 1
    return n


def check_zoom(start_width: float, zoom: float, frames: int) -> None:
    """Raise ``LbganimError`` if any of ``frames`` frames of the zoom is too narrow.

    Frame ``k`` (``0 <= k < frames``) is ``start_width / zoom**k`` wide; the deepest is
    the last when ``zoom > 1`` and the first otherwise.
    """
    start_width = _positive_float(start_width, "start width")
    zoom = _positive_float(zoom, "zoom")
    frames = _int_in(frames, "frames", 1)
    last = frames - 1 if zoom > 1.0 else 0
    width = _frame_width(start_width, zoom, last)
    if width < PRECISION_LIMIT:
        fit = max_frames(start_width, zoom) if zoom > 1.0 else 0
        raise LbganimError(
            f"Mandelbrot zoom too deep: frame {last} of {frames} would be {width:.3g} wide, "
            f"narrower than the double-precision limit {PRECISION_LIMIT:g} "
            f"(at most {fit} frames fit at zoom {zoom:g} from width {start_width:g})")


def smooth_counts(view: MandelbrotView, *, max_iter: int | None = None,
                  start_width: float = DEFAULT_START_WIDTH):
    """Smooth iteration count and its gradient at every pixel centre (no supersampling).

    Parameters
    ----------
    view : MandelbrotView
    max_iter : int, optional
        Iteration budget; default ``escape_budget(view.width, start_width)``.
    start_width : float
        Width the default budget counts the depth from.

    Returns
    -------
    mu : float64 (H, W)
        ``n + 1 - log2(ln |z_n|)`` with escape radius ``ESCAPE_RADIUS``; -1.0 inside.
    grad : float64 (H, W)
        ``|d mu / d c|`` per unit of the complex plane; 0.0 inside.
    """
    check_view(view)
    if max_iter is None:
        max_iter = escape_budget(view.width, start_width)
    max_iter = _int_in(max_iter, "max_iter", 1, MAX_ITER_LIMIT)
    mu = np.empty((view.out_h, view.out_w), dtype=np.float64)
    grad = np.empty_like(mu)
    _k.smooth_count_grid(view.center_re, view.center_im, view.step, view.out_w / 2,
                         view.out_h / 2, max_iter, ESCAPE_RADIUS ** 2, mu, grad)
    return mu, grad


def render_density(view: MandelbrotView, *, supersample: int = 2, max_iter: int | None = None,
                   start_width: float = DEFAULT_START_WIDTH, period: float = 0.2,
                   gamma: float = 4.0, paper: float = 0.02, ink: float = 0.6,
                   inside: float = 1.0, line_px: float = 1.5, line_ink: float = 0.9,
                   fade: bool = True) -> np.ndarray:
    """Darkness map of a view, for stippling: light paper, dark boundary, dark interior.

    The mapping, per sample, from the smooth count ``mu`` and its gradient:

    - **Stripes** (a function of the complex point alone): darkness
      ``paper + (ink - paper) * w**gamma`` with ``w = (1 + cos(2 pi ln(1 + mu) / period)) / 2``:
      soft contour bands, one per factor ``exp(period)`` of the escape time, on light
      paper. The period is logarithmic so the bands stay as dense at depth (counts in
      the thousands) as at the start (counts of a few), and near a mini-brot of period p,
      where counts grow in multiples of p, the bands keep their spacing.
    - **Boundary pen**: samples whose distance estimate to the set is below ``line_px``
      output pixels are drawn towards ``line_ink``, fully at the set. This is what makes
      the filaments dark: with a mapping of ``mu`` alone, the boundary region, where the
      count changes faster than a pixel can show, could only average to the mean of the
      mapping, lighter than the bands. The pen has a fixed width in pixels, like a real
      pen, so filaments look alike at every depth.
    - **Stripe fade** (``fade``): where the bands are finer than the pixels (0.25 to 0.5
      cycles per pixel) they fade to their mean instead of aliasing into noise.
    - **Inside** points (cardioid, period-2 bulb, or not escaped within the budget) get
      ``inside``.

    Each sample is mapped first and the ss x ss samples of a pixel are then averaged (a
    box filter of the darkness field over the pixel; averaging counts first would land on
    arbitrary stripe phases near the boundary and flicker). Nothing depends on the image
    content: no per-frame normalisation. The darkness of a complex point depends on that
    point and on the pixel size only; with ``line_px=0`` and ``fade=False`` on the point
    alone. Consecutive zoom frames therefore agree up to the zoom (the pen and fade
    change by the zoom factor per frame, smoothly).

    Parameters
    ----------
    view : MandelbrotView
        What to draw; must be at least ``PRECISION_LIMIT`` wide.
    supersample : int
        Samples per pixel side (bounds: ``MandelbrotParams.supersample``).
    max_iter : int, optional
        Iteration budget; default ``escape_budget(view.width, start_width)``. Points that
        escape after more iterations count as inside, so for the same complex point to
        get the same darkness in two views, pass the same ``max_iter``.
    start_width : float
        Width the default budget counts the depth from.
    period : float
        Band spacing in ``ln(1 + mu)`` (> 0).
    gamma : float
        Band profile exponent, 0.25..64 (larger: narrower dark bands, more paper).
    paper, ink, inside, line_ink : float
        Darkness (in [0, 1]) of the paper, the band centres, the interior and the pen.
    line_px : float
        Pen width in output pixels (0: no pen; bounds: ``MandelbrotParams.line_px``).
    fade : bool
        Fade bands finer than a pixel.

    Returns
    -------
    float32 (out_h, out_w), C-contiguous
        Darkness in [0, 1].

    Raises
    ------
    LbganimError
        A view narrower than ``PRECISION_LIMIT`` or any parameter out of range.
    """
    from ..params import MandelbrotParams as MP
    from ..params import check_value

    check_view(view)
    # the parameter table's bounds, the ones the CLI and config files are checked against
    supersample = check_value(MP, "supersample", supersample)
    if max_iter is None:
        max_iter = escape_budget(view.width, start_width)
    max_iter = _int_in(max_iter, "max_iter", 1, MAX_ITER_LIMIT)
    period = check_value(MP, "period", period)
    paper = check_value(MP, "paper", paper)
    ink = check_value(MP, "ink", ink)
    inside = check_value(MP, "inside", inside)
    line_px = check_value(MP, "line_px", line_px)
    # not parameters of the table (fixed by the zoom): checked here alone
    gamma = _finite_float(gamma, "gamma")
    if not 0.25 <= gamma <= 64.0:
        raise LbganimError(f"gamma must be in [0.25, 64], got {gamma!r}")
    line_ink = _unit(line_ink, "line_ink")
    if not isinstance(fade, (bool, np.bool_)):
        raise LbganimError(f"fade must be True or False, got {fade!r}")
    out = np.empty((view.out_h, view.out_w), dtype=np.float32)
    _k.density_grid(view.center_re, view.center_im, view.step, view.out_w / 2, view.out_h / 2,
                    supersample, max_iter, ESCAPE_RADIUS ** 2, period, gamma, paper, ink,
                    inside, line_px, line_ink, bool(fade), out)
    return out
