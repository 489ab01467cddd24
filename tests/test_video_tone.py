"""Video frames that follow their own picture, and work only where it changed.

Every clip is synthetic and small (about 100-200 dots). A frame's tone error is
:func:`lbganim.metrics.coherence.tone_error` (mean |blur(ink) - blur(rho)| at twice the dot
spacing); it is compared with the tone error of the same frame stippled as a still image
(:func:`lbganim.stipple_image`, same parameters and seed), at the still's blur.
"""
from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import cv2
import numba
import numpy as np
import pytest

from lbganim.video.active import ActiveGrid
from lbganim.video.animate import AnimateParams, Animator
from lbganim.flow import make_flow
from lbganim.kernels import lbg as KL
from lbganim.kernels.active import tone_decide
from lbganim.kernels.voronoi import MAX_NEIGHBOURS, cell_stats_cached
from lbganim.metrics import coherence as M
from lbganim.params import StippleParams
from lbganim.stipple import Stippler
from lbganim.video.tone import regional_ratio

import naive

from helpers import (CLIP_H, CLIP_SP, CLIP_W, DP, TONE_H, TONE_SP, TONE_W, ExactFlow, flicker_run, half_moving_clip,
                     make_clip, motion_texture, pixel_centres, points, ratio_to_still, rho_of, run, smooth, smooth_noise,
                     translate, u8)

W, H, SP = TONE_W, TONE_H, TONE_SP  # about 150 dots on a mid-grey picture


# --------------------------------------------------------------------------------------------------
# kernels
# --------------------------------------------------------------------------------------------------

def test_subset_cells_equal_the_full_pass(rng):
    rho = smooth_noise(rng, 60, 80)
    st = Stippler(rho, StippleParams(size=3.0))
    st.set_points(rng.random((300, 2)) * (80, 60))
    full = st.compute_stats().copy()
    sites = rng.random(300) < 0.3
    part = st.compute_stats(sites=sites)
    # the same cells; the second pass starts from the first pass's neighbour lists, so
    # its cuts come in another order (last bits only)
    np.testing.assert_allclose(part[sites], full[sites], rtol=1e-12, atol=1e-9)
    assert st.cells_computed == 300 + int(sites.sum())
    # the kernel writes only the rows it is given
    stats = np.full_like(full, -7.0)
    grid = st._buckets()
    todo = np.flatnonzero(sites)
    none = np.empty((0, MAX_NEIGHBOURS), np.int32)
    cell_stats_cached(st.xy, 80.0, 60.0, grid, st.tables, 2, False, none, none, todo, 3, stats)
    # from nothing, as the first pass: bit-identical
    assert np.array_equal(stats[todo], full[todo]) and (stats[~sites] == -7.0).all()


def test_regional_ratio_known_answers(rng):
    xy = rng.random((400, 2)) * (100, 80)
    dots = np.full(400, 12.0)
    assert np.allclose(regional_ratio(xy, dots, dots, 100, 80, 10.0), 1.0)
    assert np.allclose(regional_ratio(xy, 0.5 * dots, dots, 100, 80, 10.0), 0.5)
    # the left half carries twice its ink: far from the seam the ratio is 2, right 1
    mass = np.where(xy[:, 0] < 50, 2.0, 1.0) * dots
    r = regional_ratio(xy, mass, dots, 100, 80, 4.0)
    assert np.allclose(r[xy[:, 0] < 30], 2.0, atol=0.02) and np.allclose(r[xy[:, 0] > 70], 1.0, atol=0.02)


def test_regional_ratio_kernels_equal_the_numpy_splat_bit_for_bit(rng):
    import naive

    # points outside the grid's first and last cell centres (clipped corners), on cell
    # centres and borders, and a dense random set
    xy = np.concatenate([rng.random((3000, 2)) * (317, 203), [[0.0, 0.0], [317.0, 203.0], [0.5, 202.9],
                                                             [158.5, 101.5], [316.99, 0.01]]])
    mass = rng.random(len(xy)) * 20.0
    dots = rng.random(len(xy)) * 15.0 + 1.0
    want = naive.regional_ratio(xy, mass, dots, 317, 203, 7.3)
    assert np.array_equal(regional_ratio(xy, mass, dots, 317, 203, 7.3), want)
    which = np.flatnonzero(rng.random(len(xy)) < 0.1)
    assert np.array_equal(regional_ratio(xy, mass, dots, 317, 203, 7.3, which), want[which])
    assert regional_ratio(xy, mass, dots, 317, 203, 7.3, which[:0]).shape == (0,)


