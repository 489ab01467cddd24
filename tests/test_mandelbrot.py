"""Mandelbrot density source: kernel values, zoom coherence, guards, determinism."""
import math

import cv2
import numba
import numpy as np
import pytest

from naive import smooth_count
from lbganim import mandelbrot as M
from lbganim.errors import LbganimError
from lbganim.kernels import mandelbrot as K

BAILOUT2 = M.ESCAPE_RADIUS ** 2


def point_view(c, size=1):
    """A size x size view whose central pixel centre is exactly c (size odd)."""
    return M.MandelbrotView(c.real, c.imag, 1e-3 * size, size, size)


@pytest.mark.parametrize("c, kind", [
    (-0.2 + 0.1j, "inside"),          # main cardioid (closed-form test)
    (-1.0 + 0.1j, "inside"),          # period-2 bulb (closed-form test)
    (-0.122 + 0.745j, "inside"),      # period-3 bulb: runs the whole budget
    (-0.75 + 0.02j, "near"),          # seahorse valley neck, ~150 iterations
    (0.2502 + 0.0j, "near"),          # just outside the cusp, slow escape (~220)
    (-0.745 + 0.113j, "near"),
    (-0.7756837 + 0.1364674j, "near"),  # 1e-7 from the default zoom target (~300)
    (-2.1 + 0.0j, "outside"),
    (1.5 + 1.5j, "outside"),
    (0.3 - 0.6j, "outside"),
])
def test_smooth_count_matches_python_reference(c, kind):
    max_iter = 2000
    mu, grad = M.smooth_counts(point_view(c), max_iter=max_iter)
    ref_mu, ref_grad = smooth_count(c, max_iter)
    if kind == "inside":
        assert mu[0, 0] == -1.0 and ref_mu == -1.0
        return
    assert ref_mu > 0
    if kind == "near":
        assert ref_mu > 40
    assert mu[0, 0] == pytest.approx(ref_mu, abs=1e-6)
    assert grad[0, 0] == pytest.approx(ref_grad, rel=1e-6)
    # the scalar kernel and the four-lane kernel agree bit for bit
    assert K.smooth_count(c.real, c.imag, max_iter, BAILOUT2) == (mu[0, 0], grad[0, 0])
    lanes = K.smooth_count4(c.real, c.imag, 0.0, 0.0, -2.1, 0.3, c.real, c.imag,
                            max_iter, BAILOUT2)
    assert (lanes[0], lanes[4]) == (mu[0, 0], grad[0, 0])
    assert (lanes[3], lanes[7]) == (mu[0, 0], grad[0, 0])
    assert lanes[1] == -1.0


def test_smooth_count_is_continuous_across_iteration_jumps():
    # along the real axis from 0.35 to 2 the integer count falls from 14 to 2; the smooth
    # count must change only as its gradient says, with no steps at the integer jumps
    v = M.MandelbrotView(1.175, 0.0, 1.65, 1650, 1)
    mu, grad = M.smooth_counts(v, max_iter=500)
    mu, grad = mu[0], grad[0]
    assert (mu > 0).all()
    assert len(np.unique(np.floor(mu))) >= 8
    step_change = np.abs(np.diff(mu))
    predicted = 0.5 * (grad[1:] + grad[:-1]) * v.step
    assert np.all(step_change <= 1.1 * predicted + 1e-5)
    assert np.all(step_change >= 0.9 * predicted - 1e-5)


