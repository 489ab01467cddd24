"""Coherent animation (paper section 4.3): dots travel with the content.

Every clip here is generated with a KNOWN motion: frame t shows a continuous texture (a sum of
sines, i.e. smooth noise) sampled at the pixel centres through the inverse of t steps of the motion,
so the motion is exact in our coordinate convention (docs/formats.md, "Coordinates"). The animation runs
with OpenCV's estimated flow (or an analytic flow), and is scored with
:func:`lbganim.metrics.coherence.pair` against the EXACT motion of the previous frame's dots.

What the motion implies (computed here, not hard-coded): the dots carried over from frame t are
those whose content stays in the picture, so with tone preserved

    births = 1 - ink(frame t content that stays) / ink(frame t+1)
    deaths = 1 - ink(frame t content that stays) / ink(frame t)

which is the share of area entering / leaving for a translation or rotation, and 1 - 1/s^2
births (and about as many deaths) for a zoom by s per frame.
"""
from __future__ import annotations

import functools

import numpy as np
import pytest

from lbganim.video.animate import AnimateParams, Animator, FrameResult, compensated_difference
from lbganim.density import darkness
from lbganim.errors import LbganimError
from lbganim.flow import FlowProvider, inside, make_flow
from lbganim.flow.analytic import ZoomFlow
from lbganim.metrics import coherence as M
from lbganim.params import StippleParams
from lbganim.stipple import Stippler

from helpers import (CLIP_CENTER, CLIP_H, CLIP_SP, CLIP_W, DP, make_clip, pixel_centres, rotate,
                     translate, zoom)

W, H, CENTER = CLIP_W, CLIP_H, CLIP_CENTER
SP = CLIP_SP  # about 1.3k dots on these textures


def implied(motion, rho_t, rho_n, ss=4):
    """(births, deaths) the motion implies for the frame pair (module docstring)."""
    p = pixel_centres(ss)
    stay = inside(motion.fwd(p), W, H)
    r = rho_t[p[:, 1].astype(int), p[:, 0].astype(int)]
    kept = float(r[stay].sum()) / ss ** 2
    return 1.0 - kept / float(rho_n.sum()), 1.0 - kept / float(rho_t.sum())


# --------------------------------------------------------------------------------------------------
# running and scoring
# --------------------------------------------------------------------------------------------------

def as_points(res):
    return dict(xy=res.xy, diameter=res.diameter, id=res.id, width=W, height=H)


def animate(frames, flow, ap=None):
    """Run an Animator frame by frame; returns (FrameResults, points dicts, densities)."""
    anim = Animator(SP, DP, ap or AnimateParams(), flow)
    out, pts, rhos = [], [], []
    for t, f in enumerate(frames):
        fr = anim.frame(t, f)
        assert isinstance(fr, FrameResult) and fr.index == t
        out.append(fr)
        pts.append(as_points(fr.result))
        rhos.append(darkness(f.astype(np.float32) / 255.0, DP))
    return out, pts, rhos


def from_scratch(frames):
    """Every frame stippled from one point by a fresh Stippler: no coherence at all.

    Returns (points with ids offset past the previous frame's, so no id is shared; the same
    points with ids 0..N-1 in every frame - the same numbers, unrelated dots; rhos).
    """
    pts, pts0, rhos, base = [], [], [], 0
    for f in frames:
        rho = darkness(f.astype(np.float32) / 255.0, DP)
        st = Stippler(rho, SP)
        st.init_random()
        res = st.run()
        pts.append(dict(as_points(res), id=res.id + base))
        pts0.append(dict(as_points(res), id=np.arange(len(res.id), dtype=np.int64)))
        base += res.next_id
        rhos.append(rho)
    return pts, pts0, rhos


def score(pts, rhos, motion, flicker=True):
    """Per-pair rows of pair() (+ flicker) against the exact motion, with the implied births."""
    rows = []
    flow = motion.dense()
    for a, b, ra, rb in zip(pts, pts[1:], rhos, rhos[1:]):
        r = M.pair(a, b, moved=motion.fwd(a["xy"]))
        if flicker:
            r.update(M.flicker(a, b, ra, rb, flow))
        r["births_implied"], r["deaths_implied"] = implied(motion, ra, rb)
        rows.append(r)
    return rows


