"""Coherent stipple animation (paper section 4.3): the per-frame loop, no file formats.

Frame 0 converges from one point. Every later frame starts from the previous frame's
dots moved by the forward flow, drops dots that left the picture, and runs a few LBG
iterations at a fixed wide hysteresis: dots travel with the content, new ones are
born by splitting only where ink is missing, surplus ones die by removal. A scene cut
(found by :class:`lbganim.shots.CutDetector`, or given) re-converges from one point
instead, with ids and randomness that depend on the seed and the cut's frame index only
(:func:`lbganim.shots.shot_origin`), so every shot can be rendered on its own.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from . import params as P
from .flow import FlowProvider, inside
from .params import AnimateParams  # noqa: F401 - defined with every group in params
from .shots import CutDetector, shot_origin
from .stipple import Result, Stippler


@dataclass
class Prepared:
    """What a frame needs before stippling, computable ahead of time (see
    :func:`prepare_frames`): its darkness, its 8-bit grey and the flow that leads to it."""

    rho: np.ndarray
    grey_u8: np.ndarray
    flow: np.ndarray | None = None
    timings: dict = field(default_factory=dict)


def prepare_frames(frames, animator: "Animator"):
    """Yield (index, :class:`Prepared`) for (index, frame) pairs.

    Density and optical flow depend on the frames alone, not on the dots, so they could
    run ahead of the stippling. Frames may also be (rho, grey_u8) pairs (procedural
    sources).
    """
    prev = None
    needs_frames = getattr(animator.flow, "needs_frames", True)
    for index, frame in frames:
        t0 = time.perf_counter()
        rho, grey = frame if isinstance(frame, tuple) else animator.density_of(frame)
        t = {"density": time.perf_counter() - t0}
        flow = None
        if prev is not None and needs_frames:
            t0 = time.perf_counter()
            flow = animator.flow(prev, grey, index - 1)
            t["flow"] = time.perf_counter() - t0
        prev = grey
        yield index, Prepared(rho, grey, flow, t)


@dataclass
class FrameResult:
    """One finished frame: its dots (a :class:`~lbganim.stipple.Result`) and what happened."""

    index: int
    result: Result
    cut: bool = False
    advected: int = 0  # dots carried in from the previous frame (after dropping leavers)
    difference: float = 0.0  # cut score against the previous frame (lbganim.shots.cut_score)
    timings: dict = field(default_factory=dict)


def compensated_difference(prev_u8: np.ndarray, next_u8: np.ndarray, flow: np.ndarray,
                           stride: int = 4) -> float:
    """Mean |next(p + F(p)) - prev(p)| over every ``stride``-th pixel, grey in [0, 1].

    Small when the flow explains the change; a scene cut makes it jump. A sparse grid
    is plenty for that and keeps the test cheap.
    """
    import cv2

    # OpenCV pixel centres are at integers: the sample point of pixel (r, c) is
    # (c + F_x, r + F_y) in index terms, which is (c + 0.5 + F_x, ...) in ours
    f = flow[::stride, ::stride]
    gy, gx = np.mgrid[0:prev_u8.shape[0]:stride, 0:prev_u8.shape[1]:stride].astype(np.float32)
    warped = cv2.remap(next_u8, gx + f[..., 0], gy + f[..., 1], cv2.INTER_LINEAR,
                       borderMode=cv2.BORDER_REPLICATE)
    ref = prev_u8[::stride, ::stride]
    return float(np.mean(cv2.absdiff(warped, np.ascontiguousarray(ref)))) / 255.0


class Animator:
    """Carries the dots from frame to frame.

    Parameters
    ----------
    stipple : StippleParams for the first frame (and after cuts); dot size model too.
    density : DensityParams.
    animate : AnimateParams.
    flow : a :class:`~lbganim.flow.FlowProvider`; analytic ones need no frames.
    """

    def __init__(self, stipple: P.StippleParams, density: P.DensityParams, animate: AnimateParams,
                 flow: FlowProvider):
        self.sp, self.dp, self.ap = stipple, density, animate
        self.flow = flow
        self.stippler: Stippler | None = None
        self.prev_grey_u8 = None
        self.prev: Result | None = None
        self.detector = CutDetector.from_params(animate)
        self.step_counter = 0
        self.size_scale = 1.0  # found by frame 0 for a target count, kept after it
        self._lut = None
        self._smap = None

    # -- state, for resuming -----------------------------------------------------
    def state(self) -> dict:
        """What a points file must hold besides the dots to continue exactly."""
        return dict(next_id=self.prev.next_id, step_counter=self.step_counter,
                    size_scale=self.size_scale, differences=self.detector.state())

    def restore(self, points: dict, grey_u8: np.ndarray, width: int, height: int):
        """Continue after a saved frame (its points file and its source frame)."""
        from .stipple import History

        self.prev = Result(xy=points["xy"], diameter=points["diameter"], id=points["id"],
                           width=width, height=height, history=History(),
                           mass_ratio=np.ones(len(points["id"])), next_id=int(points["next_id"]))
        self.step_counter = int(points["step_counter"])
        self.size_scale = float(points["size_scale"])
        self.detector.restore(points["differences"], grey_u8)
        self.prev_grey_u8 = grey_u8

    # -- the loop ------------------------------------------------------------------
    def density_of(self, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(darkness float32 (H, W), grey uint8 (H, W)) of an RGB/grey frame."""
        from .density import darkness_table, frame_density

        if self._lut is None:
            self._lut = darkness_table(self.dp)  # 256 entries: the uint8 RGB fast path
        return frame_density(frame, self.dp, self._lut)

    def frame(self, index: int, frame=None, *, rho=None, grey_u8=None, prepared: Prepared | None = None,
              size_map=None, cut: bool | None = None) -> FrameResult:
        """Stipple the next frame: an image, its density and 8-bit grey, or a
        :class:`Prepared` one (which may carry the flow from the previous frame).

        ``cut``: whether the frame starts a new shot; None lets the cut detector decide
        (analytic flows, for procedural sources, have no cuts). ``index`` is the frame's
        index in the input: a shot's ids and randomness derive from its first frame's.
        """
        flow = None
        if prepared is not None:
            rho, grey_u8, flow = prepared.rho, prepared.grey_u8, prepared.flow
            t = dict(prepared.timings)
        else:
            t = {}
            t0 = time.perf_counter()
            if rho is None:
                rho, grey_u8 = self.density_of(frame)
            t["density"] = time.perf_counter() - t0
        score = 0.0
        if getattr(self.flow, "needs_frames", True):
            cut, score = self.detector.update(grey_u8, cut)
        if self.prev is None or cut:
            res = self._converge(rho, size_map, t, first=index)
            out = FrameResult(index, res, cut=self.prev is not None, difference=score, timings=t)
        else:
            out = self._follow(index, rho, grey_u8, size_map, t, flow)
            out.difference = score
        self.prev = out.result
        self.prev_grey_u8 = grey_u8
        return out

    def _new_stippler(self, rho, size_map):
        if size_map is None and self.sp.size_model == "map":
            size_map = self._size_map(rho.shape)
        st = Stippler(rho, self.sp, size_map=size_map)
        st.step_counter = self.step_counter
        st.size_scale = self.size_scale
        return st

    def _size_map(self, shape):
        """The size-map image of ``stipple.size_map`` at the frames' size (read once)."""
        if self._smap is None or self._smap.shape != tuple(shape):
            from .density import load_map

            self._smap = load_map(self.sp.size_map, shape)
        return self._smap

    def _converge(self, rho, size_map, t, first=0):
        t0 = time.perf_counter()
        origin = shot_origin(first)
        if self.prev is not None and self.prev.next_id > origin:
            raise P.LbganimError(f"the shot before frame {first} used more ids than a shot may "
                                 f"(next id {self.prev.next_id} > {origin})")
        st = self._new_stippler(rho, size_map)
        st.next_id = origin
        st.step_counter = origin  # the random start and split jitter of a shot: seed and `first` only
        st.size_scale = 1.0
        st.init_random()
        res = st.run()
        self.step_counter = st.step_counter
        self.size_scale = st.size_scale
        t["stipple"] = time.perf_counter() - t0
        return res

    def _follow(self, index, rho, grey_u8, size_map, t, flow=None) -> FrameResult:
        prev = self.prev
        t0 = time.perf_counter()
        if getattr(self.flow, "needs_frames", True):
            if flow is None:
                flow = self.flow(self.prev_grey_u8, grey_u8, index - 1)
                t["flow"] = time.perf_counter() - t0
            t1 = time.perf_counter()
            from .flow import advect

            xy = advect(prev.xy, flow)
            t["advect"] = time.perf_counter() - t1
        else:
            xy = self.flow.move(prev.xy, None, None, index - 1)
            t["flow"] = 0.0
            t["advect"] = time.perf_counter() - t0
        h, w = rho.shape
        keep = inside(xy, w, h)
        t0 = time.perf_counter()
        st = self._new_stippler(rho, size_map)
        st.set_points(xy[keep], prev.id[keep], next_id=prev.next_id)
        if len(st.xy) == 0:  # everything left the picture: start again
            st.init_random()
        lo, hi = self.ap.frame_lower, self.ap.frame_upper
        for k in range(self.ap.frame_iterations):
            # the flow moved ink (a zoom spreads the dots): the first iteration also gives
            # births and deaths where the cells are most off, so the tone holds
            balance = (self.sp.points or "tone") if self.ap.frame_balance and k == 0 else None
            st.step(lo, hi, balance_to=balance)
        st.relax(self.ap.frame_relax)
        res = st.result(fresh=False)
        self.step_counter = st.step_counter
        t["stipple"] = time.perf_counter() - t0
        return FrameResult(index, res, advected=int(keep.sum()), timings=t)