def test_density_is_mean_of_mapped_samples():
    """Supersampling maps every sample first, then averages the ss x ss samples."""
    ss, w, h = 2, 12, 8
    view = M.MandelbrotView(-0.7435, 0.1314, 0.02, w, h)
    kw = dict(period=0.2, gamma=4.0, paper=0.02, ink=0.6, inside=1.0, line_px=1.5,
              line_ink=0.9, fade=True)
    dens = M.render_density(view, supersample=ss, max_iter=800, **kw)
    # the samples of the ss-supersampled view are the pixel centres of the view with
    # ss times as many pixels
    mu, grad = M.smooth_counts(M.MandelbrotView(view.center_re, view.center_im, view.width,
                                                w * ss, h * ss), max_iter=800)
    assert (mu < 0).any() and (mu > 0).any()
    mean_w = K.stripe_mean(kw["gamma"])
    samples = np.array([[K.sample_darkness(mu[i, j], grad[i, j], view.step, kw["period"],
                                           kw["gamma"], kw["paper"], kw["ink"], kw["inside"],
                                           kw["line_px"], kw["line_ink"], True, mean_w)
                         for j in range(w * ss)] for i in range(h * ss)])
    expect = samples.reshape(h, ss, w, ss).mean(axis=(1, 3))
    np.testing.assert_allclose(dens, expect, atol=1e-6)
    # mapping the mean count instead would give something else near the boundary
    mu_mean = mu.reshape(h, ss, w, ss).mean(axis=(1, 3))
    assert not np.allclose(dens[mu_mean > 0], [
        K.sample_darkness(m, 0.0, view.step, kw["period"], kw["gamma"], kw["paper"], kw["ink"],
                          kw["inside"], 0.0, kw["line_ink"], False, mean_w)
        for m in mu_mean[mu_mean > 0]], atol=0.05)


def test_stripe_mean_closed_form():
    phase = (np.arange(4096) + 0.5) / 4096
    for g in (1.0, 2.5, 4.0):
        mean = np.mean((0.5 + 0.5 * np.cos(2 * np.pi * phase)) ** g)
        assert K.stripe_mean(g) == pytest.approx(mean, rel=1e-9)


def test_output_contract_and_look():
    view = M.MandelbrotView(*M.DEFAULT_CENTER, M.DEFAULT_START_WIDTH, 64, 36)
    d = M.render_density(view)
    assert d.dtype == np.float32 and d.shape == (36, 64) and d.flags.c_contiguous
    assert d.min() >= 0.0 and d.max() <= 1.0
    # mostly light paper with a dark set: the median pixel is light, some are inside
    assert np.median(d) < 0.25
    assert (d == 1.0).sum() > 50
    # every pixel of a view deep in the cardioid is the interior darkness
    inner = M.render_density(M.MandelbrotView(-0.1, 0.05, 0.01, 8, 6), inside=0.8)
    assert np.all(inner == np.float32(0.8))


def test_orientation_x_real_y_down_imaginary_decreasing():
    v = M.MandelbrotView(0.0, 0.0, 1.2, 33, 33)
    re, im = v.to_complex([0.5, 32.5, 16.5], [16.5, 16.5, 0.5])
    assert re[0] < 0 < re[1] and im[2] > 0
    x, y = v.to_pixel(re, im)
    np.testing.assert_allclose(x, [0.5, 32.5, 16.5])
    np.testing.assert_allclose(y, [16.5, 16.5, 0.5])
    d = M.render_density(v)
    # middle row: the left end (-0.58) is in the cardioid, the right end (+0.58) is not
    assert d[16, 0] == 1.0 and d[16, -1] < 0.5
    # a view above the cardioid: inside at the bottom rows only
    up = M.render_density(M.MandelbrotView(-0.1, 0.85, 0.5, 32, 32))
    assert up[-1, 16] == 1.0 and up[0, 16] < 0.5
    # the set is symmetric about the real axis: the mirrored view is the flipped image
    down = M.render_density(M.MandelbrotView(-0.1, -0.85, 0.5, 32, 32))
    np.testing.assert_array_equal(down, up[::-1])


def psnr(a, b):
    return 10.0 * np.log10(1.0 / np.mean((a.astype(np.float64) - b) ** 2))


@pytest.mark.parametrize("width", [M.DEFAULT_START_WIDTH, 1e-3, 1e-9])
def test_zoom_flow_predicts_next_frame(width):
    w, h, s = 80, 60, 1.05
    v0 = M.MandelbrotView(*M.DEFAULT_CENTER, width, w, h)
    v1 = v0.zoomed(s)
    budget = M.escape_budget(v1.width)
    f0 = M.render_density(v0, max_iter=budget)
    f1 = M.render_density(v1, max_iter=budget)
    # frame 1 at p shows what frame 0 showed at c + (p - c) / s (the inverse of
    # p' = p + (s - 1)(p - c)); OpenCV samples with pixel centres at integers
    cx, cy = M.zoom_center_pixel(v0)
    assert (cx, cy) == (w / 2, h / 2)
    xs, ys = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    map_x = (cx + (xs - cx) / s - 0.5).astype(np.float32)
    map_y = (cy + (ys - cy) / s - 0.5).astype(np.float32)
    warped = cv2.remap(f0, map_x, map_y, cv2.INTER_LINEAR)
    core = (slice(8, -8), slice(8, -8))
    p_warp = psnr(warped[core], f1[core])
    p_still = psnr(f0[core], f1[core])
    assert p_warp > 26.0
    assert p_warp > p_still + 8.0


