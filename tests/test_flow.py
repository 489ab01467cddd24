"""Known-answer tests for lbganim.flow: conventions, advection, OpenCV providers."""
import numpy as np
import pytest

from naive import bilinear_sample
from lbganim.errors import LbganimError
from lbganim.flow import FLOW_METHODS, FlowProvider, advect, field_on_frames, inside, make_flow, sample_flow
from lbganim.flow.analytic import AnalyticFlow, TranslateFlow, ZoomFlow
from lbganim.flow.opencv import DISFlow, upsample_flow

W, H = 256, 192
MARGIN = 24  # interior: away from borders, where content enters/leaves the frame


# --------------------------------------------------------------------------
# synthetic frames: a continuous texture sampled at pixel centres, so a known
# motion is applied exactly in our coordinate convention (no resampling).
# --------------------------------------------------------------------------

def _texture_fn(seed=1, k=48):
    rng = np.random.default_rng(seed)
    lam = rng.uniform(5.0, 40.0, k)  # wavelengths in px: fine enough to track, coarse enough not to alias
    th = rng.uniform(0.0, 2 * np.pi, k)
    ph = rng.uniform(0.0, 2 * np.pi, k)
    amp = rng.uniform(0.5, 1.0, k)
    kx = 2 * np.pi / lam * np.cos(th)
    ky = 2 * np.pi / lam * np.sin(th)

    def tex(x, y):
        v = np.zeros_like(x)
        for i in range(k):
            v += amp[i] * np.sin(kx[i] * x + ky[i] * y + ph[i])
        return v

    return tex, 110.0 / amp.sum() * 4.0  # gain: keeps almost all values inside [0, 255]


def _frame(inverse_map, w=W, h=H, seed=1):
    """Frame whose pixel (r, c) shows the texture at inverse_map(c + 0.5, r + 0.5)."""
    tex, gain = _texture_fn(seed)
    gx, gy = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    x, y = inverse_map(gx, gy)
    return np.clip(128.0 + gain * tex(x, y), 0, 255).round().astype(np.uint8)


SHIFT = (2.3, -1.7)
ZOOM_S = 1.05
ZOOM_C = np.array([W / 2, H / 2])


@pytest.fixture(scope="module")
def shifted():
    """(frame t, frame t+1) where content moves by SHIFT: next(p) = prev(p - d)."""
    f0 = _frame(lambda x, y: (x, y))
    f1 = _frame(lambda x, y: (x - SHIFT[0], y - SHIFT[1]))
    return f0, f1


@pytest.fixture(scope="module")
def zoomed():
    """(frame t, frame t+1) zoomed in by ZOOM_S about ZOOM_C: next(c + s(p - c)) = prev(p)."""
    c, s = ZOOM_C, ZOOM_S
    f0 = _frame(lambda x, y: (x, y))
    f1 = _frame(lambda x, y: (c[0] + (x - c[0]) / s, c[1] + (y - c[1]) / s))
    return f0, f1


def _interior_epe(flow, d, margin=MARGIN):
    e = np.hypot(flow[..., 0] - d[0], flow[..., 1] - d[1])
    return e[margin:-margin, margin:-margin].mean()


def _interior_points(n, seed=3, margin=MARGIN):
    rng = np.random.default_rng(seed)
    return np.stack([rng.uniform(margin, W - margin, n), rng.uniform(margin, H - margin, n)], axis=1)


# --------------------------------------------------------------------------
# advect / sample_flow
# --------------------------------------------------------------------------


def test_constant_flow_translates_exactly():
    flow = np.empty((H, W, 2), np.float32)
    flow[...] = SHIFT
    rng = np.random.default_rng(0)
    # include points outside the image: edge replication still gives the constant
    xy = np.stack([rng.uniform(-5, W + 5, 500), rng.uniform(-5, H + 5, 500)], axis=1)
    out = advect(xy, flow)
    assert out.dtype == np.float64 and out.shape == xy.shape
    np.testing.assert_allclose(out - xy, np.broadcast_to(np.float32(SHIFT), xy.shape), atol=1e-9)


