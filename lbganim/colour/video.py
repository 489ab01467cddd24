"""Colour video: one coherent animator per ink, all moved by the same optical flow."""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..errors import LbganimError
from ..io.image import to_rgb
from .separation import ColourParams, PaletteTable, coverages, ink_darkness, parse_palette
from .still import ColourResult, ink_params, render, split_points, svg

# -- animation --------------------------------------------------------------------------
@dataclass
class _Layer:
    """One ink's dots, as :func:`render` and :func:`svg` read them."""

    xy: np.ndarray
    diameter: np.ndarray
    width: int
    height: int
    id: np.ndarray | None = None

    def __len__(self):
        return len(self.xy)


@dataclass
class InkDots:
    """All inks' dots of one frame, as a points file holds them: ``id`` unique across
    inks (each ink's ids plus its offset), ``ink`` the layer of each dot; ``layers`` each
    ink's :class:`~lbganim.stipple.Result`."""

    xy: np.ndarray
    diameter: np.ndarray
    id: np.ndarray
    ink: np.ndarray
    width: int
    height: int
    layers: list

    def __len__(self):
        return len(self.xy)


class ColourAnimator:
    """Coherent colour animation: one :class:`~lbganim.video.animate.Animator` per ink, all fed
    the same optical flow (computed once per frame from the grey frames), so every ink's
    dots travel with the content together; the first ink's cut detector decides the
    scene cuts of every ink.

    It speaks the Animator's language to :func:`lbganim.video.pipeline.render_animation`:
    ``density_of(frame)`` gives the inks' darkness maps stacked (K, H, W) and the grey the
    flow is computed on, ``frame`` an :class:`~lbganim.video.animate.FrameResult` whose result
    is an :class:`InkDots`, ``state``/``restore`` the points file's extra arrays (the
    colour points file's ``ink``, ``inks``, ``ink_id_offset`` and each ink's state as
    ``ink{k}_NAME``), ``raster``/``svg`` the subtractive picture and one SVG layer per ink.

    Ids: ink k's ids are its animator's plus ``k * span``, span = 2**63 / K rounded down
    to whole shots, so they are unique across inks and frames; frame indices must stay
    under span / 2**32 (2**29 for CMYK).
    """

    def __init__(self, cparams: ColourParams, stipple, density, animate, flow):
        from ..video.animate import Animator
        from ..video.shots import MAX_FRAME_INDEX, SHOT_STRIDE

        if density.invert:
            raise LbganimError("--invert does not apply to colour stippling (inks darken white paper)")
        if stipple.points:
            # a fixed total would move dots between inks from frame to frame
            raise LbganimError(f"--points {stipple.points} does not apply to a colour video (each ink's "
                               "count follows its ink in each frame): set the dot size with --size")
        self.cp, self.dp, self.flow = cparams, density, flow
        self.names, self.colours = (list(x) for x in zip(*cparams.inks()))
        self.inks = parse_palette(",".join(self.colours))
        k = len(self.colours)
        span = (MAX_FRAME_INDEX + 1) // k * SHOT_STRIDE
        self.offsets = np.array([j * span for j in range(k)], np.int64)  # (k - 1) span < 2**63
        self.frame_limit = span // SHOT_STRIDE - 1  # the last frame index whose ids fit
        self.animators = [Animator(ink_params(stipple, j), density, animate, flow) for j in range(k)]
        self.table = PaletteTable(self.inks, ink_cost=cparams.ink_cost) if cparams.palette is not None else None
        self.prev_grey = None

    @property
    def sp(self):
        return self.animators[0].sp

    def density_of(self, frame) -> tuple[np.ndarray, np.ndarray]:
        """(darkness float32 (K, H, W) of every ink, grey uint8 (H, W)) of an RGB/grey frame."""
        from ..io.image import grey_u8

        cov = coverages(to_rgb(frame), self.cp, self.table)
        rho = np.stack([ink_darkness(c, self.cp, self.dp, k) for k, c in enumerate(cov)])
        return rho, grey_u8(frame)

    def frame(self, index: int, frame=None, *, prepared=None, cut: bool | None = None):
        """Stipple the next frame (an image, or a :class:`~lbganim.video.animate.Prepared` one
        whose ``rho`` is (K, H, W)); returns a :class:`~lbganim.video.animate.FrameResult`."""
        from ..video.animate import FrameResult, Prepared

        if not 0 <= index <= self.frame_limit:
            raise LbganimError(f"frame index {index} is out of range for {len(self.colours)} inks' ids "
                               f"(0..{self.frame_limit})")
        if prepared is None:
            t0 = time.perf_counter()
            rho, grey = self.density_of(frame)
            t = {"density": time.perf_counter() - t0}
            flow = None
            if self.prev_grey is not None and getattr(self.flow, "needs_frames", True):
                t0 = time.perf_counter()
                flow = self.flow.field(self.prev_grey, grey, index - 1)
                t["flow"] = time.perf_counter() - t0
            prepared = Prepared(rho, grey, flow, t)
        self.prev_grey = prepared.grey_u8
        outs = []
        for k, a in enumerate(self.animators):
            # the frame's shared costs (density, flow) are counted once, with the first ink
            motion = prepared.motion[k] if isinstance(prepared.motion, list) else None
            p = Prepared(prepared.rho[k], prepared.grey_u8, prepared.flow, prepared.timings if k == 0 else {},
                         thumb=prepared.thumb, motion=motion)
            outs.append(a.frame(index, prepared=p, cut=cut if k == 0 else outs[0].cut))
        timings = {}
        for o in outs:
            for key, v in o.timings.items():
                timings[key] = timings.get(key, 0.0) + v
        dots = self._join([o.result for o in outs])
        n = sum(len(o.result.xy) for o in outs)
        recomputed = (sum(o.recomputed * len(o.result.xy) for o in outs) / n) if n else 0.0
        return FrameResult(index, dots, cut=outs[0].cut, advected=sum(o.advected for o in outs),
                           difference=outs[0].difference, timings=timings, recomputed=recomputed,
                           active=sum(o.active for o in outs))

    def ahead(self, prev_grey_u8, grey_u8, flow, index: int) -> list:
        """Every ink's :meth:`~lbganim.video.animate.Animator.ahead` (its own dot spacing)."""
        return [a.ahead(prev_grey_u8, grey_u8, flow, index) for a in self.animators]

    def _join(self, layers) -> InkDots:
        r0 = layers[0]
        return InkDots(np.concatenate([r.xy for r in layers]).reshape(-1, 2),
                       np.concatenate([r.diameter for r in layers]),
                       np.concatenate([np.asarray(r.id, np.int64) + off for r, off in zip(layers, self.offsets)]),
                       np.concatenate([np.full(len(r.xy), k, np.int64) for k, r in enumerate(layers)]),
                       r0.width, r0.height, list(layers))

    # -- the points file ---------------------------------------------------------------
    def state(self) -> dict:
        """The colour points file's arrays besides the dots, and each ink's animation state."""
        layers = [a.prev for a in self.animators]
        out = dict(ink=np.concatenate([np.full(len(r.xy), k, np.int64) for k, r in enumerate(layers)]),
                   inks=np.array(self.colours), ink_id_offset=self.offsets,
                   next_id=np.int64(max(int(off) + int(r.next_id) for off, r in zip(self.offsets, layers))))
        for k, a in enumerate(self.animators):
            out.update({f"ink{k}_{key}": v for key, v in a.state().items()})
        return out

    def restore(self, points: dict, grey_u8: np.ndarray, width: int, height: int):
        """Continue after a saved frame (its points file and its source frame)."""
        inks = [str(c) for c in np.asarray(points.get("inks", []))]
        if inks != self.colours:
            raise LbganimError(f"cannot resume: the points file's inks {inks} are not {self.colours}")
        for a, part in zip(self.animators, split_points(points)):
            a.restore(part, grey_u8, width, height)
        self.prev_grey = grey_u8

    # -- drawing -----------------------------------------------------------------------
    def layers(self, xy, diameter, ink, width, height, ids=None) -> list:
        ink = np.asarray(ink)
        return [_Layer(np.asarray(xy)[ink == k], np.asarray(diameter)[ink == k], width, height,
                       None if ids is None else np.asarray(ids)[ink == k])
                for k in range(len(self.colours))]

    def raster(self, xy, diameter, ink, width, height, *, scale=1.0, dot_scale=1.0, style=None,
               ids=None) -> np.ndarray:
        """uint8 (H', W', 3): the dots in their inks, subtractively (:func:`render`)."""
        return render(self.layers(xy, diameter, ink, width, height, ids), self.inks, scale=scale,
                      dot_scale=dot_scale, style=style)

    def svg(self, xy, diameter, ink, width, height, *, dot_scale=1.0, title="lbganim colour stipple",
            style=None, ids=None) -> str:
        """SVG text with one layer per ink (:func:`svg`)."""
        res = ColourResult(self.layers(xy, diameter, ink, width, height, ids), self.names, self.colours, None)
        return svg(res, dot_scale=dot_scale, title=title, style=style)