def test_same_point_same_density_in_shifted_views():
    """Same pixel size, centres 7 and 5 pixels apart: the overlap agrees (default mapping)."""
    w, h, dx, dy = 48, 36, 7, 5
    a = M.MandelbrotView(-0.7436, 0.1318, 2e-3, w, h)
    b = M.MandelbrotView(a.center_re + dx * a.step, a.center_im - dy * a.step, a.width, w, h)
    da = M.render_density(a, max_iter=1000)
    db = M.render_density(b, max_iter=1000)
    assert da.std() > 0.1
    np.testing.assert_allclose(db[:h - dy, :w - dx], da[dy:, dx:], atol=1e-5)


def test_same_point_same_density_across_zoom_levels():
    """Pointwise mapping (no pen, no fade): a complex point gets the same darkness
    whatever the view's width. View b is a zoomed by 3 about the same centre, so pixel
    (r, c) of a and pixel (3r + 1 - H, 3c + 1 - W) of b have the same centre."""
    w, h = 48, 36
    a = M.MandelbrotView(-0.7436, 0.1318, 3e-3, w, h)
    b = a.zoomed(3.0)
    kw = dict(supersample=1, max_iter=1000, line_px=0.0, fade=False)
    da = M.render_density(a, **kw)
    db = M.render_density(b, **kw)
    r = np.arange(12, 24)
    c = np.arange(16, 32)
    sub_a = da[np.ix_(r, c)]
    sub_b = db[np.ix_(3 * r + 1 - h, 3 * c + 1 - w)]
    assert sub_a.std() > 0.05
    np.testing.assert_allclose(sub_b, sub_a, atol=1e-5)


def test_precision_guard():
    assert M.PRECISION_LIMIT == 1e-11
    deep = M.MandelbrotView(*M.DEFAULT_CENTER, 5e-12, 16, 9)
    with pytest.raises(LbganimError, match="precision"):
        M.check_view(deep)
    with pytest.raises(LbganimError, match="precision"):
        M.render_density(deep)
    M.check_view(M.MandelbrotView(*M.DEFAULT_CENTER, 1e-11, 16, 9))

    start, zoom = M.DEFAULT_START_WIDTH, 1.02
    n = M.max_frames(start, zoom)
    assert start / zoom ** (n - 1) >= M.PRECISION_LIMIT > start / zoom ** n
    assert 1300 < n < 1400
    M.check_zoom(start, zoom, n)
    with pytest.raises(LbganimError) as err:
        M.check_zoom(start, zoom, n + 1)
    msg = str(err.value)
    assert "\n" not in msg and "precision" in msg and str(n) in msg
    # zooming out (or standing still) never gets deeper than the first frame
    M.check_zoom(start, 0.9, 10_000)
    for s in (1.0, 0.5):
        with pytest.raises(LbganimError):
            M.max_frames(start, s)
    assert M.max_frames(5e-12, 1.1) == 0
    with pytest.raises(LbganimError):  # zoom**k beyond the float range
        M.check_zoom(start, 10.0, 10**6)
    with pytest.raises(LbganimError):  # zooming out past the float range
        M.zoom_view(10**6, zoom=0.1, out_w=8, out_h=8)
    with pytest.raises(LbganimError):
        M.check_zoom(5e-12, 0.9, 1)
    # consistency over awkward cases
    for start, zoom in [(1e-10, 1.5), (3.0, 1.001), (1e-11, 2.0), (2.0, 10.0)]:
        n = M.max_frames(start, zoom)
        M.check_zoom(start, zoom, n)
        with pytest.raises(LbganimError):
            M.check_zoom(start, zoom, n + 1)


