"""The still picture's running means (lbganim.video.active.ActiveGrid.steady) and the tone
repair: a camera's sensor noise wakes no dots, motion is followed at once."""
from __future__ import annotations

import numpy as np
import pytest

from lbganim.flow import make_flow
from lbganim.params import StippleParams
from lbganim.video.active import STEADY_SCALE, ActiveGrid
from lbganim.video.animate import AnimateParams, Animator

from helpers import DP, ExactFlow, flicker_run, noisy_floor_clip, points, ratio_to_still

KW = dict(flow_threshold=0.25, change_threshold=0.03)


def test_steady_means_known_answers(rng):
    grid = ActiveGrid(64, 48, 6.0)
    grid.reset(np.full((48, 64), 128, np.uint8))
    shape = (grid.gh, grid.gw)
    none = np.zeros(shape + (2,), np.float32)
    base = np.float32(128 / 255)
    seen = [np.full(shape, base, np.float32)]  # the converged frame's grey
    for k in range(1, 12):
        g = (base + rng.normal(0, 0.005, shape)).astype(np.float32)
        seen.append(g)
        out, still = grid.steady(g, none, frames=4, **KW)
        assert still.all()
        if k < 4:  # the plain mean of the frames so far (the means are kept in 1/65535)
            assert np.abs(out - np.mean(seen, axis=0)).max() < 2.0 / STEADY_SCALE
        else:  # then an exponential one over 4 frames
            assert np.abs(out - (prev + (g - prev) / 4)).max() < 2.0 / STEADY_SCALE
        prev = grid.steady_grey.astype(np.float32) / np.float32(STEADY_SCALE)
    assert grid.steady_count.max() == 4
    assert np.std(out) < 0.5 * 0.005  # the noise averaged out
    # a change above the threshold in one cell, motion in another: the frame's grey there
    g = np.full(shape, base, np.float32)
    g[2, 3] += 0.2
    flow = none.copy()
    flow[5, 6] = (0.3, 0.0)
    out, still = grid.steady(g, flow, frames=4, **KW)
    assert out[2, 3] == g[2, 3] and out[5, 6] == g[5, 6] and grid.steady_count[2, 3] == 1
    assert still.sum() == still.size - 2
    # a moving camera: every mean starts again
    out, still = grid.steady(g, np.full(shape + (2,), 1.0, np.float32), frames=4, **KW)
    assert still is None and np.array_equal(out, g) and (grid.steady_count == 1).all()
    # frames 1: the frame's own grey
    assert grid.steady(g + 0.01, none, frames=1, **KW)[1] is None


def stipple(frames, flow=None, **over):
    """(tone flicker over the input's, as lbganim.bench.tone sums it; lowest id survival;
    each frame's points), with the DIS flow or ``flow``."""
    anim = Animator(StippleParams(size=3.0), DP, AnimateParams(**over), flow or make_flow("dis-fast"))
    return flicker_run(frames, anim)


def test_sensor_noise_on_a_still_floor_wakes_no_dots():
    """A still light floor with sensor noise 0.012: each frame's noise moved a light place's
    darkness by more than the tone wake's 8 % of itself, the dots there were worked on and
    the tone rule split and removed them (0.96x the input's tone flicker, survival 0.997).
    With the running means the floor keeps its dots (0.21x, survival 1.0), and its tone stays
    at least as good as a still's."""
    from helpers import rho_of

    frames = noisy_floor_clip(30)
    flicker, survival, pts = stipple(frames)
    assert flicker <= 0.5, flicker
    assert survival >= 0.999, survival
    sp = StippleParams(size=3.0)
    r, _ = ratio_to_still(_result(pts[-1]), rho_of(frames[-1]), sp)
    assert r <= 1.0, r


def _result(p):
    from lbganim.stipple import Result

    n = len(p["id"])
    return Result.from_points(dict(p, next_id=int(p["id"].max()) + 1, mass_ratio=np.ones(n)),
                              p["width"], p["height"])


