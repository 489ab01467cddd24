"""Coherent stipple animation (paper section 4.3): the per-frame loop, no file formats.

Frame 0 converges from one point. Every later frame starts from the previous frame's
dots moved by the forward flow (below ``flow_threshold`` the flow is taken for noise
and the dots stay), drops dots that left the picture, and runs a few LBG iterations
on its *active set* (:mod:`lbganim.active`): the cells where the picture moved or
changed, or the previous frame left something unsettled, and their neighbours. The
other dots stay exactly where they are and their cells are not computed.

Each iteration keeps the fixed wide band [frame_lower, frame_upper], so a cell whose
mass is anywhere near its ink keeps its dot (coherence), and adds births and deaths
where the *regional* tone is off (:mod:`lbganim.tone`): where a neighbourhood's mass
over its ink leaves [1 - tone_tolerance, 1 + tone_tolerance], its fullest cells
split or its emptiest lose their dots, by a seeded coin whose odds grow with the
error. So the tone follows the content (no ghost of a dark object that has left)
with no churn where it is right. A scene cut (the flow-compensated difference jumps)
re-converges from one point instead.
"""
from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from . import params as P
from .density import darkness, to_grey
from .flow import FLOW_METHODS, FlowProvider, inside
from .params import option
from .stipple import Result, Stippler