def test_escape_budget_grows_with_depth():
    widths = M.DEFAULT_START_WIDTH * np.logspace(0, -11.6, 60)
    budgets = [M.escape_budget(w) for w in widths]
    assert budgets[0] == 256
    assert all(b1 >= b0 for b0, b1 in zip(budgets, budgets[1:]))
    assert 1000 < M.escape_budget(1e-9) < 10_000
    assert M.escape_budget(1e-9) > 3 * M.escape_budget(1e-2) / 2
    assert M.escape_budget(10.0) == 256
    assert abs(M.escape_budget(1e-6, base=512) - 2 * M.escape_budget(1e-6, base=256)) <= 1
    assert M.escape_budget(1e-3, start_width=1e-2) == 512
    # the budget is enough for the default target: nothing escapes just under it
    v = M.MandelbrotView(*M.DEFAULT_CENTER, 1e-9, 32, 18)
    budget = M.escape_budget(v.width)
    mu, _ = M.smooth_counts(v, max_iter=budget)
    assert (mu > 0).all() and mu.max() < budget / 2
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(LbganimError):
            M.escape_budget(bad)
    with pytest.raises(LbganimError):
        M.escape_budget(1e-3, base=0)


def test_deterministic_and_parallel_equals_serial():
    view = M.MandelbrotView(*M.DEFAULT_CENTER, 1e-4, 61, 37)  # odd sizes: padded lanes
    first = M.render_density(view, supersample=3)
    np.testing.assert_array_equal(first, M.render_density(view, supersample=3))
    mu_par, grad_par = M.smooth_counts(view)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        serial = M.render_density(view, supersample=3)
        mu_ser, grad_ser = M.smooth_counts(view)
    finally:
        numba.set_num_threads(threads)
    np.testing.assert_array_equal(first, serial)
    np.testing.assert_array_equal(mu_par, mu_ser)
    np.testing.assert_array_equal(grad_par, grad_ser)


def test_spread_stride_is_a_permutation():
    for h in (1, 2, 3, 36, 48, 720, 1000):
        stride = K.spread_stride(h)
        assert sorted((i * stride) % h for i in range(h)) == list(range(h))


def test_zoom_view_and_zoomed():
    v = M.zoom_view(10, zoom=1.1, out_w=64, out_h=48)
    assert (v.center_re, v.center_im) == M.DEFAULT_CENTER
    assert v.width == pytest.approx(M.DEFAULT_START_WIDTH / 1.1 ** 10)
    assert v.zoomed(2.0).width == v.width / 2
    assert v.height == pytest.approx(v.width * 48 / 64)


@pytest.mark.parametrize("args", [
    (0.0, 0.0, 0.0, 8, 8), (0.0, 0.0, -1.0, 8, 8), (0.0, 0.0, math.nan, 8, 8),
    (0.0, 0.0, math.inf, 8, 8), (math.nan, 0.0, 1.0, 8, 8), (0.0, math.inf, 1.0, 8, 8),
    (0.0, 0.0, 1.0, 0, 8), (0.0, 0.0, 1.0, 8, 0), (0.0, 0.0, 1.0, 8.0, 8),
    (0.0, 0.0, 1.0, True, 8), ("0", 0.0, 1.0, 8, 8),
])
def test_bad_view_raises(args):
    with pytest.raises(LbganimError):
        M.MandelbrotView(*args)


@pytest.mark.parametrize("kw", [
    dict(supersample=0), dict(supersample=5), dict(supersample=2.0), dict(max_iter=0),
    dict(max_iter=2.5), dict(period=0.0), dict(period=math.nan), dict(gamma=0.0),
    dict(gamma=100.0), dict(paper=-0.1), dict(ink=1.5), dict(inside=math.nan),
    dict(line_ink=2.0), dict(line_px=-1.0), dict(line_px=17.0), dict(fade="yes"),
    dict(start_width=0.0),
])
def test_bad_render_parameters_raise(kw):
    view = M.MandelbrotView(0.0, 0.0, 3.0, 8, 8)
    with pytest.raises(LbganimError):
        M.render_density(view, **kw)
