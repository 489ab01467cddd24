"""Coherent stipple animation (paper section 4.3): the per-frame loop, no file formats.

Frame 0 converges from one point. Every later frame starts from the previous frame's
dots moved by the forward flow (below ``flow_threshold`` the flow is taken for noise
and the dots stay), drops dots that left the picture, and runs a few LBG iterations
on its *active set* (:mod:`lbganim.video.active`): the cells where the picture moved or
changed, or the previous frame left something unsettled, and their neighbours. The
other dots stay exactly where they are and their cells are not computed.

The flow is kept only where the frames show motion (:mod:`lbganim.video.motion`: a fast
flow's noise and its halos around moving objects would shake the still dots), and a dot
that the frame's iterations moved by less than ``move_threshold`` returns to where the
flow put it, so settled areas keep still. Where the picture does not change, the tone
wake reads the darkness of the running mean of its grey
(:meth:`lbganim.video.active.ActiveGrid.steady`), so a camera's sensor noise wakes no
dots; where it is still and the tone is off (``tone_repair``), the next frame works there.

Each iteration keeps the fixed wide band [frame_lower, frame_upper], so a cell whose
mass is anywhere near its ink keeps its dot (coherence), and adds births and deaths
where the *regional* tone is off (:mod:`lbganim.video.tone`): where a neighbourhood's mass
over its ink leaves [1 - tone_tolerance, 1 + tone_tolerance], its fullest cells
split or its emptiest lose their dots, by a seeded coin whose odds grow with the
error. So the tone follows the content (no ghost of a dark object that has left)
with no churn where it is right. Where the camera is still (most of the picture does not
move) and only part of the picture changes, the band is wider, [static_lower,
static_upper], and the count is balanced only by what it is off beyond
``static_balance``: a cell that a mover covers or uncovers is no reason for a birth or
a death, nor is a small miss of the active set's count; the tone rule gives them where
a neighbourhood is off. A scene cut (found by :class:`lbganim.video.shots.CutDetector`,
or given) re-converges from one point instead, with ids and randomness that depend on
the seed and the cut's frame index only (:func:`lbganim.video.shots.shot_origin`), so every
shot can be rendered on its own.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .. import params as P
from ..flow import FlowProvider, inside
from ..params import AnimateParams  # noqa: F401 - defined with every group in params
from .shots import CutDetector, shot_origin
from ..stipple import Result, Stippler
from ..stipple.cells import TablePool


@dataclass
class Motion:
    """What a frame after the first derives from its frames and its shot's active grid
    alone, not from the dots (:meth:`Animator.motion`), so it can be computed ahead.

    ``grid``: the (width, height, spacing) of the grid it was computed on; ``prev_grey``
    the previous frame's grey it was computed from. A frame uses it only when both are
    its own (else it computes it again, with the same result).
    """

    grid: tuple
    prev_grey: np.ndarray | None
    flow: np.ndarray | None  # the flow where the frames show motion (lbganim.video.motion), on its grid
    coarse_flow: np.ndarray  # float32 (gh, gw, 2)
    coarse_grey: np.ndarray  # float32 (gh, gw) in [0, 1]
    coarse_darkness: np.ndarray | None  # float (gh, gw), for the tone wake


@dataclass
class Prepared:
    """What a frame needs before stippling, computable ahead of time (see
    :func:`prepare_frames`): its darkness, its 8-bit grey and the flow that leads to it
    (on the grid it is computed on, :meth:`lbganim.flow.FlowProvider.field`),
    the cut detector's thumbnail of it, the prefix tables of its darkness the cells
    integrate (:func:`lbganim.stipple.density_tables`) and, where the shot's grid was
    known in time, its :class:`Motion` (a colour animator's: one per ink)."""

    rho: np.ndarray
    grey_u8: np.ndarray
    flow: np.ndarray | None = None
    timings: dict = field(default_factory=dict)
    thumb: np.ndarray | None = None
    motion: Motion | list | None = None
    tables: np.ndarray | None = None


def prepare_frames(frames, animator: "Animator"):
    """Yield (index, :class:`Prepared`) for (index, frame) pairs.

    Density (and its prefix tables), optical flow, the cut thumbnail and the frame's
    :class:`Motion` depend on the frames (and the shot's dot spacing) alone, not on the
    dots, so they run ahead of the stippling (:func:`lbganim.video.pipeline.render_animation` runs this on a thread). The
    motion is computed with the grid the animator has when the frame is prepared; a frame
    whose shot's grid is not known yet (the first frames of a shot, while its first frame
    converges) or is another computes its motion when it is stippled. Either way the
    result is the same, whatever the threads' timing.
    """
    from .shots import thumbnail

    prev = None
    needs_frames = getattr(animator.flow, "needs_frames", True)
    ahead = getattr(animator, "ahead", None)
    tables_of = getattr(animator, "tables_of", None)
    for index, frame in frames:
        t0 = time.perf_counter()
        rho, grey = animator.density_of(frame)
        tables = tables_of(rho) if tables_of is not None else None
        t = {"density": time.perf_counter() - t0}
        flow = None
        if prev is not None and needs_frames:
            t0 = time.perf_counter()
            flow = animator.flow.field(prev, grey, index - 1)
            t["flow"] = time.perf_counter() - t0
        motion = None
        if ahead is not None and prev is not None:
            t0 = time.perf_counter()
            motion = ahead(prev, grey, flow, index)
            t["motion"] = time.perf_counter() - t0
        thumb = thumbnail(grey) if needs_frames else None
        prev = grey
        yield index, Prepared(rho, grey, flow, t, thumb=thumb, motion=motion, tables=tables)


@dataclass
class FrameResult:
    """One finished frame: its dots (a :class:`~lbganim.stipple.Result`) and what happened."""

    index: int
    result: Result
    cut: bool = False
    advected: int = 0  # dots carried in from the previous frame (after dropping leavers)
    difference: float = 0.0  # cut score against the previous frame (lbganim.video.shots.cut_score)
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
    darkness : callable(frame) -> (darkness float32 (H, W), grey uint8 (H, W)), optional
        For a source whose frames are not pictures (the Mandelbrot zoom's frames are its
        darkness already); default: the picture's darkness by ``density``.
    """

    def __init__(self, stipple: P.StippleParams, density: P.DensityParams, animate: AnimateParams,
                 flow: FlowProvider, *, darkness=None):
        self.sp, self.dp, self.ap = stipple, density, animate
        self.flow = flow
        self._darkness = darkness
        self.stippler: Stippler | None = None
        self.prev_grey_u8 = None
        self.prev: Result | None = None
        self.detector = CutDetector.from_params(animate)
        self.step_counter = 0
        self.size_scale = 1.0  # found by frame 0 for a target count, kept after it
        self._lut = None
        self._smap = None
        self._tables = TablePool()
        self.grid = None  # lbganim.video.active.ActiveGrid, made by frame 0
        self.unsettled = np.zeros((0, 2))  # where the last frame left dots unsettled
        #: the last frame's cell neighbours, the next frame's candidates (the cells are the
        #: same without them, bit for bit; with them the first pass of a frame costs what the
        #: others do, not a search from nothing: a fifth more a cell)
        self.neighbours = None
        #: (the grid's reference grey, its darkness), so the tone wake maps the grey once
        self._reference_darkness = (None, None)

    # -- state, for resuming -----------------------------------------------------
    def state(self) -> dict:
        """What a points file must hold besides the dots to continue exactly."""
        out = dict(next_id=self.prev.next_id, step_counter=self.step_counter,
                   size_scale=self.size_scale, differences=self.detector.state(),
                   mass_ratio=np.asarray(self.prev.mass_ratio, np.float64),
                   unsettled=np.asarray(self.unsettled, np.float64).reshape(-1, 2))
        if self.grid is not None and self.grid.reference is not None:
            out.update(grid_spacing=np.float64(self.grid.spacing), reference=self.grid.reference)
            if self.grid.steady_count is not None and (self.grid.steady_count > 1).any():
                # else they are the frame's own grey: restore starts them there
                out.update(steady_grey=self.grid.steady_grey, steady_count=self.grid.steady_count)
        return out

    def restore(self, points: dict, grey_u8: np.ndarray, width: int, height: int):
        """Continue after a saved frame (its points file and its source frame)."""
        from .active import ActiveGrid

        self.prev = Result.from_points(points, width, height)
        self.neighbours = None  # not saved: the same cells, searched from nothing once
        self.step_counter = int(points["step_counter"])
        self.size_scale = float(points["size_scale"])
        self.detector.restore(points["differences"], grey_u8)
        self.prev_grey_u8 = grey_u8
        self.unsettled = points.get("unsettled", np.asarray(points["xy"])).reshape(-1, 2)
        if "reference" in points:
            self.grid = ActiveGrid(width, height, float(points["grid_spacing"]))
            self.grid.reference = np.asarray(points["reference"], np.float32)
            if "steady_grey" in points:
                self.grid.steady_grey = np.asarray(points["steady_grey"], np.uint16)
                self.grid.steady_count = np.asarray(points["steady_count"], np.uint8)
            else:  # a frame converged, or one whose means were its own grey
                self.grid.restart(self.grid.coarse(grey_u8))
        else:
            self.grid = None

    # -- the loop ------------------------------------------------------------------
    def density_of(self, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(darkness float32 (H, W), grey uint8 (H, W)) of a frame."""
        from ..density import darkness_table, frame_density

        if self._darkness is not None:
            return self._darkness(frame)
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
        flow = motion = thumb = tables = None
        if prepared is not None:
            rho, grey_u8, flow = prepared.rho, prepared.grey_u8, prepared.flow
            motion, thumb, tables = prepared.motion, prepared.thumb, prepared.tables
            t = dict(prepared.timings)
        else:
            t = {}
            t0 = time.perf_counter()
            if rho is None:
                rho, grey_u8 = self.density_of(frame)
            t["density"] = time.perf_counter() - t0
        score = 0.0
        if getattr(self.flow, "needs_frames", True):
            cut, score = self.detector.update(grey_u8, cut, thumb=thumb)
        if self.prev is None or cut:
            res = self._converge(rho, grey_u8, size_map, t, first=index, tables=tables)
            out = FrameResult(index, res, cut=self.prev is not None, difference=score, timings=t,
                              active=len(res.xy))
        else:
            out = self._follow(index, rho, grey_u8, size_map, t, flow, motion, tables)
            out.difference = score
        self.prev = out.result
        self.prev_grey_u8 = grey_u8
        return out

    def _new_stippler(self, rho, size_map, tables=None, **counters):
        if size_map is None and self.sp.size_model == "map":
            size_map = self._size_map(rho.shape)
        return Stippler(rho, self.sp, size_map=size_map, tables=tables if size_map is None else None,
                        **counters)

    def tables_of(self, rho) -> np.ndarray | None:
        """The prefix tables of a frame's darkness (:func:`lbganim.stipple.density_tables`),
        made ahead of the stippling (on the prefetch thread: serially, beside the
        stippler's parallel kernels); None for the size-map model (its map is read by
        the stippling)."""
        if self.sp.size_model == "map":
            return None
        return self._tables.tables(rho, self.sp, parallel=False)

    def _size_map(self, shape):
        """The size-map image of ``stipple.size_map`` at the frames' size (read once)."""
        if self._smap is None or self._smap.shape != tuple(shape):
            from ..density import load_map

            self._smap = load_map(self.sp.size_map, shape)
        return self._smap

    def _converge(self, rho, grey_u8, size_map, t, first=0, tables=None):
        from .active import ActiveGrid

        t0 = time.perf_counter()
        origin = shot_origin(first)
        if self.prev is not None and self.prev.next_id > origin:
            raise P.LbganimError(f"the shot before frame {first} used more ids than a shot may "
                                 f"(next id {self.prev.next_id} > {origin})")
        # the random start and split jitter of a shot: the seed and `first` only
        st = self._new_stippler(rho, size_map, tables, step_counter=origin, next_id=origin)
        st.init_random()
        res = st.run()
        self.neighbours = st.neighbour_cache()
        self.step_counter = st.step_counter
        self.size_scale = st.size_scale
        h, w = rho.shape
        self.grid = ActiveGrid(w, h, math.sqrt(w * h / max(len(res.xy), 1)))
        self.grid.reset(grey_u8)
        self.unsettled = np.zeros((0, 2))
        t["stipple"] = time.perf_counter() - t0
        return res

    def _follow(self, index, rho, grey_u8, size_map, t, flow=None, motion=None, tables=None) -> FrameResult:
        from ..flow import sample_flow

        prev, ap = self.prev, self.ap
        t0 = time.perf_counter()
        needs_frames = getattr(self.flow, "needs_frames", True)
        use_active = ap.active_set and self.grid is not None
        if needs_frames and flow is None:
            flow = self.flow.field(self.prev_grey_u8, grey_u8, index - 1)
            t["flow"] = time.perf_counter() - t0
        t1 = time.perf_counter()
        if use_active:
            grid = self.grid
            if not (isinstance(motion, Motion) and motion.grid == _grid_key(grid)
                    and motion.prev_grey is self.prev_grey_u8):
                # not prepared ahead, or on another shot's grid: the same work, now
                motion = self.motion(self.prev_grey_u8, grey_u8, flow, index, grid)
            if needs_frames:
                flow = motion.flow
        if needs_frames:
            disp = (sample_flow(prev.xy, flow, check_flow=False, size=(grey_u8.shape[1], grey_u8.shape[0]))
                    if len(prev.xy) else np.zeros((0, 2)))
        else:
            disp = self.flow.move(prev.xy, None, None, index - 1) - prev.xy
            t["flow"] = 0.0
        if use_active:
            # sub-threshold flow is noise in still areas: those dots do not move at all
            speed = np.hypot(disp[:, 0], disp[:, 1])  # each dot's, read again below
            noise = speed < ap.flow_threshold
            disp[noise] = 0.0
            speed[noise] = 0.0
        xy = prev.xy + disp
        h, w = rho.shape
        keep = inside(xy, w, h)
        cells = still = None
        if use_active:
            dark = motion.coarse_darkness
            if needs_frames:
                # a camera's frames: where they do not change, the tone wake reads the darkness
                # of their running means (sensor noise wakes no dots; ActiveGrid.steady; the grey
                # test's threshold is well above the noise). Procedural frames have no noise
                mean, still = grid.steady(motion.coarse_grey, motion.coarse_flow, frames=ap.still_frames,
                                          flow_threshold=ap.flow_threshold,
                                          change_threshold=ap.change_threshold)
                if still is not None and dark is not None:
                    # (elsewhere the mean is the frame's grey, and its darkness the frame's)
                    dark = dark.copy()
                    dark[still] = self._coarse_darkness(mean[still])
            if ap.tone_wake > 0:
                self.unsettled = np.concatenate([self.unsettled, self._tone_changed(dark)])
            # where the flow took dots beyond the grown marks of where they came from is
            # active too. The grid's flow test reads the flow where content was, and a fast
            # pan's dots land cells away: in a flat patch (a dark disc, which the frames show
            # no motion inside: its flow is 0) the dots that came in from its edge landed on
            # the still ones, in cells no test marked, and no iteration parted them (a dark
            # 640x360 pan: 96-182 dots closer than 0.15 spacings to another after 18 frames,
            # seen as dark bars; none now)
            landed = xy[keep & (speed > ap.active_grow * grid.spacing)]
            cells = grid.mark(grey_u8, motion.coarse_flow, np.concatenate([self.unsettled, landed]),
                              flow_threshold=ap.flow_threshold,
                              change_threshold=ap.change_threshold, grow=ap.active_grow,
                              coarse=motion.coarse_grey)
            if ap.tone_wake > 0:
                # the reference's darkness follows the reference (mark renews it in `cells`)
                self._reference_darkness = (grid.reference, np.where(cells, dark,
                                                                     self._reference_darkness[1]))
        t["advect"] = time.perf_counter() - t1
        t0 = time.perf_counter()
        st = self._new_stippler(rho, size_map, tables, step_counter=self.step_counter,
                                size_scale=self.size_scale)
        known = {}
        if use_active:
            known = dict(diameter=np.asarray(prev.diameter)[keep], mass_ratio=np.asarray(prev.mass_ratio)[keep],
                         active=self.grid.active_points(cells, xy[keep]),
                         freeze=ap.freeze_threshold * self.grid.spacing)
        st.set_points(xy[keep], prev.id[keep], next_id=prev.next_id, neighbours=self.neighbours, **known)
        if len(st.xy) == 0:  # everything left the picture: start again
            st.init_random()
        start_xy, start_ids = st.xy, st.ids
        n_active = int(st.active.sum()) if st.active is not None else len(st.xy)
        lo, hi, balancing, slack = ap.frame_lower, ap.frame_upper, ap.frame_balance, 0.0
        adjust = self._tone_adjust(st) if ap.tone_gain > 0 else None
        iterations = ap.frame_iterations
        moving = use_active and camera_moves(motion.coarse_flow, ap.flow_threshold)
        if moving and ap.camera_iterations:
            # nearly every cell is worked on in every iteration: over-relaxed steps reach
            # the same tone in fewer (on the camera-motion bench clip, 3 at 1.5 against 4
            # plain: tone against stills mean 1.07 both, a fifth fewer cells computed)
            iterations = ap.camera_iterations
            if needs_frames:  # filmed: a zoom's analytic flow spreads dots, it brings in none
                iterations += _fast_iterations(speed, self.grid.spacing, ap)
            st.overrelax = ap.camera_overrelax
        elif (use_active and not moving and adjust is not None
              and n_active <= STILL_PICTURE * len(st.xy)):
            # a still camera, and movers on a still background. A cell that a mover
            # covers or uncovers has its mass jump, and the band split or removed it; the
            # balance then removed the emptiest active cells, on the still floor around
            # the movers. Here the tone rule alone gives births and deaths, where a
            # neighbourhood is off, and the balance only corrects a count off by more
            # than static_balance (static-camera walkers, 1280x720, 100 frames: tone
            # flicker over the input's 1.30 -> 1.19, tone against stills 1.23 / 1.07 ->
            # 1.21 / 1.05). A picture
            # that changes as a whole (a fade) keeps the balance: it follows the tone
            # in a frame or two, the tone rule alone lags it
            lo, hi, slack = ap.static_lower, ap.static_upper, ap.static_balance
            balancing = balancing and slack < 1.0
            # damped steps (static_step < 1) move the still dots beside a passing walker,
            # pulled to and fro by its cells' changes, less (docs/video.md)
            st.overrelax = ap.static_step
        for k in range(iterations):
            # the flow moved ink (a zoom spreads the dots, a fade lightens them): the
            # last-but-one split/remove iteration also gives births and deaths where the
            # cells are most off, so the count matches the tone (at the first one the
            # count drifts off again in a fade; at the last, neighbouring removals leave
            # holes that no iteration splits)
            at = max(iterations - 2, 0)
            balance = (self.sp.points or "tone") if balancing and k == at else None
            # after an exact balance only the band acts (it splits the cells a removal
            # left too large); the tone rule would move the count off the balance again.
            # A balance with slack leaves the count to the tone rule within it
            tone = adjust if not (balancing and k > at and slack == 0.0) else None
            st.step(lo, hi, balance_to=balance, fraction=ap.frame_fraction, adjust=tone, balance_slack=slack)
        st.relax(ap.frame_relax)
        res = st.result(fresh=False)
        self.neighbours = st.neighbour_cache()
        self.step_counter = st.step_counter
        if use_active and ap.snap:
            _snap(res.xy, res.id, start_xy, start_ids, ap.move_threshold * self.grid.spacing)
        if use_active:
            self.unsettled = _unsettled(start_xy, start_ids, res.xy, res.id,
                                        ap.move_threshold * self.grid.spacing)
            if ap.tone_repair > 0 and still is not None and len(res.xy):
                # where the picture is still (elsewhere it moves or changes, and is worked on)
                off = _tone_off(res, ap)
                self.unsettled = np.concatenate([self.unsettled, off[still.ravel()[grid.cell_of(off)]]])
        t["stipple"] = time.perf_counter() - t0
        done = sum(st.history.points)
        return FrameResult(index, res, advected=int(keep.sum()), timings=t,
                           recomputed=st.cells_computed / done if done else 0.0, active=n_active)

    def _tone_changed(self, now) -> np.ndarray:
        """Centres of the grid cells whose darkness moved by more than ``tone_wake`` of
        itself since they were last worked on (``now``: the frame's coarse darkness,
        :attr:`Motion.coarse_darkness`). The grid's own test is a grey change
        (``change_threshold`` 0.03), which on a light floor of darkness 0.2 is a 15 %
        change of tone: a slow exposure drift of 0.01-0.016 grey on a static-camera
        clip went unseen and left the floor's ink 5-8 % off (three quarters of the
        excess tone error over a still's, at frame 80, in places never worked on)."""
        grid = self.grid
        if grid.reference is None:
            self._reference_darkness = (None, now)
            return np.zeros((0, 2))
        ref, then = self._reference_darkness
        if ref is not grid.reference:  # a new shot's or a restored grid: from its grey
            then = self._coarse_darkness(grid.reference)
        self._reference_darkness = (grid.reference, then)
        off = np.abs(now - then) > self.ap.tone_wake * then
        return grid.centres()[off.ravel()]

    def _coarse_darkness(self, coarse_grey) -> np.ndarray:
        """The darkness (float64) of a coarse grey (in [0, 1]: the grid's cell means, or
        their running means, :meth:`lbganim.video.active.ActiveGrid.steady`), linear
        between the 256 levels of the table (np.interp's values; it searches for the
        levels, which took twice as long)."""
        if self._lut is None:
            from ..density import darkness_table

            self._lut = darkness_table(self.dp)
        u = np.clip(np.asarray(coarse_grey, np.float64) * 255.0, 0.0, 255.0)
        i = np.minimum(u.astype(np.intp), 254)
        lut = self._lut.astype(np.float64)
        return lut[i] + (u - i) * (lut[i + 1] - lut[i])

    # -- what a frame derives from its frames alone --------------------------------------
    def motion(self, prev_grey_u8, grey_u8, flow, index: int, grid) -> Motion:
        """Frame ``index``'s :class:`Motion` on ``grid`` (an :class:`~lbganim.video.active.ActiveGrid`,
        whose geometry alone is read): the flow from the previous frame kept where the
        frames show motion (``motion_noise``, closed by ``motion_grow`` dot spacings), its
        mean over the grid's cells (an analytic flow's at their centres), the frame's grey
        and darkness over the cells."""
        from .motion import supported_flow

        ap = self.ap
        if getattr(self.flow, "needs_frames", True):
            if ap.motion_noise > 0:
                # the flow where the frames show no change is noise (lbganim.video.motion)
                flow = supported_flow(prev_grey_u8, grey_u8, flow, noise=ap.motion_noise,
                                      grow=ap.motion_grow * grid.spacing)
            cflow = grid.coarse_flow(flow)
        else:
            flow, cflow = None, grid.coarse_flow(None, self.flow, index - 1)
        g = grid.coarse(grey_u8)
        dark = self._coarse_darkness(g) if ap.tone_wake > 0 else None
        return Motion(_grid_key(grid), prev_grey_u8, flow, cflow, g, dark)

    def ahead(self, prev_grey_u8, grey_u8, flow, index: int) -> Motion | None:
        """:meth:`motion` on the current shot's grid, for a frame prepared ahead (by
        :func:`prepare_frames`, on the prefetch thread); None where there is none yet."""
        grid = self.grid  # read once: the stippling thread may start a new shot's
        if not self.ap.active_set or grid is None:
            return None
        if flow is None and getattr(self.flow, "needs_frames", True):
            return None
        return self.motion(prev_grey_u8, grey_u8, flow, index, grid)

    def _tone_adjust(self, st: Stippler):
        """The tone-driven births and deaths of one iteration of ``st`` (an ``adjust``
        for :meth:`Stippler.step`)."""
        from ..kernels.active import tone_decide
        from ..kernels.voronoi import MASS
        from ..stipple import ink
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
            regional = regional_ratio(st.xy, mass, dots, st.width, st.height, sigma, np.flatnonzero(act))
            tone_decide(decision, np.ascontiguousarray(stats[:, MASS] / target), regional,
                        np.ascontiguousarray(ids), int(self.sp.seed), int(st.step_counter),
                        float(ap.tone_tolerance), float(ap.tone_gain))

        return adjust


#: share of a frame's dots active at its start above which a still camera's picture is
#: taken to change as a whole (a fade, an exposure change: all of them; static-camera
#: walkers 0.45-0.62, the benchmark's static clip 0.02-0.06): it keeps the frame band and
#: the balance, not the static ones
STILL_PICTURE = 0.75

#: share of the active grid's cells the flow moves above which the camera is taken to move
#: (camera_iterations): 0.86-0.9 on the benchmark's pan and zoom, 0.01 on its static camera;
#: a picture half of which moves keeps the frame iterations
CAMERA_MOVES = 0.75

#: most iterations that fast camera motion gives a frame (fast_motion): the paper's 3-5
MAX_FAST_ITERATIONS = 5


def _fast_iterations(speed, spacing: float, ap: AnimateParams) -> int:
    """Iterations a moving camera's frame gets beyond ``camera_iterations``: one for every
    ``fast_motion`` dot spacings its dots moved (``speed``: each dot's, in pixels; the
    median counts), while the frame has fewer than :data:`MAX_FAST_ITERATIONS`.

    A pan brings in a strip of new picture as deep as its motion, which the border's
    cells fill by splits, and three iterations a frame left a fast pan's strip short of a
    still's tone: a dark 640x360 pan at 2.3-3.2 spacings a frame (DIS flow) drifted from
    1.00 to 1.18 of a still's tone error over 18 frames, 1.19 with a near-exact flow (a
    homography fitted to it); four iterations 1.09, five 1.06. On a 12 px a frame pan
    with the exact flow, the picture without the last 3 frames' strips scored the same
    with three or five (0.90-1.06), the whole frame 1.10-1.27 against 0.95-1.13. The
    benchmark's camera clips move 0.38-0.54 spacings a frame and keep three."""
    if ap.fast_motion <= 0.0 or len(speed) == 0:
        return 0
    moved = float(np.median(speed)) / spacing
    return max(0, min(int(moved / ap.fast_motion), MAX_FAST_ITERATIONS - ap.camera_iterations))


def camera_moves(coarse_flow, flow_threshold: float) -> bool:
    """Whether the flow moves most of the picture (more than :data:`CAMERA_MOVES` of the
    grid's cells by ``flow_threshold`` px or more): a moving camera or a zoom, not a
    static camera with movers."""
    f = np.asarray(coarse_flow, np.float32)
    moved = f[..., 0] * f[..., 0] + f[..., 1] * f[..., 1] >= np.float32(flow_threshold * flow_threshold)
    return bool(moved.mean() > CAMERA_MOVES)


def _grid_key(grid) -> tuple:
    """What a :class:`Motion` depends on of its grid."""
    return (grid.width, grid.height, grid.spacing)


def _snap(xy1, ids1, xy0, ids0, threshold):
    """Dots of ``xy1`` (in place) that moved by less than ``threshold`` from where they
    started the frame (``xy0``, the same ids) return there: a Lloyd step of a settled
    area moves its dots by a few hundredths of a spacing, back and forth from frame to
    frame, which is flicker and no better a picture."""
    from ..kernels.frame import snap

    snap(xy1, np.ascontiguousarray(ids1, np.int64), np.ascontiguousarray(xy0, np.float64),
         np.ascontiguousarray(ids0, np.int64), float(threshold))


def _tone_off(res: Result, ap: AnimateParams) -> np.ndarray:
    """Where a frame's dots leave the tone off: the dots whose neighbourhood's mass over
    ink (:func:`lbganim.video.tone.regional_ratio`, from every cell's last mass/ink ratio)
    is off by more than ``tone_repair``. The next frame works there, and its tone rule
    brings the neighbourhood back within ``tone_tolerance``. Without it a still place is
    worked on only when the picture changes, and keeps the tone error its first frame
    left (where a camera's sensor noise woke dots at random, their tone rule refined a
    static-camera clip's floor to 0.89x a still's tone error, at 1.4x the input's
    flicker)."""
    from ..stipple import ink
    from .tone import regional_ratio

    k = ink(np.asarray(res.diameter, np.float64))
    mass = np.asarray(res.mass_ratio, np.float64) * k
    sigma = ap.tone_radius * math.sqrt(res.width * res.height / len(res.xy))
    r = regional_ratio(res.xy, mass, k, res.width, res.height, sigma)
    return np.asarray(res.xy, np.float64)[np.abs(r - 1.0) > ap.tone_repair]


def _unsettled(xy0, ids0, xy1, ids1, threshold) -> np.ndarray:
    """Where a frame's iterations changed something: dots born or moved by more than
    ``threshold`` (final positions) and dots removed (their start positions)."""
    from ..kernels.frame import unsettled

    return unsettled(np.ascontiguousarray(xy0, np.float64), np.ascontiguousarray(ids0, np.int64),
                     np.ascontiguousarray(xy1, np.float64), np.ascontiguousarray(ids1, np.int64),
                     float(threshold))