def test_tone_decisions_only_outside_the_tolerance():
    n = 4000
    ids = np.arange(n, dtype=np.int64)
    ratio = np.where(ids % 2 == 0, 1.3, 0.7)  # alternately fuller / emptier than the region
    for regional, expect in ((1.05, None), (0.95, None), (1.3, KL.SPLIT), (0.7, KL.REMOVE)):
        dec = np.full(n, KL.KEEP, np.int8)
        tone_decide(dec, ratio * regional, np.full(n, regional), ids, 0, 5, 0.08, 0.5)
        if expect is None:
            assert (dec == KL.KEEP).all()
            continue
        changed = dec != KL.KEEP
        assert (dec[changed] == expect).all()
        # only the cells on the wrong side of their region, with the odds 2 gain |r - 1|
        cand = (ratio > 1.0) if expect == KL.SPLIT else (ratio < 1.0)
        assert not changed[~cand].any()
        assert abs(changed[cand].mean() - 2 * 0.5 * abs(regional - 1)) < 0.03
        again = np.full(n, KL.KEEP, np.int8)
        tone_decide(again, ratio * regional, np.full(n, regional), ids, 0, 5, 0.08, 0.5)
        assert np.array_equal(dec, again)  # seeded


# --------------------------------------------------------------------------------------------------
# the active set
# --------------------------------------------------------------------------------------------------

def test_static_half_stays_exactly_and_work_follows_the_moving_half():
    frames, flow = half_moving_clip()
    ap = AnimateParams()
    results = run(frames, flow, ap)
    spacing = math.sqrt(W * H / len(results[0].result.xy))
    # the growth around the moving half, and around the dots it unsettled at its edge
    margin = (2 * ap.active_grow + 1.0) * spacing
    for a, b in zip(results, results[1:]):
        pa, pb = a.result, b.result
        far = pa.xy[:, 0] < W / 2 - margin
        assert far.sum() > 0.2 * len(pa.xy)
        order = np.argsort(pb.id)
        pos = np.searchsorted(pb.id[order], pa.id[far])
        assert np.array_equal(pb.id[order][pos], pa.id[far]), "a static dot lost its id"
        assert np.array_equal(pb.xy[order][pos], pa.xy[far]), "a static dot moved"  # residual 0
        # the recomputed cells are those of the moving half and its neighbours
        moving = int((pa.xy[:, 0] >= W / 2).sum())
        near = int((pa.xy[:, 0] >= W / 2 - margin).sum())
        assert moving <= b.active <= near, (moving, b.active, near)
        # every active cell in the frame's first iteration, then those not yet settled
        # (freeze_threshold): at most the active share, at least its first iteration's part
        share = b.active / len(pa.xy)
        assert share / ap.frame_iterations - 0.01 <= b.recomputed <= share + 0.06, (b.recomputed, share)
    # the moving half keeps today's coherence: ids survive, dots sit where the flow puts them
    assert coherence(results, flow), coherence(results, flow)


def coherence(results, flow):
    """(worst survival, mean median residual) against the exact motion, if within today's bounds."""
    rows = []
    for a, b in zip(results, results[1:]):
        moved = a.result.xy + flow.flows[0][0, 0] * (a.result.xy[:, :1] >= W / 2)
        rows.append(M.pair(points(a.result), points(b.result), moved=moved))
    worst = min(r["survival"] for r in rows)
    resid = float(np.mean([r["residual_median"] for r in rows]))
    return (worst, resid) if worst >= 0.95 and resid <= 0.1 else False


