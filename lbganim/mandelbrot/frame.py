"""Frames of a zoom at any depth: sample counts, then the band mapping.

Each frame's ss x ss samples per pixel are counted (the float64 kernel while the frame is
at least ``PRECISION_LIMIT`` wide, perturbation against one reference orbit below it),
the band origin is updated from them when it follows the view, and the mapping of
``render_density`` turns them into darkness. One reference orbit, computed for the
deepest frame's precision and budget, serves every deep frame of the zoom (the centre
does not move).
"""
from __future__ import annotations

import math
import time

import numpy as np

from . import ESCAPE_RADIUS, PRECISION_LIMIT, MandelbrotView, smooth_counts
from .deep import DeepView, deep_counts
from .zoom import BandOrigin, follows, frame_budget, frame_width, log10_width


#: how many times the band origin's step is halved before it stays put for a frame
ORIGIN_HALVINGS = 4
#: the bilinear skips' tolerance for a frame's darkness (its counts for --counts-out keep
#: the default 2^-40 and the redo): at 1e-60 it skips 87 % of the iterations instead of
#: 79 % (0.6 times the CPU), and the darkness changes by at most 2e-6 (measured on a
#: 320x180 frame, supersample 2: counts within 1.3e-7 at the median, and the few samples
#: under the boundary pen, whose darkness does not depend on their count, further off)
DARKNESS_EPSILON = 2.0 ** -24


def counts_image(mu: np.ndarray) -> np.ndarray:
    """Smooth counts as saved by ``--counts-out``: float32, NaN inside."""
    out = mu.astype(np.float32)
    out[mu < 0.0] = np.nan
    return out