def check_id_contract(results):
    """Ids unique per frame, a removed id never returns, new ids are above every earlier id."""
    gone, seen_max = set(), -1
    prev = None
    for fr in results:
        ids = fr.result.id
        assert len(np.unique(ids)) == len(ids)
        assert fr.result.next_id > ids.max()
        if prev is not None:
            assert not (set(ids.tolist()) & gone), "a removed id came back"
            new = ids[~np.isin(ids, prev)]
            assert (new > seen_max).all(), "a new dot reused an old id"
            gone |= set(prev.tolist()) - set(ids.tolist())
        seen_max = max(seen_max, int(ids.max()))
        prev = ids


MOTIONS = {
    "translate-subpixel": (translate(0.37, -0.61), "dis-medium", 8),
    "translate-integer": (translate(2.0, 0.0), "dis-fast", 8),
    "translate-diagonal": (translate(1.5, 0.7), "dis-fast", 8),
    "rotate": (rotate(1.0), "dis-medium", 8),
    "zoom": (zoom(1.03), "dis-medium", 12),
}
ZOOM_TRANSIENT = 5  # pairs before a zoom's births reach their steady state (see test_zoom_births)


@functools.lru_cache(maxsize=None)
def coherent_run(case):
    motion, flow, n = MOTIONS[case]
    frames = make_clip(motion, n)
    results, pts, rhos = animate(frames, make_flow(flow))
    return results, score(pts, rhos, motion)


def mean(rows, key, skip=0):
    return float(np.mean([r[key] for r in rows[skip:]]))


# --------------------------------------------------------------------------------------------------
# parameters
# --------------------------------------------------------------------------------------------------

def test_animate_params_validation():
    AnimateParams(frame_iterations=1)
    AnimateParams(frame_iterations=10)
    for bad in (0, 11, -1):
        with pytest.raises(LbganimError, match="frame_iterations"):
            AnimateParams(frame_iterations=bad)
    for lo, hi in ((1.0, 1.0), (1.2, 0.9)):
        with pytest.raises(LbganimError, match="frame_lower"):
            AnimateParams(frame_lower=lo, frame_upper=hi)
        with pytest.raises(LbganimError, match="static_lower"):
            AnimateParams(static_lower=lo, static_upper=hi)
    for bad in (-0.1, 1.5):
        with pytest.raises(LbganimError, match="static_balance"):
            AnimateParams(static_balance=bad)
        with pytest.raises(LbganimError, match="static_step"):
            AnimateParams(static_step=bad if bad > 0 else 0.0)
    with pytest.raises(LbganimError, match="flow"):
        AnimateParams(flow="lucas-kanade")


# --------------------------------------------------------------------------------------------------
# coherence under known motion, with the estimated (OpenCV) flow
# --------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("case", list(MOTIONS))
def test_dots_travel_with_the_content(case):
    results, rows = coherent_run(case)
    assert not any(fr.cut for fr in results), "a smooth clip must not be taken for a scene cut"
    check_id_contract(results)
    survival = [r["survival"] for r in rows]
    assert min(survival) >= 0.95, survival
    # nearly every dot is carried in: only those the flow takes out of the picture are dropped
    assert all(fr.advected > 0.9 * len(p.result.xy) for p, fr in zip(results, results[1:]))
    residual = mean(rows, "residual")
    if case == "zoom":
        # Under a zoom about 6 % of the dots are born each frame by splits; a split's first child
        # keeps the parent's id and jumps by about 0.4 spacings, and its neighbours make room, so
        # the MEAN residual reaches 0.1-0.13 in the steady state even with the exact (analytic)
        # flow, measured; the median survivor sits within 0.1 spacing of where the content took it.
        assert mean(rows, "residual_median") <= 0.1
        assert residual <= 0.15
    else:
        assert residual <= 0.1, [round(r["residual"], 3) for r in rows]
    # births and deaths as the motion implies
    skip = ZOOM_TRANSIENT if case == "zoom" else 0
    births, exp_b = mean(rows, "births", skip), mean(rows, "births_implied", skip)
    deaths, exp_d = mean(rows, "deaths"), mean(rows, "deaths_implied")
    assert abs(births - exp_b) <= 0.4 * exp_b + 0.005, (births, exp_b)
    assert abs(deaths - exp_d) <= 0.4 * exp_d + 0.005, (deaths, exp_d)