def test_active_set_against_every_cell_every_frame():
    frames, flow = half_moving_clip(n=8)
    on = run(frames, flow, AnimateParams(active_set=True))
    off = run(frames, flow, AnimateParams(active_set=False))
    for a, b, f in zip(on[1:], off[1:], frames[1:]):
        rho = rho_of(f)
        ta, tb = M.tone_error(points(a.result), rho), M.tone_error(points(b.result), rho)
        assert ta <= 1.15 * tb + 0.003, (ta, tb)
        assert a.recomputed < 0.8 and b.recomputed == 1.0
    assert coherence(on, flow) and coherence(off, flow)


def test_reproducible_and_independent_of_the_thread_count():
    frames, flow = half_moving_clip(n=5)
    first = run(frames, flow)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        single = run(frames, flow)
    finally:
        numba.set_num_threads(threads)
    again = run(frames, flow)
    for a, b, c in zip(first, single, again):
        for other in (b, c):
            assert np.array_equal(a.result.xy, other.result.xy)
            assert np.array_equal(a.result.id, other.result.id)
            assert np.array_equal(a.result.diameter, other.result.diameter)


def test_grid_marks_changes_since_last_worked_on():
    grid = ActiveGrid(W, H, 6.0)
    g = np.full((H, W), 128, np.uint8)
    grid.reset(g)
    none = np.zeros((grid.gh, grid.gw, 2), np.float32)
    kw = dict(flow_threshold=0.25, change_threshold=0.03, grow=0.0)
    assert not grid.mark(g, none, np.zeros((0, 2)), **kw).any()
    # a slow fade: each frame changes less than the threshold, but it adds up
    marks = [grid.mark(np.full((H, W), 128 - 3 * k, np.uint8), none, np.zeros((0, 2)), **kw).all()
             for k in range(1, 6)]
    assert marks == [False, False, True, False, False]  # 9/255 > 0.03; then a new reference
    # sub-threshold flow is noise, above it the content moves
    along = np.zeros_like(none)
    along[..., 0] = 1.0
    assert not grid.mark(np.full((H, W), 116, np.uint8), 0.2 * along, np.zeros((0, 2)), **kw).any()
    assert grid.mark(np.full((H, W), 116, np.uint8), 0.3 * along, np.zeros((0, 2)), **kw).all()
    # an unsettled dot marks its cell, grown by its neighbours
    m = grid.mark(np.full((H, W), 116, np.uint8), none, np.array([[48.0, 36.0]]), **dict(kw, grow=1.0))
    assert m.sum() == pytest.approx(math.pi * (6.0 / grid.sx) ** 2, rel=0.5) and m.ravel()[
        grid.cell_of(np.array([[48.0, 36.0]]))].all()


