"""The LBG stippler (paper sections 3-4): tone, growth, convergence, size models, ids.

Each test checks a property the algorithm is meant to have, measured on its output;
none compares against numbers recorded from an earlier run.
"""
import math
from pathlib import Path

import numpy as np
import pytest

from lbganim import density as D
from lbganim.errors import LbganimError
from lbganim.kernels import voronoi as V
from lbganim.params import StippleParams
from lbganim.stipple import Stippler, ink
from lbganim.stipple import stipple_image as stipple

from helpers import at_thread_counts, smooth_noise

HOPPER = Path(__file__).resolve().parents[1] / "samples" / "hopper.jpg"


@pytest.fixture(scope="module")
def hopper():
    """samples/hopper.jpg as a darkness map, downscaled to 256 px wide."""
    import cv2

    g = D.to_grey(D.read_image(HOPPER))
    h, w = g.shape
    g = cv2.resize(g, (256, round(256 * h / w)), interpolation=cv2.INTER_AREA)
    return D.darkness(g)


@pytest.fixture(scope="module")
def hopper_small(hopper):
    """A 128 px wide crop-free downscale for the quicker tests."""
    import cv2

    h, w = hopper.shape
    return np.ascontiguousarray(cv2.resize(hopper, (128, round(128 * h / w)), interpolation=cv2.INTER_AREA))


def ramp(w=256, h=64, eps=0.01):
    """The paper's quadratic ramp (Fig. 6): rho(x) = (x / W)^2, floored at eps."""
    x = (np.arange(w) + 0.5) / w
    return np.ascontiguousarray(np.maximum(np.tile(x * x, (h, 1)), eps), dtype=np.float32)


def dot_size_for(rho, n):
    """Constant dot diameter whose ink, n times, equals the total mass."""
    return math.sqrt(4.0 * float(rho.sum(dtype=np.float64)) / (math.pi * n))


def local_darkness(rho, xy):
    h, w = rho.shape
    c = np.clip(xy[:, 0].astype(int), 0, w - 1)
    r = np.clip(xy[:, 1].astype(int), 0, h - 1)
    return rho[r, c]