def test_zoom_births_follow_one_minus_inverse_scale_squared():
    """A zoom by s spreads the dots over s^2 the area: 1 - 1/s^2 of each frame's dots are new.

    The first frames lag behind: cells first grow inside the hysteresis band [T_l, T_u] before
    they split, so births reach 1 - 1/s^2 after a few frames (ZOOM_TRANSIENT).
    """
    s = 1.03
    results, rows = coherent_run("zoom")
    expected = 1.0 - 1.0 / s ** 2
    assert abs(mean(rows, "births_implied") - expected) < 0.005  # the helper agrees with theory
    late = mean(rows, "births", ZOOM_TRANSIENT)
    assert 0.6 * expected <= late <= 1.5 * expected, late
    # and about as many leave the picture: 1 - 1/s^2 of the area maps outside
    assert 0.6 * expected <= mean(rows, "deaths") <= 1.5 * expected


# --------------------------------------------------------------------------------------------------
# the incoherent baseline: a fresh stippling every frame
# --------------------------------------------------------------------------------------------------

def test_from_scratch_is_far_worse():
    motion, _, _ = MOTIONS["translate-diagonal"]
    n = 6
    frames = make_clip(motion, n)
    _, rows = coherent_run("translate-diagonal")
    rows = rows[: n - 1]  # the same frames
    pts, pts0, rhos = from_scratch(frames)
    base = score(pts, rhos, motion)
    # ids are meaningful: nothing survives, everything is born again
    assert mean(base, "survival") < 0.05
    assert mean(base, "births") > 0.9
    assert mean(rows, "survival") - mean(base, "survival") > 0.9
    # and, independent of ids, a fresh stippling flickers: the motion-compensated change of the
    # rendered dots is several times that of the coherent animation
    assert mean(rows, "flicker_dot_abs") < 0.6 * mean(base, "flicker_dot_abs")
    assert mean(rows, "flicker_tone_abs") < 0.8 * mean(base, "flicker_tone_abs")
    # numbering every frame 0..N-1 fakes survival, but the residual exposes it (dots far away)
    fake = score(pts0, rhos, motion, flicker=False)
    assert mean(fake, "survival") > 0.9
    assert mean(fake, "residual") > 1.0


# --------------------------------------------------------------------------------------------------
# flow direction: the forward flow, sampled at the dot, is the only right one
# --------------------------------------------------------------------------------------------------

class Wrapped(FlowProvider):
    """A provider that hands the Animator a transformed version of another provider's flow."""

    def __init__(self, inner, mode):
        self.inner, self.mode = inner, mode
        self.name = f"{mode}({inner.name})"

    def __call__(self, prev, next, frame_index=0):
        if self.mode == "same":
            return self.inner(prev, next, frame_index)
        if self.mode == "negated":
            return -self.inner(prev, next, frame_index)
        if self.mode == "backward":  # flow from t+1 to t used as if it were forward
            return self.inner(next, prev, frame_index)
        raise AssertionError(self.mode)


def wrapped_run(case, mode, n=5):
    motion, flow, _ = MOTIONS[case]
    frames = make_clip(motion, n)
    results, pts, rhos = animate(frames, Wrapped(make_flow(flow), mode))
    return results, score(pts, rhos, motion, flicker=False)


def coherent(results, rows):
    return (not any(fr.cut for fr in results) and min(r["survival"] for r in rows) >= 0.95
            and mean(rows, "residual") <= 0.1)


def test_flow_wrapper_changes_nothing():
    assert coherent(*wrapped_run("translate-diagonal", "same"))


@pytest.mark.parametrize("mode", ["negated", "backward"])
@pytest.mark.parametrize("case", ["translate-diagonal", "zoom"])
def test_wrong_flow_direction_breaks_coherence(case, mode):
    results, rows = wrapped_run(case, mode)
    assert not coherent(results, rows)
    if not any(fr.cut for fr in results):
        # dots moved against the content: off by about twice the motion (survival alone barely
        # notices - it stays near 0.96 - the residual is what exposes a wrong flow direction)
        assert mean(rows, "residual_median") > 0.25, mean(rows, "residual_median")


# --------------------------------------------------------------------------------------------------
# scene cuts
# --------------------------------------------------------------------------------------------------

def test_scene_cut_is_detected_and_restarts_ids():
    motion = translate(1.5, 0.7)
    cut_at = 4
    frames = make_clip(motion, 7, cut_at=cut_at)
    results, pts, rhos = animate(frames, make_flow("dis-fast"))
    assert [fr.cut for fr in results] == [t == cut_at for t in range(len(frames))]
    before, after = results[cut_at - 1].result, results[cut_at].result
    assert not np.isin(after.id, before.id).any(), "the new scene reuses ids of the old one"
    assert after.id.min() >= before.next_id
    assert results[cut_at].difference > 10 * max(fr.difference for fr in results[1:cut_at])
    check_id_contract(results)
    # the new scene is coherent again from the frame after the cut
    rows = score(pts[cut_at:], rhos[cut_at:], motion, flicker=False)
    assert min(r["survival"] for r in rows) >= 0.95
    assert mean(rows, "residual") <= 0.1


