"""The Mandelbrot zoom as a frame source: its frames (their darkness), how an Animator
reads them, and the exact flow that carries the dots from one frame to the next."""
from __future__ import annotations

import numpy as np

from . import escape_budget, render_density, zoom_view


def zoom_animator(mp, stipple, animate):
    """An :class:`~lbganim.video.animate.Animator` for the zoom ``mp``: its exact flow, and its
    frames read as their own darkness."""
    from ..video.animate import Animator
    from ..params import DensityParams

    return Animator(stipple, DensityParams(), animate, zoom_flow(mp), darkness=zoom_darkness)


def zoom_flow(mp):
    """The zoom's exact flow (a :class:`~lbganim.flow.analytic.ZoomFlow` about the frame
    centre by ``mp.zoom`` per frame) for a :class:`~lbganim.params.MandelbrotParams`."""
    from ..flow.analytic import ZoomFlow

    w, h = mp.size()
    return ZoomFlow((w / 2, h / 2), mp.zoom, w, h)


def zoom_darkness(rho: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(darkness, grey uint8) of a zoom frame, which is its darkness already (the
    ``darkness`` of an :class:`~lbganim.video.animate.Animator` of the zoom)."""
    return rho, ((1.0 - rho) * 255.0 + 0.5).astype(np.uint8)


def zoom_frames(mp, counts_out=None, trace=None):
    """Yield (k, darkness float32 (H, W)) of every frame of the zoom ``mp``
    (a :class:`~lbganim.params.MandelbrotParams`); an Animator reads them with
    :func:`zoom_darkness`.

    A zoom that stays within ``PRECISION_LIMIT``, with the fixed band origin and no
    ``counts_out``, is drawn by the float64 density kernel exactly as always; otherwise
    every frame's samples are counted first (float64 kernel where the frame is wide enough,
    perturbation below), then mapped (``lbganim.mandelbrot.frame``).

    Parameters
    ----------
    counts_out : str, optional
        Pattern (``c/%06d.npy``): each frame's smooth counts at the pixel centres, float32,
        NaN inside.
    trace : list, optional
        Receives one dict per frame (width, budget, iterations computed and skipped,
        seconds).
    """
    from .zoom import follows, is_deep

    if not (is_deep(mp) or follows(mp) or counts_out or trace is not None):
        from .ahead import ahead

        jobs = [(mp, k) for k in range(mp.frames)]
        yield from enumerate(ahead(shallow_frame, jobs, mp.workers or 1))
        return
    from .frame import ZoomRenderer

    yield from ZoomRenderer(mp, counts_out=counts_out, trace=trace).frames()


def shallow_frame(mp, k: int) -> np.ndarray:
    """Darkness of frame ``k`` of a zoom that stays within float64 with the fixed band origin:
    the float64 density kernel, exactly as always."""
    w, h = mp.size()
    center = tuple(float(v) for v in mp.center)
    start_width = float(mp.start_width)
    view = zoom_view(k, zoom=mp.zoom, out_w=w, out_h=h, center=center, start_width=start_width)
    return render_density(view, supersample=mp.supersample, start_width=start_width,
                          max_iter=(mp.max_iterations
                                    or escape_budget(view.width, start_width, mp.escape_base)),
                          period=mp.period, paper=mp.paper, ink=mp.ink, inside=mp.inside,
                          line_px=mp.line_px)