def inside_shift(a, b, box):
    """Mean (dx, dy) of the dots of ``a`` inside ``box`` (x0, x1, y0, y1) that live on in ``b``."""
    x0, x1, y0, y1 = box
    ia = np.flatnonzero((a["xy"][:, 0] > x0) & (a["xy"][:, 0] < x1) & (a["xy"][:, 1] > y0) & (a["xy"][:, 1] < y1))
    order = np.argsort(b["id"])
    pos = np.searchsorted(b["id"][order], a["id"][ia])
    pos = np.minimum(pos, len(order) - 1)
    alive = b["id"][order][pos] == a["id"][ia]
    d = b["xy"][order][pos[alive]] - a["xy"][ia[alive]]
    return d.mean(axis=0), int(alive.sum())


@pytest.mark.parametrize("still_frames", [8, 1])
def test_an_object_that_starts_moving_is_followed_at_once(still_frames):
    """A dark patch lies still on the noisy floor for 12 frames (the means of its cells are
    full), then moves right by 2 px a frame, with its exact flow: from the first moving
    frame its dots move with it, as they do without the means (still_frames 1)."""
    speed, start, n, w, h = 2.0, 12, 17, 160, 120
    frames = noisy_floor_clip(n, w=w, h=h, patch=lambda t: speed * max(0, t - start))
    flows = []
    for t in range(n - 1):  # frame t to t + 1
        f = np.zeros((h, w, 2), np.float32)
        if t >= start:
            x0 = int(round(40 + speed * (t - start)))
            f[45:75, x0:x0 + 40, 0] = speed
        flows.append(f)
    _, _, pts = stipple(frames, flow=ExactFlow(flows), still_frames=still_frames)
    for t in range(start + 1, n):
        x0 = 40 + speed * (t - 1 - start)
        (dx, dy), k = inside_shift(pts[t - 1], pts[t], (x0 + 6, x0 + 34, 45 + 6, 45 + 24))
        assert k >= 20, (t, k)
        # (the iterations move the dots at its edges a little: 1.9-2.0 both ways)
        assert abs(dx - speed) < 0.15 and abs(dy) < 0.1, (t, dx, dy)
    # and before it moved, its dots kept still
    (dx, dy), _ = inside_shift(pts[start - 1], pts[start], (46, 74, 51, 69))
    assert abs(dx) < 0.05 and abs(dy) < 0.05


def test_resume_keeps_the_running_means():
    """A points file's state continues a static noisy clip exactly (the running means and
    their counts are in it)."""
    frames = noisy_floor_clip(12, w=96, h=72)
    ap = AnimateParams()
    sp = StippleParams(size=3.0)
    a = Animator(sp, DP, ap, make_flow("dis-fast"))
    whole = [a.frame(t, f).result for t, f in enumerate(frames)]
    b = Animator(sp, DP, ap, make_flow("dis-fast"))
    for t in range(8):
        b.frame(t, frames[t])
    state = dict(points(b.prev), **b.state())
    assert "steady_grey" in state and state["steady_count"].max() > 1
    c = Animator(sp, DP, ap, make_flow("dis-fast"))
    c.restore(state, frames[7], 96, 72)
    for t in range(8, len(frames)):
        r = c.frame(t, frames[t]).result
        assert np.array_equal(r.xy, whole[t].xy) and np.array_equal(r.id, whole[t].id), t


def test_tone_repair_wakes_where_the_neighbourhood_is_off(rng):
    """_tone_off: the dots whose neighbourhood's mass/ink is off by more than tone_repair."""
    from lbganim.stipple import Result
    from lbganim.video.animate import _tone_off

    gy, gx = np.mgrid[0:30, 0:40]
    xy = np.stack([gx.ravel() * 4.0 + 2.0, gy.ravel() * 4.0 + 2.0], axis=1)
    ratio = np.ones(len(xy))
    ratio[xy[:, 0] > 120] = 1.3  # the right quarter has too little ink for its mass
    res = Result(xy=xy, diameter=np.full(len(xy), 3.0), id=np.arange(len(xy)), width=160, height=120,
                 history=None, mass_ratio=ratio, next_id=len(xy))
    off = _tone_off(res, AnimateParams(tone_repair=0.08))
    assert len(off) and off[:, 0].min() > 100  # the off quarter (and its rim), nothing else
    assert (off[:, 0] > 130).sum() == (xy[:, 0] > 130).sum()
    assert not len(_tone_off(res, AnimateParams(tone_repair=0.4)))