def test_affine_flow_is_sampled_exactly_between_pixel_centres():
    # A flow linear in position, stored on the pixel-centre grid, must be
    # reproduced exactly by bilinear sampling anywhere between the outer
    # centres. A half-pixel convention error shifts the sample by 0.5 px and
    # gives an error of |A| * 0.5 ~ 0.1 px here; an x/y mix-up is worse.
    a = np.array([[0.21, -0.07], [0.11, -0.16]])
    b = np.array([-3.0, 4.0])
    xs, ys = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    grid = np.stack([xs, ys], axis=-1)
    flow = (grid @ a.T + b).astype(np.float32)
    rng = np.random.default_rng(1)
    xy = np.stack([rng.uniform(0.5, W - 0.5, 5000), rng.uniform(0.5, H - 0.5, 5000)], axis=1)
    got = sample_flow(xy, flow)
    np.testing.assert_allclose(got, xy @ a.T + b, atol=2e-4)
    np.testing.assert_allclose(advect(xy, flow), xy + xy @ a.T + b, atol=2e-4)


def test_zoom_dense_field_sampled_matches_exact_zoom():
    z = ZoomFlow((101.3, 77.9), 1.5, W, H)
    dense = z.dense(W, H)
    assert dense.dtype == np.float32 and dense.shape == (H, W, 2)
    rng = np.random.default_rng(2)
    xy = np.stack([rng.uniform(0.5, W - 0.5, 3000), rng.uniform(0.5, H - 0.5, 3000)], axis=1)
    np.testing.assert_allclose(advect(xy, dense), z.move(xy), atol=2e-4)


def test_kernel_matches_reference_including_borders():
    rng = np.random.default_rng(4)
    flow = rng.normal(0, 3, (37, 53, 2)).astype(np.float32)
    h, w = flow.shape[:2]
    n = 3000
    xy = np.stack([rng.uniform(-3, w + 3, n), rng.uniform(-3, h + 3, n)], axis=1)
    # plus points exactly on centres, corners and the outer half-pixel ring
    edge = np.array([[0.0, 0.0], [0.5, 0.5], [w, h], [w - 0.5, h - 0.5], [w - 1e-9, 0.25],
                     [0.49, h - 0.01], [w / 2, 0.0], [w / 2, h], [13.5, 7.5], [1e6, -1e6]])
    xy = np.concatenate([xy, edge])
    np.testing.assert_allclose(sample_flow(xy, flow), bilinear_sample(xy, flow), rtol=0, atol=1e-5)


@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (6, 1), (2, 2)])
def test_kernel_degenerate_grids(shape):
    rng = np.random.default_rng(5)
    flow = rng.normal(0, 1, shape + (2,)).astype(np.float32)
    xy = np.stack([rng.uniform(-2, shape[1] + 2, 200), rng.uniform(-2, shape[0] + 2, 200)], axis=1)
    np.testing.assert_allclose(sample_flow(xy, flow), bilinear_sample(xy, flow), atol=1e-5)


def test_advect_empty_and_validation():
    flow = np.zeros((8, 8, 2), np.float32)
    assert advect(np.zeros((0, 2)), flow).shape == (0, 2)
    with pytest.raises(LbganimError):
        advect(np.zeros((3, 3)), flow)
    with pytest.raises(LbganimError):
        advect([[np.nan, 1.0]], flow)
    with pytest.raises(LbganimError):
        advect([[1.0, 1.0]], np.zeros((8, 8), np.float32))
    with pytest.raises(LbganimError):
        advect([[1.0, 1.0]], np.zeros((8, 8, 2), np.int32))
    bad = flow.copy()
    bad[3, 3, 0] = np.inf
    with pytest.raises(LbganimError):
        advect([[1.0, 1.0]], bad)


def test_sampling_a_trusted_flow_checks_the_vectors_it_reads():
    rng = np.random.default_rng(6)
    flow = rng.normal(0, 2, (20, 30, 2)).astype(np.float32)
    xy = np.array([[3.2, 4.7], [25.0, 15.5]])
    assert np.array_equal(sample_flow(xy, flow, check_flow=False), sample_flow(xy, flow))
    far = flow.copy()
    far[18, 2, 1] = np.nan  # no point reads it
    assert np.array_equal(sample_flow(xy, far, check_flow=False), sample_flow(xy, flow))
    with pytest.raises(LbganimError, match="NaN"):
        sample_flow(xy, far)  # the whole field is checked by default
    near = flow.copy()
    near[4, 3, 0] = np.inf  # a corner of the first point
    with pytest.raises(LbganimError, match="NaN or infinite"):
        sample_flow(xy, near, check_flow=False)
    with pytest.raises(LbganimError, match="shape"):
        sample_flow(xy, flow[..., 0], check_flow=False)


