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


def zoom_frames(mp):
    """Yield (k, darkness float32 (H, W)) of every frame of the zoom ``mp``
    (a :class:`~lbganim.params.MandelbrotParams`); an Animator reads them with
    :func:`zoom_darkness`."""
    w, h = mp.size()
    for k in range(mp.frames):
        view = zoom_view(k, zoom=mp.zoom, out_w=w, out_h=h, center=mp.center,
                         start_width=mp.start_width)
        rho = render_density(view, supersample=mp.supersample, start_width=mp.start_width,
                             max_iter=escape_budget(view.width, mp.start_width, mp.escape_base),
                             period=mp.period, paper=mp.paper, ink=mp.ink, inside=mp.inside,
                             line_px=mp.line_px)
        yield k, rho