class ZoomRenderer:
    """The frames of the zoom ``mp`` (a ``MandelbrotParams``), see :func:`frames`."""

    def __init__(self, mp, *, counts_out=None, trace=None):
        self.mp = mp
        self.size = mp.size()
        self.follow = follows(mp)
        self.origin = BandOrigin()
        self.ref = None
        self.trace = trace
        self.counts = None
        self.prev_out = None
        if counts_out:
            from ..io.patterns import FramePattern

            self.counts = FramePattern.parse(counts_out, default_ext=".npy")

    def _reference(self, view, max_iter):
        from .reference import precision_bits, reference_orbit

        mp = self.mp
        last = mp.frames - 1
        deepest = DeepView(mp.center, frame_width(mp, last), *self.size)
        prec = max(precision_bits(view.log2_step), precision_bits(deepest.log2_step))
        if self.ref is None or not self.ref.covers(view.center, precision_bits(view.log2_step),
                                                   max_iter):
            self.ref = reference_orbit(view.center, prec=prec,
                                       max_iter=max(max_iter, frame_budget(mp, last)),
                                       bailout2=ESCAPE_RADIUS ** 2)
        return self.ref

    def sample_counts(self, k: int, ss: int, redo: bool = False):
        """(mu, gpx, work) of frame ``k``'s samples (``ss`` per pixel side): smooth counts
        (-1 inside), gradients in output pixels, iterations (computed, skipped) and samples
        redone in double-double. ``redo``: the counts held to 1e-6 (``deep_counts``),
        else those a darkness needs (``DARKNESS_EPSILON``, no redo)."""
        mp = self.mp
        w, h = self.size
        max_iter = frame_budget(mp, k)
        if log10_width(mp, k) >= math.log10(PRECISION_LIMIT):
            width = float(frame_width(mp, k))
            cre, cim = (float(v) for v in mp.center)
            view = MandelbrotView(cre, cim, width, w * ss, h * ss)
            mu, grad = smooth_counts(view, max_iter=max_iter)
            return mu, grad * (width / w), (None, None, 0)
        view = DeepView(mp.center, frame_width(mp, k), w, h)
        ref = self._reference(view, max_iter)
        return deep_counts(view, ref, max_iter=max_iter, supersample=ss,
                           bailout2=ESCAPE_RADIUS ** 2, redo=redo,
                           epsilon=None if redo else DARKNESS_EPSILON)

    def frame_inputs(self, k: int):
        """Everything frame ``k`` needs computed, whatever came before it: ``(mu, gpx, work)``
        of its samples and, with ``counts_out``, the pixel-centre counts (else None)."""
        # the darkness needs no double-double redo: a sample it would redo lies closer to
        # the set than 1e-4 pixel, where the pen is at full ink and the stripes faded to
        # their mean, and the darkness changes by less than 1/mu per unit of mu anyway
        samples = self.sample_counts(k, self.mp.supersample)
        centres = self.sample_counts(k, 1, redo=True)[0] if self.counts is not None else None
        return samples, centres

    def frame(self, k: int, counts=None) -> np.ndarray:
        """Darkness (float32 (H, W)) of frame ``k`` from its ``frame_inputs()`` (computed here
        when None); frames must come in order when the band origin follows the view."""
        from ..kernels.perturbation import darkness_from_counts

        mp = self.mp
        w, h = self.size
        t0 = time.perf_counter()
        (mu, gpx, work), centres = self.frame_inputs(k) if counts is None else counts

        def dark(shift):
            out = np.empty((h, w), dtype=np.float32)
            darkness_from_counts(mu, gpx, mp.supersample, shift, mp.period, 4.0, mp.paper,
                                 mp.ink, mp.inside, mp.line_px, 0.9, True, out)
            return out

        shift = 0.0
        if self.follow:
            shift = self._origin_step(mu, dark)
        out = dark(shift)
        self.prev_out = out
        if self.counts is not None:
            self._save_counts(k, centres)
        if self.trace is not None:
            self.trace.append(dict(frame=k, log10_width=log10_width(mp, k),
                                   max_iter=frame_budget(mp, k), computed=work[0],
                                   skipped=work[1], redone=work[2], origin=shift,
                                   seconds=time.perf_counter() - t0))
        return out

    def _origin_step(self, mu, dark):
        """The band origin of this frame: the usual step towards its target, halved (down to
        no step) while the mapping's change would exceed the picture's own change from the
        previous frame (both measured as mean absolute darkness change, at the previous
        origin)."""
        old = self.origin.value
        if old is None or self.prev_out is None:
            return self.origin.update(mu)
        base = dark(old)
        picture = float(np.abs(self.prev_out - base).mean())
        share = 1.0
        for _ in range(ORIGIN_HALVINGS):
            cand = self.origin.proposal(mu, share)
            if float(np.abs(dark(cand) - base).mean()) <= picture:
                self.origin.value = cand
                return cand
            share *= 0.5
        return old

    def _save_counts(self, k, mu):
        from ..io.atomic import atomic_path

        path = self.counts.path(k)
        with atomic_path(path) as tmp, open(tmp, "wb") as f:
            np.save(f, counts_image(mu))

    def frames(self):
        """Yield (k, darkness) of every frame; with ``workers`` the counts of the frames
        ahead are computed in that many processes (``lbganim.mandelbrot.ahead``)."""
        from .ahead import ahead

        workers = self.mp.workers or 1
        if workers <= 1:
            for k in range(self.mp.frames):
                yield k, self.frame(k)
            return
        jobs = [(self.mp, self.counts is not None, k) for k in range(self.mp.frames)]
        for k, counts in enumerate(ahead(frame_counts, jobs, workers)):
            yield k, self.frame(k, counts)


_WORKER = {}


def frame_counts(mp, with_centres: bool, k: int):
    """``ZoomRenderer.frame_inputs(k)`` in a worker process (which keeps its renderer, and so
    its reference orbit, from frame to frame)."""
    r = _WORKER.get("renderer")
    if r is None or r.mp != mp or (r.counts is not None) != with_centres:
        r = ZoomRenderer(mp, counts_out="c/%06d.npy" if with_centres else None)
        _WORKER["renderer"] = r
    return r.frame_inputs(k)