def test_compensated_difference_small_for_explained_motion():
    motion = translate(1.5, 0.7)
    a, b = make_clip(motion, 2)
    other = make_clip(motion, 1, seed=2)[0]
    exact = motion.dense()
    assert compensated_difference(a, b, exact) < 0.02
    assert compensated_difference(a, b, -exact) > 2 * compensated_difference(a, b, exact)
    assert compensated_difference(a, other, exact) > 0.12


# --------------------------------------------------------------------------------------------------
# analytic flow (Mandelbrot-style zoom): densities handed in directly
# --------------------------------------------------------------------------------------------------

def test_analytic_zoom_flow_animation():
    s, n = 1.03, 12
    motion = zoom(s)
    zf = ZoomFlow(tuple(CENTER), s, W, H)
    frames = make_clip(motion, n)
    anim = Animator(SP, DP, AnimateParams(), zf)
    results, pts, rhos = [], [], []
    for t, f in enumerate(frames):
        rho = darkness(f.astype(np.float32) / 255.0, DP)
        fr = anim.frame(t, rho=rho, grey_u8=f)
        if results:
            prev = results[-1].result
            assert fr.advected == int(inside(zf.move(prev.xy), W, H).sum())
            assert not fr.cut
        results.append(fr)
        pts.append(as_points(fr.result))
        rhos.append(rho)
    check_id_contract(results)
    rows = score(pts, rhos, motion, flicker=False)
    assert min(r["survival"] for r in rows) >= 0.95
    assert mean(rows, "residual_median") <= 0.1
    expected = 1.0 - 1.0 / s ** 2
    late = mean(rows, "births", ZOOM_TRANSIENT)
    assert 0.6 * expected <= late <= 1.5 * expected, late
    assert 0.6 * expected <= mean(rows, "deaths") <= 1.5 * expected


# --------------------------------------------------------------------------------------------------
# findings: behaviour that breaks the goals above (these fail until lbganim/animate.py is fixed)
# --------------------------------------------------------------------------------------------------

def ink_over_mass(points, rho):
    """Ink of the dots (pi d^2 / 4 each) over the density's mass: 1 when the tone is reproduced."""
    return float((np.pi / 4 * points["diameter"] ** 2).sum() / rho.sum(dtype=np.float64))


def test_target_point_count_holds_across_frames():
    """``StippleParams.points`` (``--points N``) must hold for the whole animation.

    Frame 0 reaches the count by scaling the dot size; later frames must keep that scale,
    or the dots shrink back to ``size`` and the count jumps (600 -> about 1250 here).
    """
    sp = StippleParams(size=3.0, points=600)
    motion = translate(1.0, 0.0)
    frames = make_clip(motion, 3)
    anim = Animator(sp, DP, AnimateParams(), make_flow("dis-fast"))
    results = [anim.frame(t, f) for t, f in enumerate(frames)]
    counts = [len(fr.result.xy) for fr in results]
    assert abs(counts[0] - 600) <= 12
    d0 = np.median(results[0].result.diameter)
    for fr in results[1:]:
        assert abs(len(fr.result.xy) - counts[0]) <= 0.05 * counts[0], counts
        assert np.median(fr.result.diameter) == pytest.approx(d0, rel=0.02)
    rows = score([as_points(fr.result) for fr in results],
                 [darkness(f.astype(np.float32) / 255.0, DP) for f in frames], motion, flicker=False)
    assert min(r["survival"] for r in rows) >= 0.95 and mean(rows, "births") < 0.05


def test_zoom_keeps_the_tone():
    """Under a sustained zoom the dots must keep carrying the ink the density asks for.

    A zoom spreads the dots over s^2 the area each frame; in the fixed frame band alone
    every cell would grow until it passed T_u before splitting, and the picture would
    carry about 17 % too little ink (measured at s = 1.03 without the per-frame balance).
    """
    motion, flow, n = MOTIONS["zoom"]
    frames = make_clip(motion, n)
    _, pts, rhos = animate(frames, make_flow(flow))
    ratios = [ink_over_mass(p, r) for p, r in zip(pts, rhos)]
    assert abs(ratios[0] - 1.0) < 0.02
    assert all(abs(q - 1.0) < 0.1 for q in ratios), [round(q, 3) for q in ratios]