def nearest_distance(xy):
    """Distance of every point to its nearest other point (brute force)."""
    d2 = ((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1)
    np.fill_diagonal(d2, np.inf)
    return np.sqrt(d2.min(1))


# -- tone ------------------------------------------------------------------------------------
def test_quadratic_ramp_quarters_carry_their_share_of_ink():
    """Paper 3.5 / Fig. 6: each quarter of the ramp gets the ink share of its density."""
    rho = ramp()
    w = rho.shape[1]
    q = 4
    want = np.array([rho[:, k * w // q:(k + 1) * w // q].sum(dtype=np.float64) for k in range(q)])
    want /= want.sum()
    size = dot_size_for(rho, 1000)
    shares, counts = [], []
    for seed in range(5):
        res = stipple(None, density=rho, size=size, seed=seed)
        quarter = np.minimum((res.xy[:, 0] * q // w).astype(int), q - 1)
        s = np.bincount(quarter, weights=ink(res.diameter), minlength=q)
        shares.append(s / s.sum())
        counts.append(len(res))
    got = np.mean(shares, axis=0)
    assert 900 <= np.mean(counts) <= 1100
    assert np.abs(got - want).max() <= 0.01, f"ink share per quarter {got.round(4)}, density {want.round(4)}"


def test_growth_from_one_point_then_convergence(hopper):
    """Section 3.4: points double per early iteration, the set converges, ink matches mass."""
    st = Stippler(hopper, StippleParams(size=3.0))
    st.init_random(1)
    n_lbg = st.iterate()
    h = st.history
    assert h.points[0] == 1
    final = len(st.xy)
    assert final > 4000
    # exponential growth: every cell splits while the cells are still far too big
    early = [k for k in range(len(h)) if h.points[k] * 4 <= final]
    assert len(early) >= 10
    for k in early:
        assert h.splits[k] == h.points[k] and h.removals[k] == 0, f"iteration {k}"
        assert h.points[k + 1] == 2 * h.points[k]
    # converged: stopped before the limit because (almost) nothing split or was removed
    assert n_lbg < st.params.max_iterations
    assert h.splits[-1] + h.removals[-1] <= st.params.tolerance * h.points[-1]
    assert h.splits[-2] + h.removals[-2] > st.params.tolerance * h.points[-2]
    tail = sum(h.splits[-5:]) + sum(h.removals[-5:])
    assert tail <= 0.01 * final
    res = st.run()  # balance + relaxation from the converged set
    assert 0.97 <= float(np.mean(res.mass_ratio)) <= 1.03
    # and every cell is near its dot's ink, not just on average
    assert np.percentile(res.mass_ratio, 5) > 0.4 and np.percentile(res.mass_ratio, 95) < 1.6


def test_total_ink_matches_total_mass(hopper_small):
    res = stipple(None, density=hopper_small, size=3.0)
    total = float(hopper_small.sum(dtype=np.float64))
    assert ink(res.diameter).sum() == pytest.approx(total, rel=0.03)


# -- size models -----------------------------------------------------------------------------
def test_constant_model_gives_equal_sizes(hopper_small):
    res = stipple(None, density=hopper_small, size=3.5)
    assert np.all(res.diameter == 3.5)


def test_size_changes_count_by_inverse_square(hopper_small):
    n2 = len(stipple(None, density=hopper_small, size=2.0))
    n4 = len(stipple(None, density=hopper_small, size=4.0))
    assert 3.6 <= n2 / n4 <= 4.4, (n2, n4)


def test_greyscale_model_larger_dots_in_dark_areas(hopper):
    p = StippleParams(size_model="greyscale", size_min=2.0, size_max=6.0)
    import cv2

    res = stipple(None, p, density=hopper)
    # darkness around each dot, blurred to about a cell's size
    dark = local_darkness(cv2.GaussianBlur(hopper, (0, 0), 2.0), res.xy)
    assert np.corrcoef(dark, res.diameter)[0, 1] > 0.9
    lo, hi = np.percentile(dark, [20, 80])
    assert res.diameter[dark >= hi].mean() > res.diameter[dark <= lo].mean() + 0.8
    assert res.diameter.min() >= 2.0 - 1e-9 and res.diameter.max() <= 6.0 + 1e-9


def edge_image(w=128, h=96, a=0.1, b=0.9):
    """Two flat halves with a sharp vertical step edge at x = w / 2."""
    rho = np.full((h, w), a, np.float32)
    rho[:, w // 2:] = b
    return rho


def test_variance_model_smaller_dots_at_edges():
    """Section 4.2: s = lerp(sqrt(lambda / Var), min, max): high variance, small dots."""
    rho = edge_image()
    p = StippleParams(size_model="variance", size_min=2.0, size_max=5.0, variance_lambda=0.02)
    res = stipple(None, p, density=rho)
    dist = np.abs(res.xy[:, 0] - rho.shape[1] / 2)
    near = res.diameter[dist < 2.5]
    far = res.diameter[dist > 10]
    assert len(near) >= 10 and len(far) >= 10
    assert near.mean() < far.mean() - 1.0
    assert np.allclose(far, 5.0)  # flat: Var = 0, the largest dots


def test_variance_model_default_lambda_varies_sizes_on_a_photograph(hopper_small):
    """With the default lambda the variance model must not collapse to one dot size."""
    p = StippleParams(size_model="variance")
    res = stipple(None, p, density=hopper_small)
    d = res.diameter
    assert np.mean(d < p.size_max - 0.1 * (p.size_max - p.size_min)) > 0.05, (
        f"diameters {np.unique(d.round(3))[:8]}: the default variance_lambda "
        f"{p.variance_lambda} is above any cell's variance of a [0, 1] density")


def test_radial_model_grows_with_distance_from_focus():
    rho = np.full((96, 128), 0.5, np.float32)
    p = StippleParams(size_model="radial", size_min=2.0, size_max=6.0, focus=(20.0, 30.0))
    res = stipple(None, p, density=rho)
    r = np.hypot(res.xy[:, 0] - 20.0, res.xy[:, 1] - 30.0)
    assert np.corrcoef(r, res.diameter)[0, 1] > 0.95
    assert res.diameter[r < 8].mean() < 3.0
    assert res.diameter[r > 100].mean() > 5.0


def test_map_model_follows_the_size_map(tmp_path):
    import imageio.v3 as iio

    h, w = 64, 128
    rho = np.full((h, w), 0.6, np.float32)
    ramp_map = np.tile(np.linspace(0, 255, w), (h, 1)).round().astype(np.uint8)
    path = tmp_path / "sizes.png"
    iio.imwrite(path, ramp_map)
    p = StippleParams(size_model="map", size_min=2.0, size_max=5.0, size_map=str(path))
    res = stipple(None, p, density=rho)
    expected = 2.0 + 3.0 * np.clip(res.xy[:, 0] / w, 0, 1)
    assert np.corrcoef(expected, res.diameter)[0, 1] > 0.97
    assert np.abs(res.diameter - expected).mean() < 0.2
    # the same map through the CLI-style parameter only (stipple() loads the file)
    res2 = stipple(np.full((h, w), 100, np.uint8), p)
    assert np.corrcoef(res2.xy[:, 0], res2.diameter)[0, 1] > 0.95


# -- target count ----------------------------------------------------------------------------
@pytest.mark.parametrize("model", ["constant", "greyscale"])
def test_target_point_count(hopper_small, model):
    target = 1500
    p = StippleParams(points=target, size_model=model, size_min=2.0, size_max=5.0)
    res = stipple(None, p, density=hopper_small)
    assert abs(len(res) - target) <= 0.01 * target
    assert 0.97 <= float(np.mean(res.mass_ratio)) <= 1.03
    if model == "greyscale":
        assert np.ptp(res.diameter) > 0.5  # still adaptive


# -- ids -------------------------------------------------------------------------------------
def expected_decisions(st, lower, upper):
    """The threshold rule of Algorithm 1, written out independently of the kernel."""
    s = st.compute_stats()
    target = ink(st.diameters(s))
    m = s[:, V.MASS]
    remove = (m <= 0) | (s[:, V.AREA] <= 0) | (m < lower * target)
    split = ~remove & (m > upper * target)
    return s.copy(), remove, split


def test_ids_through_steps_from_a_given_point_set(rng, hopper_small):
    h, w = hopper_small.shape
    n = 300
    xy = rng.random((n, 2)) * (w, h)
    ids = rng.choice(10_000, size=n, replace=False).astype(np.int64) + 50
    st = Stippler(hopper_small, StippleParams(size=3.0))
    st.set_points(xy, ids)
    assert st.next_id == ids.max() + 1
    seen = set(ids.tolist())
    removed_ever = set()
    for it in range(12):
        lower, upper = st.params.hysteresis(st.schedule_iteration)
        before_ids = st.ids.copy()
        next_id = st.next_id
        stats, remove, split = expected_decisions(st, lower, upper)
        splits, removals, _ = st.step(lower, upper)
        st.schedule_iteration += 1
        assert (splits, removals) == (int(split.sum()), int(remove.sum()))
        assert (st.history.splits[-1], st.history.removals[-1]) == (splits, removals)
        new_ids = st.ids
        assert len(np.unique(new_ids)) == len(new_ids), "ids must be unique"
        # kept points and first children keep their id; removed ids disappear
        old = set(before_ids.tolist())
        survivors = set(before_ids[~remove].tolist())
        assert set(new_ids.tolist()) & old == survivors
        fresh = np.array(sorted(set(new_ids.tolist()) - old), np.int64)
        assert len(fresh) == splits
        assert np.all(fresh >= next_id) and st.next_id == next_id + splits
        assert not (set(fresh.tolist()) & seen), "an id was reused"
        removed_ever |= set(before_ids[remove].tolist())
        assert not (set(new_ids.tolist()) & removed_ever), "a removed id came back"
        seen |= set(fresh.tolist())
        # where they went: kept -> centroid; split -> two children about the centroid
        pos = {i: p for i, p in zip(new_ids.tolist(), st.xy)}
        keep = ~remove & ~split
        for k in np.flatnonzero(keep)[:50]:
            np.testing.assert_allclose(pos[int(before_ids[k])], stats[k, [V.CX, V.CY]])
        order = np.flatnonzero(split)
        for rank, k in enumerate(order[:50]):
            first = pos[int(before_ids[k])]
            second = pos[int(next_id + rank)]
            mid = 0.5 * (first + second)
            gap = np.hypot(*(first - second))
            assert np.hypot(*(mid - stats[k, [V.CX, V.CY]])) < 1e-3 + 0.01 * gap
            assert 0 < gap <= 2 * math.sqrt(stats[k, V.AREA] / math.pi) + 1e-9
    assert sum(st.history.splits) > 0 and sum(st.history.removals) > 0


def test_ids_unique_and_never_reused_from_random_start(hopper_small):
    st = Stippler(hopper_small, StippleParams(size=3.0))
    st.init_random(400, seed=3)
    assert len(st.xy) == 400 and list(st.ids) == list(range(400))
    alive = [set(st.ids.tolist())]

    def record(s):
        assert len(np.unique(s.ids)) == len(s.ids)
        alive.append(set(s.ids.tolist()))

    res = st.run(callback=record)
    gone = set()
    for a, b in zip(alive, alive[1:]):
        gone |= a - b
        assert not (b & gone), "a removed id returned"
    assert res.next_id == 400 + sum(res.history.splits)
    assert len(np.unique(res.id)) == len(res.id) and res.id.max() < res.next_id


def test_set_points_drops_outside_points_and_keeps_id_floor(hopper_small):
    h, w = hopper_small.shape
    st = Stippler(hopper_small, StippleParams(size=3.0))
    st.set_points([[1.0, 1.0], [w + 5.0, 2.0], [3.0, 4.0]], ids=[7, 99, 3])
    assert list(st.ids) == [7, 3]
    assert st.next_id == 100  # 99 was used, even though its point lay outside
    with pytest.raises(LbganimError):
        st.set_points([[1.0, 1.0], [2.0, 2.0]], ids=[4, 4])


# -- hysteresis schedule ---------------------------------------------------------------------
def test_hysteresis_widens_linearly():
    p = StippleParams(lower=0.7, upper=1.3, lower_end=0.4, upper_end=1.6, ramp_iterations=20)
    assert p.hysteresis(0) == pytest.approx((0.7, 1.3))
    assert p.hysteresis(20) == pytest.approx((0.4, 1.6))
    assert p.hysteresis(500) == pytest.approx((0.4, 1.6))
    width = np.array([np.subtract(*p.hysteresis(i)[::-1]) for i in range(21)])
    assert np.all(np.diff(width) > 0)
    np.testing.assert_allclose(np.diff(width), (1.2 - 0.6) / 20)
    lo10, hi10 = p.hysteresis(10)
    assert lo10 == pytest.approx(0.55) and hi10 == pytest.approx(1.45)


def test_iterate_uses_the_schedule(hopper_small):
    p = StippleParams(size=3.0, ramp_iterations=10)
    st = Stippler(hopper_small, p)
    st.init_random(1)
    n = st.iterate(6)
    assert st.schedule_iteration == n == 6
    for i in range(6):
        assert (st.history.lower[i], st.history.upper[i]) == pytest.approx(p.hysteresis(i))


def test_set_params_resets_the_schedule_only_for_new_sizes(hopper_small):
    st = Stippler(hopper_small, StippleParams(size=3.0))
    st.init_random(1)
    st.iterate(5)
    assert st.schedule_iteration == 5
    st.set_params(st.params.replace(seed=9, relax_iterations=1))
    assert st.schedule_iteration == 5
    st.set_params(st.params.replace(size=4.0))
    assert st.schedule_iteration == 0
    st.iterate(2)
    st.set_params(st.params.replace(size_model="greyscale"))
    assert st.schedule_iteration == 0


# -- determinism -----------------------------------------------------------------------------
def same(a, b):
    return (np.array_equal(a.xy, b.xy) and np.array_equal(a.diameter, b.diameter)
            and np.array_equal(a.id, b.id))


def test_deterministic_for_a_seed(hopper_small):
    a = stipple(None, density=hopper_small, size=3.0, seed=11)
    b = stipple(None, density=hopper_small, size=3.0, seed=11)
    c = stipple(None, density=hopper_small, size=3.0, seed=12)
    assert same(a, b)
    assert not np.array_equal(a.xy[: min(len(a), len(c))], c.xy[: min(len(a), len(c))])


def test_split_jitter_depends_on_seed(hopper_small):
    # the same start, different seeds: only the split jitter differs
    xy = np.array([[40.0, 50.0]])
    a = stipple(None, density=hopper_small, size=3.0, seed=1, points=xy)
    b = stipple(None, density=hopper_small, size=3.0, seed=2, points=xy)
    assert not (len(a) == len(b) and np.array_equal(a.xy, b.xy))


def test_thread_count_does_not_change_the_result(hopper_small):
    out = at_thread_counts(lambda: stipple(None, density=hopper_small, size=2.5,
                                           size_model="greyscale", size_min=2.0, size_max=4.0))
    assert same(*out)


# -- relaxation-only finish ------------------------------------------------------------------
def test_finished_set_is_relaxed(hopper_small):
    st = Stippler(hopper_small, StippleParams(size=3.0))
    st.run()
    stats = st.compute_stats()
    spacing = np.sqrt(stats[:, V.AREA])  # local point spacing
    x0 = st.xy.copy()
    rel_nn = nearest_distance(x0) / spacing
    # a fresh split pair sits about r apart (r: the inscribed radius), about 0.3 spacing
    assert rel_nn.min() > 0.45
    st.relax(1)
    move = np.hypot(*(st.xy - x0).T) / spacing
    assert np.median(move) < 0.03 and move.max() < 0.25
    # the check has teeth: right after a split step it fails
    st.step(0.0, 0.9, remove=False)
    stats = st.compute_stats()
    assert (nearest_distance(st.xy) / np.sqrt(stats[:, V.AREA])).min() < 0.45


@pytest.mark.parametrize("case", ["constant", "greyscale", "zeros"])
def test_run_without_final_cells_gives_the_same_points(hopper_small, case):
    """run(final_cells=False) (the image command's) skips the statistics pass of the final
    points only where it cannot change them: the same points, ids and sizes as run(), one
    pass fewer for constant dots on a positive density, the pass kept otherwise."""
    rho = hopper_small.copy()
    kw = dict(size=3.0)
    if case == "greyscale":
        kw = dict(size_model="greyscale", size_min=2.5, size_max=4.0)
    elif case == "zeros":
        rho[:, :20] = 0.0  # a cell over the blank strip could hold no ink
    p = StippleParams(**kw)
    a, b = Stippler(rho, p), Stippler(rho, p)
    ra, rb = a.run(), b.run(final_cells=False)
    assert same(ra, rb)
    np.testing.assert_array_equal(ra.diameter, rb.diameter)
    assert ra.next_id == rb.next_id and ra.history == rb.history
    skipped = a.cells_computed - b.cells_computed
    assert skipped == (len(ra) if case == "constant" else 0)
    if case == "constant":
        # the cells of the last relaxation, before its move: the same mean (the cells
        # partition the same ink among the same dots), each close to its final cell
        assert float(np.mean(rb.mass_ratio)) == pytest.approx(float(np.mean(ra.mass_ratio)), abs=1e-9)
        diff = np.abs(rb.mass_ratio - ra.mass_ratio)
        assert np.median(diff) < 0.02 and np.percentile(diff, 95) < 0.06
    else:
        np.testing.assert_array_equal(ra.mass_ratio, rb.mass_ratio)


# -- unusual valid input ---------------------------------------------------------------------
def inside(res):
    return (np.all(res.xy >= 0) and np.all(res.xy[:, 0] <= res.width)
            and np.all(res.xy[:, 1] <= res.height))


def test_one_pixel_image():
    res = stipple(np.zeros((1, 1), np.uint8), size=0.5)  # black: mass 1, about 5 dots of ink
    assert 3 <= len(res) <= 8 and inside(res) and (res.width, res.height) == (1, 1)


@pytest.mark.parametrize("shape,size", [((1, 1), 0.5), ((32, 32), 8.0)])
def test_image_with_less_ink_than_one_dot(shape, size):
    """A valid image whose whole mass is below one dot's lower threshold (white, 1x1 or
    big dots) must give a drawing, not 'no points left' (the stippler removes the only
    point in the first iteration and then fails)."""
    res = stipple(np.full(shape, 255, np.uint8), size=size)
    assert (res.width, res.height) == (shape[1], shape[0]) and inside(res)
    assert len(res) <= 1
    assert len(res.xy) == len(res.diameter) == len(res.id) == len(res.mass_ratio)


def test_all_white_and_all_black():
    white = np.full((40, 50), 255, np.uint8)
    black = np.zeros((40, 50), np.uint8)
    rw = stipple(white, size=2.0)
    rb = stipple(black, size=2.0)
    assert inside(rw) and inside(rb)
    # white: only the minimal darkness epsilon, so about eps * area / ink dots
    eps = 0.01
    assert ink(rw.diameter).sum() == pytest.approx(eps * 2000, rel=0.5)
    assert len(rb) == pytest.approx(2000 / ink(2.0), rel=0.05)


def test_sixteen_bit_png_matches_eight_bit(tmp_path):
    import imageio.v3 as iio

    g = (np.linspace(0, 1, 64)[None, :] * np.linspace(0.3, 1, 48)[:, None])
    p16, p8 = tmp_path / "g16.png", tmp_path / "g8.png"
    iio.imwrite(p16, np.round(g * 65535).astype(np.uint16))
    iio.imwrite(p8, np.round(g * 255).astype(np.uint8))
    assert iio.imread(p16).dtype == np.uint16
    np.testing.assert_allclose(D.load_density(p16), D.load_density(p8), atol=1 / 255)
    res = stipple(p16, size=2.0)
    assert len(res) > 50 and inside(res)


def test_float_array_input():
    g = np.tile(np.linspace(0, 1, 64), (48, 1))
    r64 = stipple(g, size=2.0)
    r32 = stipple(g.astype(np.float32), size=2.0)
    assert same(r64, r32)
    ru8 = stipple(np.round(g * 255).astype(np.uint8), size=2.0)
    assert len(ru8) == pytest.approx(len(r64), rel=0.05)


def test_rgba_transparent_is_white():
    rgba = np.zeros((40, 50, 4), np.uint8)  # black, fully transparent
    white = np.full((40, 50), 255, np.uint8)
    assert np.array_equal(D.load_density(rgba), D.load_density(white))
    assert same(stipple(rgba, size=2.0), stipple(white, size=2.0))
    rgba[..., 3] = 255  # opaque black
    assert np.array_equal(D.load_density(rgba), D.load_density(np.zeros((40, 50), np.uint8)))


def test_palette_png(tmp_path):
    from PIL import Image

    rgb = np.zeros((48, 64, 3), np.uint8)
    rgb[..., 0] = np.linspace(0, 255, 64).astype(np.uint8)[None, :]
    rgb[..., 2] = 120
    path = tmp_path / "pal.png"
    Image.fromarray(rgb).convert("P", palette=Image.Palette.ADAPTIVE, colors=16).save(path)
    with Image.open(path) as im:
        assert im.mode == "P"
        quantised = np.asarray(im.convert("RGB"))
    np.testing.assert_allclose(D.load_density(path), D.load_density(quantised), atol=1e-6)
    res = stipple(path, size=2.0)
    assert len(res) > 20 and inside(res)


def test_read_only_input_array(hopper_small):
    a = hopper_small.copy()
    a.flags.writeable = False
    assert same(stipple(None, density=a, size=3.0), stipple(None, density=hopper_small, size=3.0))


# -- bad input -------------------------------------------------------------------------------
@pytest.mark.parametrize("bad", [
    lambda: Stippler(np.array([[0.5, np.nan], [0.2, 0.1]], np.float32)),
    lambda: stipple(None, density=np.array([[0.5, np.inf]])),
    lambda: stipple(np.array([[0.5, np.nan]])),
    lambda: stipple(np.zeros((0, 5), np.uint8)),
    lambda: Stippler(np.zeros((0, 0), np.float32)),
    lambda: Stippler(np.zeros((4, 4), np.float32)),  # no ink anywhere
    lambda: Stippler(-np.ones((4, 4), np.float32)),
    lambda: StippleParams(size=-1.0),
    lambda: StippleParams(size=0.0),
    lambda: StippleParams(size_model="wobbly"),
    lambda: StippleParams(lower=1.2, upper=1.0),
    lambda: StippleParams(lower=1.0, upper=1.0),
    lambda: StippleParams(size_min=5.0, size_max=2.0),
    lambda: StippleParams(size=float("nan")),
    lambda: StippleParams(seed=-1),
    lambda: StippleParams(size_model="map"),  # no map given
    lambda: stipple(None, density=np.ones((4, 4)), size=-2.0),
    lambda: stipple(None),
], ids=["nan-density", "inf-density", "nan-image", "zero-size-image", "zero-size-density",
        "zero-density", "negative-density", "negative-size", "zero-size", "unknown-model",
        "lower-above-upper", "lower-equals-upper", "min-above-max", "nan-size", "negative-seed",
        "map-without-map", "override-negative-size", "no-input"])
def test_bad_input_raises_lbganim_error(bad):
    with pytest.raises(LbganimError):
        bad()


def test_bad_points_raise(hopper_small):
    st = Stippler(hopper_small)
    with pytest.raises(LbganimError):
        st.set_points(np.array([[1.0, np.nan]]))
    with pytest.raises(LbganimError):
        st.set_points(np.zeros((3, 3)))
    with pytest.raises(LbganimError):
        st.set_points(np.zeros((3, 2)) + 1, ids=[1, 2])


def test_error_messages_name_the_problem():
    with pytest.raises(LbganimError, match="size"):
        StippleParams(size=-1.0)
    with pytest.raises(LbganimError, match="size_model"):
        StippleParams(size_model="wobbly")
    with pytest.raises(LbganimError, match="lower"):
        StippleParams(lower=1.5)
    with pytest.raises(LbganimError, match="NaN"):
        Stippler(np.array([[np.nan]]))


def test_smooth_noise_density_runs(rng):
    # a second photograph-like density: the tone per coarse block follows the density
    rho = smooth_noise(rng, 96, 128)
    res = stipple(None, density=rho, size=2.5)
    bx = np.minimum((res.xy[:, 0] // 32).astype(int), 3)
    by = np.minimum((res.xy[:, 1] // 32).astype(int), 2)
    got = np.bincount(by * 4 + bx, weights=ink(res.diameter), minlength=12)
    want = rho.reshape(3, 32, 4, 32).sum(axis=(1, 3)).ravel()
    np.testing.assert_allclose(got / got.sum(), want / want.sum(), atol=0.015)


def test_flat_image_does_not_flip_all_at_once():
    """At the narrow refine band a split's children fall below T_l; on a flat image every
    cell is alike, and without the refine's coin all of them would split and then vanish
    together (a collapse to one point). Dots stay near the count the ink asks for."""
    rho = np.ones((40, 50), np.float32)
    st = Stippler(rho, StippleParams(size=2.0))
    st.run()
    h = st.history
    want = rho.size / ink(2.0)
    refine_start = next(i for i, lo in enumerate(h.lower) if lo == st.params.refine_lower)
    assert min(h.points[refine_start:]) > 0.5 * want
    assert len(st.xy) == round(want)


@pytest.mark.parametrize("largest", [True, False])
def test_extreme_cells_are_the_end_of_a_stable_sort_ties_included(largest):
    from lbganim.stipple.cells import extreme_cells

    rng = np.random.default_rng(11)
    cells = np.sort(rng.choice(5000, 900, replace=False)).astype(np.int64)
    values = rng.integers(0, 40, len(cells)).astype(np.float64)  # many ties at every edge
    order = cells[np.argsort(values, kind="stable")]
    for k in (0, 1, 7, 23, 450, 899, 900, 1200):
        want = order[len(order) - min(k, len(order)):] if largest else order[:min(k, len(order))]
        if k == 0:
            want = order[:0]
        got = extreme_cells(cells, values, k, largest=largest)
        assert len(got) == min(k, len(cells))
        assert np.array_equal(np.sort(got), np.sort(want)), k


def test_a_balance_with_slack_makes_up_only_the_difference_beyond_it():
    """100 kept cells at 0.9 of their ink: the tone's count is 90, so an exact balance
    removes the 10 emptiest; with slack 5 % (4 of the goal's 90) it removes 6, with
    20 % none; the band alone removes nothing."""
    from lbganim.kernels import lbg as KL
    from lbganim.kernels import voronoi as V
    from lbganim.stipple.cells import lbg_update

    n = 100
    target = np.full(n, 4.0)
    stats = np.zeros((n, V.N_STATS))
    stats[:, V.MASS] = 0.9 * target
    stats[:, V.MASS] -= np.linspace(-0.05, 0.05, n)  # the first cells are the fullest
    stats[:, V.CX] = np.arange(n) + 0.5
    stats[:, V.CY] = 0.5
    stats[:, V.AREA] = 1.0
    ids = np.arange(n, dtype=np.int64)
    for slack, removed in ((0.0, 10), (0.05, 6), (0.2, 0)):
        _, out_ids, decision, _ = lbg_update(stats, target, 0.45, 1.55, ids, n, 100.0, 1.0, 0, 0,
                                             balance_to="tone", balance_slack=slack)
        assert int((decision == KL.REMOVE).sum()) == removed, slack
        # the emptiest go: the last cells
        assert np.array_equal(np.flatnonzero(decision == KL.REMOVE), np.arange(n - removed, n)), slack
        assert len(out_ids) == n - removed
    _, _, decision, _ = lbg_update(stats, target, 0.45, 1.55, ids, n, 100.0, 1.0, 0, 0)
    assert np.all(decision == KL.KEEP)