def test_inside_half_open():
    xy = np.array([[0.0, 0.0], [9.999, 4.999], [10.0, 1.0], [1.0, 5.0], [-1e-12, 2.0], [np.nan, 1.0]])
    assert inside(xy, 10, 5).tolist() == [True, True, False, False, False, False]


# --------------------------------------------------------------------------
# analytic providers
# --------------------------------------------------------------------------

def test_zoom_flow_formula_and_interface():
    c = (30.0, 20.0)
    z = ZoomFlow(c, 1.25, 64, 48)
    assert isinstance(z, FlowProvider) and isinstance(z, AnalyticFlow) and not z.needs_frames
    p = np.array([[30.0, 20.0], [40.0, 20.0], [30.0, 0.0], [0.0, 0.0]])
    # F(p) = (s - 1)(p - c); content moves away from c when zooming in
    np.testing.assert_allclose(z.flow_at(p), [[0, 0], [2.5, 0], [0, -5], [-7.5, -5]])
    np.testing.assert_allclose(z.move(p), p + z.flow_at(p))
    d = z(None, None)
    assert d.shape == (48, 64, 2) and d.dtype == np.float32
    # dense lives on pixel centres: d[r, c] = F(c + 0.5, r + 0.5)
    np.testing.assert_allclose(d[3, 5], [0.25 * (5.5 - 30), 0.25 * (3.5 - 20)], rtol=1e-6)
    with pytest.raises(LbganimError):
        z(np.zeros((10, 10), np.uint8), None)  # wrong grid for this flow
    with pytest.raises(LbganimError):
        ZoomFlow(c, 0.0, 64, 48)


def test_translate_flow():
    t = TranslateFlow(1.5, -2.0)
    xy = np.array([[3.0, 4.0], [0.0, 0.0]])
    np.testing.assert_allclose(t.move(xy), xy + [1.5, -2.0])
    d = t(np.zeros((5, 7), np.uint8), None)
    assert d.shape == (5, 7, 2)
    np.testing.assert_array_equal(d[..., 0], 1.5)
    with pytest.raises(LbganimError):
        t(None, None)  # no grid known


# --------------------------------------------------------------------------
# OpenCV providers
# --------------------------------------------------------------------------

@pytest.mark.parametrize("method,tol", [
    ("dis-ultrafast", 0.5), ("dis-fast", 0.5), ("dis-medium", 0.3), ("farneback", 0.5), ("tvl1", 0.5),
])
def test_provider_recovers_subpixel_translation(shifted, method, tol):
    f0, f1 = shifted
    p = make_flow(method)
    assert p.name == method and p.needs_frames
    flow = p(f0, f1)
    assert flow.dtype == np.float32 and flow.shape == (H, W, 2) and flow.flags.c_contiguous
    # forward flow: +SHIFT (a backward flow would be -SHIFT, error ~5.7 px)
    assert _interior_epe(flow, SHIFT) < tol
    still = p(f0, f0)
    assert np.abs(still).mean() < 0.02


@pytest.mark.parametrize("method,tol", [("dis-fast", 0.5), ("dis-medium", 0.25), ("farneback", 0.25)])
def test_flow_scale_half_recovers_translation(shifted, method, tol):
    f0, f1 = shifted
    flow = make_flow(method, scale=0.5)(f0, f1)
    assert flow.shape == (H, W, 2)
    assert _interior_epe(flow, SHIFT) < tol