@P.register
@dataclass(frozen=True)
class AnimateParams(P.ParamGroup):
    """Per-frame stippling of an animation."""

    section = "animate"
    frame_iterations: int = option(4, lo=1, hi=10, help="LBG iterations per frame after the first")
    frame_relax: int = option(0, lo=0, hi=10, help="relaxation-only iterations closing each frame")
    frame_balance: bool = option(True, help="the last-but-one split/remove iteration of a frame also splits/removes "
                                            "the most off (active) cells until the ink matches the tone "
                                            "(else a zoom or a fade drifts off it)")
    frame_lower: float = option(0.45, lo=0.0, help="fixed remove threshold T_l of frames after the first")
    frame_upper: float = option(1.55, gt=0.0, help="fixed split threshold T_u of frames after the first")
    frame_fraction: float = option(1.0, gt=0.0, hi=1.0,
                                   help="share of the band's split/remove candidates that change per "
                                        "frame iteration (a seeded coin per cell)")
    tone_tolerance: float = option(0.08, lo=0.0, hi=1.0,
                                   help="births/deaths where a neighbourhood's mass/ink ratio is off by "
                                        "more than this (the tone follows the content)")
    tone_gain: float = option(0.5, lo=0.0, hi=1.0,
                              help="share of a neighbourhood's tone error corrected per iteration "
                                   "(0: no tone-driven births and deaths)")
    tone_radius: float = option(1.75, gt=0.0, hi=20.0,
                                help="blur of the regional tone, in dot spacings")
    active_set: bool = option(True, help="iterate only where the picture changed (else every cell of "
                                         "every frame)")
    flow_threshold: float = option(0.25, lo=0.0, hi=100.0,
                                   help="flow below this many pixels is noise: the dots stay put")
    change_threshold: float = option(0.03, gt=0.0, hi=1.0,
                                     help="grey change (0..1, averaged over half a dot spacing) since a "
                                          "place was last worked on that makes it active")
    move_threshold: float = option(0.1, lo=0.0, hi=100.0,
                                   help="a dot moved more than this many dot spacings beyond the flow "
                                        "keeps its neighbourhood active in the next frame (a Lloyd step "
                                        "of a converged still moves dots less than 0.07)")
    active_grow: float = option(1.5, lo=0.0, hi=20.0,
                                help="the active set grows by this many dot spacings (the neighbours)")
    flow: str = option("dis-fast", choices=FLOW_METHODS, help="optical flow method")
    flow_scale: float = option(1.0, gt=0.0, hi=1.0, help="compute the flow at this fraction of the resolution")
    scene_cut: float = option(0.12, gt=0.0, hi=1.0,
                              help="mean flow-compensated grey difference (0..1) that marks a scene cut")
    scene_cut_ratio: float = option(4.0, gt=1.0, hi=1000.0,
                                    help="... and how many times the recent median it must exceed")

    def _check_together(self):
        if self.frame_lower >= self.frame_upper:
            raise P.LbganimError(f"animate.frame_lower ({self.frame_lower}) must be below "
                                 f"animate.frame_upper ({self.frame_upper})")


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
    difference: float = 0.0  # flow-compensated grey difference to the previous frame
    timings: dict = field(default_factory=dict)
    #: share of the cells whose statistics the frame's iterations computed (1: all)
    recomputed: float = 1.0
    #: dots of the frame's active set at its start (all of them without an active set)
    active: int = 0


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
        self.differences: deque = deque(maxlen=10)
        self.step_counter = 0
        self.size_scale = 1.0  # found by frame 0 for a target count, kept after it
        self._lut = None
        self.grid = None  # lbganim.active.ActiveGrid, made by frame 0
        self.unsettled = np.zeros((0, 2))  # where the last frame left dots unsettled

    # -- state, for resuming -----------------------------------------------------
    def state(self) -> dict:
        """What a points file must hold besides the dots to continue exactly."""
        out = dict(next_id=self.prev.next_id, step_counter=self.step_counter,
                   size_scale=self.size_scale, differences=np.asarray(self.differences, np.float64),
                   mass_ratio=np.asarray(self.prev.mass_ratio, np.float64),
                   unsettled=np.asarray(self.unsettled, np.float64).reshape(-1, 2))
        if self.grid is not None and self.grid.reference is not None:
            out.update(grid_spacing=np.float64(self.grid.spacing), reference=self.grid.reference)
        return out

    def restore(self, points: dict, grey_u8: np.ndarray, width: int, height: int):
        """Continue after a saved frame (its points file and its source frame)."""
        from .stipple import History

        from .active import ActiveGrid

        n = len(points["id"])
        self.prev = Result(xy=points["xy"], diameter=points["diameter"], id=points["id"],
                           width=width, height=height, history=History(),
                           mass_ratio=points.get("mass_ratio", np.ones(n)), next_id=int(points["next_id"]))
        self.step_counter = int(points["step_counter"])
        self.size_scale = float(points["size_scale"])
        self.differences = deque(points["differences"].tolist(), maxlen=10)
        self.prev_grey_u8 = grey_u8
        self.unsettled = points.get("unsettled", np.asarray(points["xy"])).reshape(-1, 2)
        if "reference" in points:
            self.grid = ActiveGrid(width, height, float(points["grid_spacing"]))
            self.grid.reference = np.asarray(points["reference"], np.float32)
        else:
            self.grid = None

    # -- the loop ------------------------------------------------------------------
    def density_of(self, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(darkness float32 (H, W), grey uint8 (H, W)) of an RGB/grey frame."""
        if frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3:
            # the common case, fast: OpenCV's grey (the same Rec. 601 weights as
            # to_grey) and a 256-entry darkness table
            import cv2

            grey_u8 = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)
            if self._lut is None:
                self._lut = darkness(np.arange(256, dtype=np.float32) / 255.0, self.dp)
            return np.ascontiguousarray(self._lut[grey_u8]), grey_u8
        grey = to_grey(frame)
        return darkness(grey, self.dp), (grey * 255.0 + 0.5).astype(np.uint8)

    def frame(self, index: int, frame=None, *, rho=None, grey_u8=None, prepared: Prepared | None = None,
              size_map=None) -> FrameResult:
        """Stipple the next frame: an image, its density and 8-bit grey, or a
        :class:`Prepared` one (which may carry the flow from the previous frame)."""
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
        if self.prev is None:
            res = self._converge(rho, grey_u8, size_map, t)
            out = FrameResult(index, res, cut=False, timings=t, active=len(res.xy))
        else:
            out = self._follow(index, rho, grey_u8, size_map, t, flow)
        self.prev = out.result
        self.prev_grey_u8 = grey_u8
        return out

    def _new_stippler(self, rho, size_map):
        st = Stippler(rho, self.sp, size_map=size_map)
        st.step_counter = self.step_counter
        st.size_scale = self.size_scale
        return st

    def _converge(self, rho, grey_u8, size_map, t, next_id=0):
        from .active import ActiveGrid

        t0 = time.perf_counter()
        st = self._new_stippler(rho, size_map)
        st.next_id = next_id
        st.size_scale = 1.0
        st.init_random()
        res = st.run()
        self.step_counter = st.step_counter
        self.size_scale = st.size_scale
        h, w = rho.shape
        self.grid = ActiveGrid(w, h, math.sqrt(w * h / max(len(res.xy), 1)))
        self.grid.reset(grey_u8)
        self.unsettled = np.zeros((0, 2))
        t["stipple"] = time.perf_counter() - t0
        return res

    def is_cut(self, difference: float) -> bool:
        """Whether the frame starts a new scene: its flow-compensated difference to the
        previous frame is both large and far above the recent median. (One place, so
        another source of cuts, e.g. a shot list, can replace it.)"""
        recent = float(np.median(self.differences)) if self.differences else 0.0
        return difference > self.ap.scene_cut and difference > self.ap.scene_cut_ratio * recent

    def _follow(self, index, rho, grey_u8, size_map, t, flow=None) -> FrameResult:
        from .flow import sample_flow

        prev, ap = self.prev, self.ap
        t0 = time.perf_counter()
        needs_frames = getattr(self.flow, "needs_frames", True)
        diff = 0.0
        if needs_frames:
            if flow is None:
                flow = self.flow(self.prev_grey_u8, grey_u8, index - 1)
                t["flow"] = time.perf_counter() - t0
            t1 = time.perf_counter()
            disp = sample_flow(prev.xy, flow) if len(prev.xy) else np.zeros((0, 2))
            diff = compensated_difference(self.prev_grey_u8, grey_u8, flow)
        else:
            t1 = t0
            disp = self.flow.move(prev.xy, None, None, index - 1) - prev.xy
            t["flow"] = 0.0
        cut = needs_frames and self.is_cut(diff)
        if not cut:
            self.differences.append(diff)
        if cut:
            t["advect"] = time.perf_counter() - t1
            self.differences.clear()
            res = self._converge(rho, grey_u8, size_map, t, next_id=prev.next_id)
            return FrameResult(index, res, cut=True, difference=diff, timings=t, active=len(res.xy))
        use_active = ap.active_set and self.grid is not None
        if use_active:
            # sub-threshold flow is noise in still areas: those dots do not move at all
            disp[np.hypot(disp[:, 0], disp[:, 1]) < ap.flow_threshold] = 0.0
        xy = prev.xy + disp
        h, w = rho.shape
        keep = inside(xy, w, h)
        cells = None
        if use_active:
            cflow = self.grid.coarse_flow(flow, None if needs_frames else self.flow, index - 1)
            cells = self.grid.mark(grey_u8, cflow, self.unsettled, flow_threshold=ap.flow_threshold,
                                   change_threshold=ap.change_threshold, grow=ap.active_grow)
        t["advect"] = time.perf_counter() - t1
        t0 = time.perf_counter()
        st = self._new_stippler(rho, size_map)
        st.set_points(xy[keep], prev.id[keep], next_id=prev.next_id)
        if len(st.xy) == 0:  # everything left the picture: start again
            st.init_random()
        elif use_active:
            st.last_diameter = np.asarray(prev.diameter, np.float64)[keep]
            st.last_ratio = np.asarray(prev.mass_ratio, np.float64)[keep]
            st.active = self.grid.active_points(cells, st.xy)
        start_xy, start_ids = st.xy, st.ids
        n_active = int(st.active.sum()) if st.active is not None else len(st.xy)
        lo, hi = ap.frame_lower, ap.frame_upper
        adjust = self._tone_adjust(st) if ap.tone_gain > 0 else None
        for k in range(ap.frame_iterations):
            # the flow moved ink (a zoom spreads the dots, a fade lightens them): the
            # last-but-one split/remove iteration also gives births and deaths where the
            # cells are most off, so the count matches the tone (at the first one the
            # count drifts off again in a fade; at the last, neighbouring removals leave
            # holes that no iteration splits)
            at = max(ap.frame_iterations - 2, 0)
            balance = (self.sp.points or "tone") if ap.frame_balance and k == at else None
            # after the balance only the band acts (it splits the cells a removal left
            # too large); the tone rule would move the count off the balance again
            tone = adjust if not (ap.frame_balance and k > at) else None
            st.step(lo, hi, balance_to=balance, fraction=ap.frame_fraction, adjust=tone)
        st.relax(ap.frame_relax)
        res = st.result(fresh=False)
        self.step_counter = st.step_counter
        if use_active:
            self.unsettled = _unsettled(start_xy, start_ids, res.xy, res.id,
                                        ap.move_threshold * self.grid.spacing)
        t["stipple"] = time.perf_counter() - t0
        done = sum(st.history.points)
        return FrameResult(index, res, advected=int(keep.sum()), difference=diff, timings=t,
                           recomputed=st.cells_computed / done if done else 0.0, active=n_active)

    def _tone_adjust(self, st: Stippler):
        """The tone-driven births and deaths of one iteration of ``st`` (an ``adjust``
        for :meth:`Stippler.step`)."""
        from .kernels.active import tone_decide
        from .kernels.voronoi import MASS
        from .stipple import ink
        from .tone import regional_ratio

        ap = self.ap

        def adjust(decision, stats, target, ids):
            n = len(st.xy)
            mass = np.empty(n)
            dots = np.empty(n)
            act = st.active if st.active is not None else np.ones(n, bool)
            if not act.all():
                # the cells kept as they were: their last mass and ink
                dots[~act] = ink(st.last_diameter[~act])
                mass[~act] = st.last_ratio[~act] * dots[~act]
            mass[act] = stats[:, MASS]
            dots[act] = target
            sigma = ap.tone_radius * math.sqrt(st.width * st.height / max(n, 1))
            regional = regional_ratio(st.xy, mass, dots, st.width, st.height, sigma)[act]
            tone_decide(decision, np.ascontiguousarray(stats[:, MASS] / target), regional,
                        np.ascontiguousarray(ids), int(self.sp.seed), int(st.step_counter),
                        float(ap.tone_tolerance), float(ap.tone_gain))

        return adjust


def _unsettled(xy0, ids0, xy1, ids1, threshold) -> np.ndarray:
    """Where a frame's iterations changed something: dots born or moved by more than
    ``threshold`` (final positions) and dots removed (their start positions)."""
    order = np.argsort(ids0, kind="stable")
    sid = ids0[order]
    pos = np.clip(np.searchsorted(sid, ids1), 0, max(len(sid) - 1, 0))
    found = (sid[pos] == ids1) if len(sid) else np.zeros(len(ids1), bool)
    moved = ~found
    if found.any():
        d = xy1[found] - xy0[order][pos[found]]
        moved[found] = np.hypot(d[:, 0], d[:, 1]) > threshold
    dead = ~np.isin(ids0, ids1)
    return np.concatenate([xy1[moved], xy0[dead]])