def test_flow_kept_only_where_the_frames_show_motion(rng):
    """lbganim.video.motion: noise flow over a still picture is dropped; a moving disc keeps its
    flow (its uniform inside too, but no rim around it); a smooth pan below the noise keeps it where the flow
    explains the change."""
    from lbganim.video.motion import supported_flow

    w, h = 96, 72
    pic = smooth(9, h=h, w=w, lo=0.6, hi=0.9)
    noise = (rng.random((h, w, 2)).astype(np.float32) - 0.5) * 1.5
    a = u8(pic * (1 - 0.8 * disc(30, 36, 6, h, w)))
    b = u8(pic * (1 - 0.8 * disc(33, 36, 6, h, w)))
    flow = noise.copy()
    flow += disc(30, 36, 8, h, w)[..., None] * np.array([3.0, 0.0], np.float32)
    before = flow.copy()
    out = supported_flow(a, b, flow, noise=0.024, grow=2.0)
    assert np.array_equal(flow, before)  # the caller's flow is not modified
    far = disc(31, 36, 18, h, w) == 0  # beyond the change, its growth and the half-resolution test
    assert (out[far] == 0).all()  # noise over the still picture: dropped
    assert np.array_equal(out[36, 30], flow[36, 30])  # the disc moves
    # the region is closed, not grown: the flow's halo just outside the change is dropped
    # (a growth of 2 px kept x = 18, 19 on the disc's row), its uniform inside is kept
    assert (out[36, 16:20] == 0).all() and (out[36, 22:42] != 0).all()
    # identical frames: nothing moved
    assert not supported_flow(a, a, flow, noise=0.024, grow=2.0).any()
    # a smooth picture panning 0.4 px a frame changes by less than the noise, as the flow says
    y, x = np.mgrid[0:h, 0:w] + 0.5
    g0 = 0.5 + 0.3 * np.sin(x / 9.0)
    g1 = 0.5 + 0.3 * np.sin((x - 0.4) / 9.0)
    pan = np.zeros((h, w, 2), np.float32)
    pan[..., 0] = 0.4
    kept = supported_flow(u8(g0), u8(g1), pan, noise=0.024, grow=0.0)[..., 0] == 0.4
    assert kept.mean() > 0.5
    assert supported_flow(a, b, flow, noise=0.0, grow=2.0) is flow  # 0: the flow as it is
    # a flow on a grid of half the frames' size (computed on resized frames): the same
    # test on its own grid, the result on that grid
    half = cv2.resize(flow, (w // 2, h // 2), interpolation=cv2.INTER_AREA)
    out2 = supported_flow(a, b, half, noise=0.024, grow=2.0)
    assert out2.shape == half.shape
    assert (out2[far[::2, ::2]] == 0).all() and np.array_equal(out2[18, 15], half[18, 15])
    assert (out2[18, 11:21] != 0).all() and (out2[18, 8:10] == 0).all()


# --------------------------------------------------------------------------------------------------
# tone follows the content
# --------------------------------------------------------------------------------------------------

def disc(cx, cy, r, h=H, w=W):
    y, x = np.mgrid[0:h, 0:w] + 0.5
    return np.clip(r + 0.5 - np.hypot(x - cx, y - cy), 0.0, 1.0)


def test_dark_object_leaves_during_a_pan():
    """A dark disc leaves the picture to the right while the camera pans slowly over a
    light picture; the flow is estimated (DIS), so it is imperfect at the disc's edge.
    (128 x 96 with about 380 dots: with fewer, a still's own tone error is too noisy a yardstick.)"""
    n, w, h = 14, 128, 96
    sp = StippleParams(size=3.5)
    bg_big = smooth(5, h=h, w=w + 2 * n, lo=0.6, hi=0.92)
    frames = []
    for t in range(n):
        bg = bg_big[:, 2 * n - 2 * t: 2 * n - 2 * t + w]  # the picture moves 2 px right a frame
        frames.append(u8(bg * (1.0 - 0.85 * disc(70 + 5 * t, 48, 20, h, w))))  # the disc 5 px
    results = run(frames, make_flow("dis-fast"), sp=sp)
    old = run(frames, make_flow("dis-fast"), AnimateParams(active_set=False, tone_gain=0.0, frame_relax=0),
              sp=sp)
    gone = disc(70, 48, 18, h, w) > 0.5  # where the disc was at the start: light at the end
    old_ratios = []
    for t in range(1, n):
        rho = rho_of(frames[t])
        r, still = ratio_to_still(results[t].result, rho, sp)
        old_ratios.append(ratio_to_still(old[t].result, rho, sp)[0])
        assert r <= 1.25, (t, r)
    # the wide band alone leaves the ghost: the check discriminates
    assert max(old_ratios) > 1.25, old_ratios

    def count(xy):
        i = np.clip(xy[:, 1].astype(int), 0, h - 1)
        j = np.clip(xy[:, 0].astype(int), 0, w - 1)
        return int(gone[i, j].sum())

    last = results[-1].result
    assert count(last.xy) <= count(still["xy"]) + 1, (count(last.xy), count(still["xy"]))


def test_fade_from_dark_to_light():
    """A still picture fades from dark to light (the ink falls to a quarter in 12 frames)."""
    n, w, h = 12, 128, 96
    sp = StippleParams(size=3.5)
    pic = smooth(6, h=h, w=w, lo=0.6, hi=0.95)
    frames = [u8(pic * (1 - 0.85 * (1 - t / (n - 1)))) for t in range(n)]
    flows = ExactFlow([np.zeros((h, w, 2), np.float32)] * n)
    results = run(frames, flows, sp=sp)
    old = run(frames, flows, AnimateParams(active_set=False, tone_gain=0.0, frame_relax=0), sp=sp)
    new_ratios, old_ratios = [], []
    for t in range(1, n):
        rho = rho_of(frames[t])
        r, still = ratio_to_still(results[t].result, rho, sp)
        new_ratios.append(r)
        # the dots follow the fade: no more remain than a still has (the balance keeps the
        # count; the iteration after it may add a few)
        assert len(results[t].result.xy) <= 1.015 * len(still["xy"]) + 2
        old_ratios.append(ratio_to_still(old[t].result, rho, sp)[0])
    # With 300-1100 dots one still's own tone error swings by 25-50 % from frame to frame
    # (measured), so single frames are held to 1.6x and the clip to 1.25x on average
    assert max(new_ratios) <= 1.6 and np.mean(new_ratios) <= 1.25, new_ratios
    assert np.mean(old_ratios) > 1.3 * np.mean(new_ratios), (old_ratios, new_ratios)


def test_long_slow_motion_does_not_drift():
    """240 frames of a slow pan (0.3 px a frame, just above the flow threshold) over a fixed
    picture, with the exact flow: the tone error stays near a still's, with no upward trend."""
    n, w, h, speed = 240, 64, 48, 0.3
    big = smooth(7, h=h, w=w + int(speed * n) + 4)
    xs = np.arange(big.shape[1]) + 0.5
    frames = []
    for t in range(n):
        x = np.arange(w) + 0.5 + speed * (n - t)
        frames.append(u8(np.stack([np.interp(x, xs, big[r]) for r in range(h)])))
    flows = ExactFlow([np.full((h, w, 2), (speed, 0.0), np.float32)] * n)
    trends = []
    # about 140 dots: one run's error over a window swings by 5-20 % with the seed
    # (measured: last/first 0.98-1.20 over seeds 0-3), so the trend is held on three seeds
    for seed in range(3):
        sp = StippleParams(size=3.5, seed=seed)
        anim = Animator(sp, DP, AnimateParams(), flows)
        errors, ratios = [], []
        for t, f in enumerate(frames):
            res = anim.frame(t, f).result
            rho = rho_of(f)
            errors.append(M.tone_error(points(res), rho))
            if t % 60 == 59:
                ratios.append(ratio_to_still(res, rho, sp)[0])
        # a single still is a noisy yardstick too (see the fade), the average is not
        assert max(ratios) <= 1.5 and np.mean(ratios) <= 1.25, (seed, ratios)
        trends.append(np.mean(errors[-50:]) / np.mean(errors[10:60]))
    assert max(trends) <= 1.2 and np.mean(trends) <= 1.1, trends



def test_slow_exposure_drift_on_a_static_camera_is_followed():
    """A static camera whose exposure drifts slowly (the light picture 0.03 lighter over
    80 frames, 0.0004 a frame: always below the grid's grey-change test) and whose flow
    is zero: the ink follows the tone, and the error against stills does not grow as
    the drift goes on. (Unseen, such a drift on a static-camera clip left the floor's
    ink 5-8 % off and the tone error rising with the frames; here it rose from 2.3x a
    still's at frame 20 to 4.2x at frame 50.) Until the change adds up to ``tone_wake``
    nothing is worked on, so the early frames are a few percent off everywhere, which
    on a light picture is 2x a still's error."""
    n, w, h = 80, 128, 96
    sp = StippleParams(size=3.5)
    pic = smooth(8, h=h, w=w, lo=0.72, hi=0.9)
    frames = [u8(pic + 0.03 * t / (n - 1)) for t in range(n)]
    flows = ExactFlow([np.zeros((h, w, 2), np.float32)] * n)
    results = run(frames, flows, sp=sp)
    ratios, counts = [], []
    for t in (20, 50, n - 1):
        rho = rho_of(frames[t])
        r, still = ratio_to_still(results[t].result, rho, sp)
        ratios.append(r)
        counts.append((len(results[t].result.xy), len(still["xy"])))
    # the picture lost about 15 % of its ink: so did the dots, as a still's count says
    last, still_count = counts[-1]
    assert abs(last - still_count) <= 0.05 * still_count, counts
    assert ratios[1] <= ratios[0] and ratios[2] <= ratios[0], ratios


def walker_clip(n=20, w=160, h=120, seed=0):
    """A static camera (sensor noise 0.012) over a light textured floor, one dark walker
    crossing it at 1.5 px a frame."""
    rng = np.random.default_rng(seed)
    floor = smooth(11, h=h, w=w, lo=0.35, hi=0.9, scale=5.0)
    yy, xx = np.mgrid[0:h, 0:w] + 0.5
    out = []
    for t in range(n):
        g = floor.copy()
        g[((xx - 30 - 1.5 * t) / 6.0) ** 2 + ((yy - 55) / 16.0) ** 2 < 1] = 0.2
        out.append(u8(g + rng.normal(0, 0.012, g.shape)))
    return out


def test_static_camera_flicker_with_a_walker():
    """The flow-compensated tone flicker over a clip, as lbganim.bench.tone sums it, with
    the estimated (DIS) flow. The fast flow spreads the walker's motion over the still
    floor around it (a halo of 0.3-0.5 px a frame); the flow kept grown by a dot spacing
    around the walker carried that halo into the still dots beside it, which drifted and
    were pulled back: 1.46x the input's flicker here (1.73x on a 384x288 clip with two
    walkers). The kept region is closed instead (its holes fill, no rim grows): 1.16x."""
    frames = walker_clip()
    anim = Animator(StippleParams(size=3.0), DP, AnimateParams(), make_flow("dis-fast"))
    flicker, survival, _ = flicker_run(frames, anim)
    assert flicker <= 1.3, flicker
    assert survival >= 0.99, survival


def test_still_camera_frames_leave_births_and_deaths_to_the_tone_rule():
    """A still camera with a walker: a cell that the walker covers or uncovers has its mass
    jump, and the frame band split or removed it; the balance then removed the emptiest
    active cells around it. In a still camera's frames the band is wider and the balance
    has slack, so the tone rule alone gives births and deaths where a neighbourhood is off:
    fewer of them, less flicker, the same tone. (The old path is the static settings equal
    to the frame ones, with an exact balance.)"""
    sp = StippleParams(size=3.0)
    old_ap = AnimateParams(static_lower=0.45, static_upper=1.55, static_balance=0.0, static_step=1.0)
    flick, events, ratios = {}, {}, {}
    for name, ap in (("new", AnimateParams()), ("old", old_ap)):
        for seed in (0, 1):
            frames = walker_clip(n=30, seed=seed)
            anim = Animator(sp, DP, ap, make_flow("dis-fast"))
            f, survival, pts = flicker_run(frames, anim)
            assert survival >= 0.99, (name, seed, survival)
            flick[name, seed] = f
            events[name, seed] = sum(int((~np.isin(a["id"], b["id"])).sum() + (~np.isin(b["id"], a["id"])).sum())
                                     for a, b in zip(pts, pts[1:]))
            ratios[name, seed] = [ratio_to_still(SimpleNamespace(**pts[t]), rho_of(frames[t]), sp)[0]
                                  for t in (15, 29)]
    # measured: flicker 1.27 -> 1.19 and 1.19 -> 1.14, births and deaths 83 -> 58 and
    # 82 -> 60, tone against stills at frames 15 and 29 0.99-1.11 -> 1.00-1.09
    for seed in (0, 1):
        assert flick["new", seed] < 0.97 * flick["old", seed], flick
        assert events["new", seed] < 0.85 * events["old", seed], events
        assert max(ratios["new", seed]) <= 1.15, ratios
        assert np.mean(ratios["new", seed]) <= np.mean(ratios["old", seed]) + 0.02, ratios


def test_dim_footage_cut_restarts_the_shot():
    """A pan over a dim, low-contrast texture (grey 0.1-0.35) with a cut to another: the cut
    scored 0.033 in grey units, under the threshold, so the dots followed across it (the
    cut frame's tone 1.37x a still's, 15 % of the dots lost); found, the shot restarts."""
    frames = make_clip(translate(3.0, 1.0), 16, seed=1, cut_at=8, cut_seed=2)
    frames = [u8(0.1 + 0.25 * f.astype(np.float32) / 255.0) for f in frames]
    h, w = frames[0].shape
    sp = StippleParams(size=2.5)
    results = run(frames, make_flow("dis-fast"), sp=sp)
    assert [r.index for r in results if r.cut] == [8]
    for t in (8, 9, 12):
        r, _ = ratio_to_still(results[t].result, rho_of(frames[t]), sp)
        assert r <= 1.25, (t, r)


# --------------------------------------------------------------------------------------------------
# a moving camera: fewer, over-relaxed iterations
# --------------------------------------------------------------------------------------------------

def test_camera_moves_when_most_of_the_picture_moves():
    from lbganim.video.animate import camera_moves

    f = np.zeros((10, 10, 2), np.float32)
    assert not camera_moves(f, 0.25)
    f[:, :8, 0] = 0.3  # 80 % of the cells move by 0.3 px
    assert camera_moves(f, 0.25) and not camera_moves(f, 0.5)
    f[:, :3] = 0.0  # 50 %: half the picture moves, the other half is still
    assert not camera_moves(f, 0.25)


def test_overrelax_moves_kept_points_past_their_centroids_only():
    from lbganim.kernels.lbg import KEEP, REMOVE, SPLIT
    from lbganim.stipple.cells import overrelax

    xy = np.array([[10.0, 10.0], [20.0, 20.0], [30.0, 30.0], [0.5, 5.0]])
    decision = np.array([KEEP, SPLIT, REMOVE, KEEP], np.int8)
    out = np.array([[11.0, 9.0], [19.0, 20.0], [21.0, 20.0], [0.1, 5.0]])  # KEEP, 2 children, KEEP
    overrelax(out, xy, decision, 1.5, 40.0, 40.0)
    assert np.allclose(out[0], [11.5, 8.5])  # 1.5 times the way to the centroid
    assert np.array_equal(out[1:3], [[19.0, 20.0], [21.0, 20.0]])  # a split's children stay
    assert 0.0 < out[3, 0] < 1e-3 and out[3, 1] == 5.0  # kept inside the picture


def test_overrelax_equals_the_numpy_formula_bit_for_bit():
    from lbganim.kernels.lbg import KEEP
    from lbganim.stipple.cells import overrelax

    rng = np.random.default_rng(3)
    n = 500
    decision = rng.integers(0, 3, n).astype(np.int8)
    counts = decision.astype(np.int64)
    xy = rng.uniform(0.0, 64.0, (n, 2))
    out = rng.uniform(-1.0, 65.0, (int(counts.sum()), 2))  # some beyond the sides: clipped
    want = naive.overrelax(out, xy, decision, counts, 1.37, 64.0, 48.0)
    assert (decision == KEEP).sum() > 100 and not np.array_equal(want, out)
    overrelax(out, xy, decision, 1.37, 64.0, 48.0)
    assert np.array_equal(out, want)


def test_a_moving_camera_frame_takes_fewer_over_relaxed_iterations_for_the_same_tone():
    # pans: every frame is a moving-camera frame. The tone of one frame of a few hundred
    # dots swings with the seed (0.84-1.35 of a still's here), so the mean over pictures
    ap = AnimateParams()
    plain = dataclasses.replace(ap, camera_iterations=0)
    ratios = {"camera": [], "plain": []}
    n, speed = 16, 1.3
    for seed in (5, 6, 7):
        big = smooth(seed, w=W + int(speed * n) + 8)
        frames = [u8(np.stack([np.interp(np.arange(W) + 8.5 - speed * t, np.arange(big.shape[1]) + 0.5, big[r])
                               for r in range(H)])) for t in range(n)]
        flow = ExactFlow([np.full((H, W, 2), (speed, 0.0), np.float32)] * n)
        for name, params in (("camera", ap), ("plain", plain)):
            anim = Animator(SP, DP, params, flow)
            counters = []
            for t, f in enumerate(frames):
                res = anim.frame(t, f).result
                counters.append(anim.step_counter)
                if t >= 4 and t % 3 == 1:
                    ratios[name].append(ratio_to_still(res, rho_of(f), SP)[0])
            want = ap.camera_iterations if name == "camera" else ap.frame_iterations
            assert (np.diff(counters) == want).all(), (name, np.diff(counters))
    camera, plain_mean = np.mean(ratios["camera"]), np.mean(ratios["plain"])
    assert camera <= 1.05 * plain_mean, (camera, plain_mean)
    # a still picture with a mover keeps the frame iterations
    half, half_flow = half_moving_clip()
    anim = Animator(SP, DP, ap, half_flow)
    counters = []
    for t, f in enumerate(half):
        anim.frame(t, f)
        counters.append(anim.step_counter)
    assert (np.diff(counters) == ap.frame_iterations).all()


def test_a_fast_pan_gets_more_iterations_and_keeps_a_stills_tone():
    """A pan of about 3 dot spacings a frame (12 px on 160x120, 1.3k dots), with the exact
    flow: three over-relaxed iterations a frame left its tone drifting from a still's
    (mean 1.16-1.26, worst 1.37-1.49 over two seeds); five (fast_motion) keep it
    (0.97-0.99, worst 1.09-1.11). A slow pan keeps camera_iterations."""
    fast, slow = translate(12.0, 4.0), translate(1.5, 0.7)
    n = 12
    frames = make_clip(fast, n)
    flows = ExactFlow([fast.dense()] * n)
    sampled = (3, 6, 9, 11)
    means = {}
    for fm in (1.0, 0.0):
        ratios = []
        for seed in (0, 1):
            sp = CLIP_SP.replace(seed=seed)
            res = run(frames, flows, AnimateParams(fast_motion=fm), sp=sp)
            assert not any(r.cut for r in res)
            iterations = {len(r.result.history.points) for r in res[1:]}
            assert iterations == ({5} if fm else {3}), iterations
            ratios += [ratio_to_still(res[t].result, rho_of(frames[t]), sp)[0] for t in sampled]
        means[fm] = np.mean(ratios)
        if fm:
            assert max(ratios) <= 1.25 and means[fm] <= 1.1, ratios
    assert means[1.0] < 0.9 * means[0.0], means
    frames = make_clip(slow, 4)
    res = run(frames, ExactFlow([slow.dense()] * 4), sp=CLIP_SP)
    assert {len(r.result.history.points) for r in res[1:]} == {AnimateParams().camera_iterations}


def test_dots_a_fast_pan_carries_into_a_flat_patch_are_parted():
    """A pan of 2 dot spacings a frame over a texture with a flat dark disc on it (DIS
    flow): the frames show no motion inside the disc, so its flow there is 0 and its dots
    stay, while those carried in from its edge land on them, cells away from where the
    grid's flow test marked. Unmarked, those cells were not iterated and the pairs stayed
    (2-6 dots closer than 0.2 spacings to another in 7 of 13 frames, over three seeds):
    where the flow took dots is active too, and Lloyd steps part them."""
    from scipy.spatial import cKDTree

    g, p = motion_texture(1), pixel_centres()
    frames = []
    for t in range(14):
        q = p - np.array([6.0, 2.0]) * t
        v = np.where((q[:, 0] - 60) ** 2 + (q[:, 1] - 60) ** 2 < 32 ** 2, 0.12, g(q[:, 0], q[:, 1]))
        frames.append(u8(v.reshape(CLIP_H, CLIP_W)))
    for seed in (0, 1, 2):
        res = run(frames, make_flow("dis-fast"), sp=StippleParams(size=2.5, seed=seed))
        assert not any(r.cut for r in res)
        for r in res[1:]:
            xy = r.result.xy
            nearest = cKDTree(xy).query(xy, 2)[0][:, 1]
            assert nearest.min() >= 0.2 * math.sqrt(CLIP_W * CLIP_H / len(xy)), (seed, r.index)