def test_upsample_flow_keeps_pixel_centre_convention():
    # An affine full-resolution field F(p) = A p + b, stored on the small grid
    # (positions and vectors both scaled), must come back exactly at
    # full-resolution centres whose sample position lies between small centres.
    a = np.array([[0.5, 0.1], [-0.2, 0.3]])
    b = np.array([1.0, -2.0])
    for (w, h), (sw, sh) in [((256, 192), (64, 48)), ((250, 190), (125, 95)), ((101, 77), (51, 39))]:
        fx, fy = sw / w, sh / h
        qx, qy = np.meshgrid(np.arange(sw) + 0.5, np.arange(sh) + 0.5)
        p = np.stack([qx / fx, qy / fy], axis=-1)
        small = ((p @ a.T + b) * [fx, fy]).astype(np.float32)
        up = upsample_flow(small, w, h)
        assert up.shape == (h, w, 2) and up.dtype == np.float32
        gx, gy = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
        want = np.stack([gx, gy], axis=-1) @ a.T + b
        ok = ((gx * fx >= 0.5) & (gx * fx <= sw - 0.5) & (gy * fy >= 0.5) & (gy * fy <= sh - 0.5))
        np.testing.assert_allclose(up[ok], want[ok], atol=2e-3)


def test_zoom_dis_matches_analytic_and_sign(zoomed):
    f0, f1 = zoomed
    z = ZoomFlow(ZOOM_C, ZOOM_S, W, H)
    pts = _interior_points(2000)
    truth = z.move(pts)

    def err(q):
        return np.hypot(*(q - truth).T).mean()

    fast = make_flow("dis-fast")
    fw = fast(f0, f1)
    assert np.hypot(*(sample_flow(pts, fw) - z.flow_at(pts)).T).mean() < 0.5
    e_fw = err(advect(pts, fw))
    assert e_fw < 0.5
    # negated forward flow, or the backward flow (t+1 -> t) used as if forward:
    # both move points the wrong way (~6.8 px mean here)
    bw = fast(f1, f0)
    assert err(advect(pts, -fw)) > 10 * e_fw
    assert err(advect(pts, bw)) > 10 * e_fw

    # The subtle mistake: p - B(p) with the backward flow sampled at p, not at
    # p'. It is off by the flow's gradient: |(s - 1)^2 / s| |p - c| ~ 0.15 px
    # here. Measured with the accurate preset so estimation noise is smaller.
    med = make_flow("dis-medium")
    e_med = err(advect(pts, med(f0, f1)))
    e_bw_minus = err(advect(pts, -med(f1, f0)))
    assert e_med < 0.1
    assert e_bw_minus > 2 * e_med


def test_backward_flow_minus_is_wrong_analytically():
    # Exact version of the subtle sign/placement test, free of estimation noise.
    z = ZoomFlow(ZOOM_C, ZOOM_S, W, H)
    back = ZoomFlow(ZOOM_C, 1.0 / ZOOM_S, W, H)  # flow from t+1 to t on t+1's grid
    pts = _interior_points(2000)
    truth = z.move(pts)
    assert np.abs(advect(pts, z.dense(W, H)) - truth).max() < 1e-4
    wrong = advect(pts, -back.dense(W, H))
    expected = (ZOOM_S - 1) ** 2 / ZOOM_S * np.hypot(*(pts - ZOOM_C).T)
    np.testing.assert_allclose(np.hypot(*(wrong - truth).T), expected, atol=1e-4)


def test_move_uses_flow(shifted):
    f0, f1 = shifted
    p = make_flow("dis-medium")
    pts = _interior_points(500)
    np.testing.assert_allclose(p.move(pts, f0, f1), advect(pts, p(f0, f1)))
    assert np.hypot(*(p.move(pts, f0, f1) - pts - SHIFT).T).mean() < 0.3


def test_dis_small_and_wide_frames_do_not_crash(shifted):
    # OpenCV 5.1 DIS reads out of bounds on small, wide frames unless its
    # finest level is lowered; the provider must also recover its preset after.
    f0, f1 = shifted
    p = make_flow("dis-fast")
    tiny = _frame(lambda x, y: (x, y), w=300, h=12)
    assert p(tiny, np.roll(tiny, 1, axis=1)).shape == (12, 300, 2)
    np.testing.assert_array_equal(p(f0, f1), make_flow("dis-fast")(f0, f1))
    with pytest.raises(LbganimError, match="at least 12"):
        p(f0[:11, :40].copy(), f0[:11, :40].copy())
    with pytest.raises(LbganimError, match="after flow_scale"):
        make_flow("dis-fast", scale=0.05)(f0, f1)


# --------------------------------------------------------------------------
# misuse
# --------------------------------------------------------------------------

