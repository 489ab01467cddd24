"""The per-site Voronoi cell statistics against brute-force references."""

import numpy as np
import pytest

from lbganim.kernels import voronoi as V
from lbganim.params import StippleParams
from lbganim.stipple import Stippler

from helpers import smooth_noise
from naive import cell_stats_bruteforce, density_moments


def stats_for(rho, xy, ss=2):
    st = Stippler(rho, StippleParams(supersampling=ss))
    st.set_points(xy)
    return st.compute_stats()


@pytest.mark.parametrize("n", [1, 2, 7, 60])
def test_masses_partition_the_density(rng, n):
    rho = smooth_noise(rng, 48, 64)
    xy = rng.random((n, 2)) * (64, 48)
    s = stats_for(rho, xy)
    assert s[:, V.MASS].sum() == pytest.approx(float(rho.sum(dtype=np.float64)), rel=1e-9)
    assert s[:, V.AREA].sum() == pytest.approx(64 * 48, rel=1e-9)


@pytest.mark.parametrize("ss", [1, 2, 3])
def test_single_site_is_the_whole_domain(rng, ss):
    rho = smooth_noise(rng, 30, 50)
    s = stats_for(rho, np.array([[12.3, 20.7]]), ss)
    m, cx, cy = density_moments(rho)
    assert s[0, V.MASS] == pytest.approx(m, rel=1e-9)
    assert s[0, V.CX] == pytest.approx(cx, rel=1e-9)
    assert s[0, V.CY] == pytest.approx(cy, rel=1e-9)
    # the domain rectangle: inscribed estimate is the centroid's distance to its nearest side
    assert s[0, V.RIN] == pytest.approx(min(cx, 50 - cx, cy, 30 - cy), rel=1e-9)


def test_second_moments_of_uniform_rectangle():
    rho = np.ones((40, 60), np.float32)
    s = stats_for(rho, np.array([[30.0, 20.0]]), ss=1)
    assert s[0, V.IXX] == pytest.approx(60 ** 2 / 12, rel=1e-9)  # exact in x
    assert s[0, V.IYY] == pytest.approx((40 ** 2 - 1) / 12, rel=1e-9)  # midpoint rule in y
    assert abs(s[0, V.IXY]) < 1e-9


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_against_bruteforce(seed):
    rng = np.random.default_rng(seed)
    rho = smooth_noise(rng, 40, 56, scale=4)
    xy = rng.random((40, 2)) * (56, 40)
    s = stats_for(rho, xy, ss=2)
    mass, cx, cy, area = cell_stats_bruteforce(xy, rho, ss=2, sub=32)
    # the reference resolves boundaries to 1/32 px; the kernel is exact in x
    np.testing.assert_allclose(s[:, V.MASS], mass, rtol=0.02, atol=0.05)
    np.testing.assert_allclose(s[:, V.AREA], area, rtol=0.02, atol=0.1)
    ok = mass > 1.0
    np.testing.assert_allclose(s[ok, V.CX], cx[ok], atol=0.05)
    np.testing.assert_allclose(s[ok, V.CY], cy[ok], atol=0.05)


def test_dense_clustered_points_against_bruteforce(rng):
    # many sites in one corner, few elsewhere: long ring searches and tiny cells
    rho = smooth_noise(rng, 32, 32)
    xy = np.concatenate([rng.random((80, 2)) * 6 + 1, rng.random((5, 2)) * 32])
    s = stats_for(rho, xy, ss=2)
    mass, cx, cy, area = cell_stats_bruteforce(xy, rho, ss=2, sub=64)
    np.testing.assert_allclose(s[:, V.MASS], mass, rtol=0.03, atol=0.02)
    assert s[:, V.MASS].sum() == pytest.approx(float(rho.sum(dtype=np.float64)), rel=1e-9)


def test_coincident_sites_leave_one_empty_cell():
    rho = np.ones((20, 20), np.float32)
    xy = np.array([[5.0, 5.0], [5.0, 5.0], [15.0, 15.0]])
    s = stats_for(rho, xy)
    assert s[0, V.MASS] > 0 and s[1, V.MASS] == 0 and s[1, V.AREA] == 0
    assert s[:, V.MASS].sum() == pytest.approx(400.0)


def test_inscribed_radius_of_a_square_cell():
    # a 3x3 lattice: the centre cell is the square [10,20]^2 (density uniform)
    rho = np.ones((30, 30), np.float32)
    g = np.array([5.0, 15.0, 25.0])
    xy = np.array([(x, y) for y in g for x in g])
    s = stats_for(rho, xy, ss=2)
    c = 4
    assert s[c, V.AREA] == pytest.approx(100.0)
    assert s[c, V.CX] == pytest.approx(15.0) and s[c, V.CY] == pytest.approx(15.0)
    assert s[c, V.RIN] == pytest.approx(5.0)


def test_thread_count_does_not_change_results(rng):
    import numba

    rho = smooth_noise(rng, 64, 80)
    xy = rng.random((500, 2)) * (80, 64)
    n0 = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        a = stats_for(rho, xy)
    finally:
        numba.set_num_threads(n0)
    b = stats_for(rho, xy)
    assert np.array_equal(a, b)


def test_bucket_grid_of_an_exact_quotient(rng):
    """160 / (160 / 41) is 41 in Python but may round up under fastmath: the kernels take
    the grid size from the caller, so the bucket arrays always match."""
    rho = np.ones((160, 160), np.float32)
    g = (np.arange(41) + 0.5) * 160 / 41
    xy = np.array([(x, y) for y in g for x in g])
    st = Stippler(rho, StippleParams())
    st.set_points(xy + rng.normal(0, 0.01, xy.shape))
    assert 160 / st._buckets()[0] == pytest.approx(41)
    s = st.compute_stats()
    assert s[:, V.MASS].sum() == pytest.approx(160 * 160, rel=1e-9)
    assert np.all(s[:, V.MASS] > 0)