def test_make_flow_unknown_method_names_it_and_lists_valid():
    with pytest.raises(LbganimError) as exc:
        make_flow("lucas-kanade")
    msg = str(exc.value)
    assert "lucas-kanade" in msg and all(m in msg for m in FLOW_METHODS) and "\n" not in msg
    assert isinstance(make_flow("dis-ultrafast"), DISFlow)


@pytest.mark.parametrize("scale", [-0.5, 1.5, float("nan"), True, "0.5"])
def test_bad_flow_scale(scale):
    with pytest.raises(LbganimError):
        make_flow("dis-fast", scale=scale)


def test_automatic_flow_scale_keeps_the_flow_at_least_320_px_wide(shifted):
    from lbganim.flow import auto_flow_scale

    auto = make_flow("dis-fast", scale=0.0)
    assert auto.check_size(600, 400) == (600, 400)  # narrower than 640: full resolution
    assert auto.check_size(768, 576) == (384, 288)
    assert auto.check_size(1280, 720) == (320, 180)
    assert auto.check_size(1920, 1080) == (320, 180)
    assert auto.check_size(2000, 1000) == (333, 167)  # whole factors only: 1/6
    assert [auto_flow_scale(w) for w in (319, 639, 640, 959, 960, 1280)] == [1.0, 1.0, 0.5, 0.5, 1 / 3, 0.25]
    # a wide strip keeps the height DIS needs (12 px): 1280x40 at 1/3, not 1/4 (320x10)
    assert auto.check_size(1280, 40) == (427, 13) and auto.check_size(1280, 20) == (1280, 20)
    # the automatic scale is the explicit one it picks, on frames it halves
    f0, f1 = (np.ascontiguousarray(np.tile(f, (1, 5))[:, :640]) for f in shifted)
    assert f0.shape[1] == 640
    np.testing.assert_array_equal(auto(f0, f1), make_flow("dis-fast", scale=0.5)(f0, f1))
    assert not np.array_equal(auto(f0, f1), make_flow("dis-fast", scale=1.0)(f0, f1))
    # the parameter's default is the automatic one
    from lbganim.params import AnimateParams

    assert AnimateParams().flow_scale == 0.0


def test_frame_validation(shifted):
    f0, f1 = shifted
    p = make_flow("dis-fast")
    with pytest.raises(LbganimError, match="shapes differ"):
        p(f0, f1[:-1])
    with pytest.raises(LbganimError):
        p(f0.astype(np.float32), f1.astype(np.float32))
    with pytest.raises(LbganimError):
        p(np.dstack([f0] * 3), np.dstack([f1] * 3))
    with pytest.raises(LbganimError):
        p(f0.tolist(), f1)
    # non-contiguous views are fine
    assert p(f0[:, ::2], f1[:, ::2]).shape == (H, W // 2, 2)




def test_a_field_on_a_coarser_grid_samples_as_the_flow_resized_to_the_frames():
    rng = np.random.default_rng(8)
    a = (rng.random((72, 128)) * 255).astype(np.uint8)
    b = np.roll(a, 2, axis=1)
    dis = make_flow("dis-fast", scale=0.5)
    full, field = dis(a, b), dis.field(a, b)
    assert field.shape == (36, 64, 2) and full.shape == (72, 128, 2)
    assert np.allclose(field_on_frames(field, 128, 72), full, atol=1e-4)  # vectors in frame pixels
    xy = np.stack([rng.uniform(0, 128, 500), rng.uniform(0, 72, 500)], axis=1)
    # sampled on its own grid at the points' places: bilinear of the coarse grid, close to
    # the bilinear sample of its bilinear upsampling (equal at the coarse pixel centres)
    coarse = sample_flow(xy, field, size=(128, 72))
    assert np.abs(coarse - sample_flow(xy, full)).max() < 0.05 * np.abs(full).max()
    centres = np.array([[(c + 0.5) * 2.0, (r + 0.5) * 2.0] for r, c in [(3, 5), (20, 40), (35, 63)]])
    assert np.allclose(sample_flow(centres, field, size=(128, 72)),
                       [field[3, 5], field[20, 40], field[35, 63]], atol=1e-6)
    same = make_flow("dis-fast", scale=1.0)
    assert np.array_equal(same.field(a, b), same(a, b))  # computed on the frames: the same flow
