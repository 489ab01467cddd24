"""Known-answer tests for lbganim.metrics.pointset (point-set quality measures)."""
import math

import numpy as np
import pytest

from naive import nearest_neighbour_distances
from lbganim.errors import LbganimError
from lbganim.metrics import pointset as ps


# --------------------------------------------------------------------------
# point sets
# --------------------------------------------------------------------------
def square_grid(n, offset=0.0):
    """n x n lattice of spacing 1/n on the unit torus."""
    i = (np.arange(n) + offset) / n
    gx, gy = np.meshgrid(i, i)
    return np.column_stack([gx.ravel(), gy.ravel()])


def hex_lattice(n_cols=26, n_rows=30):
    """Near-hexagonal lattice on the torus: rows 1/n_rows apart, every other one shifted.

    30/26 = 1.1538 is close to 2/sqrt(3) = 1.1547, so the lattice is hexagonal to 0.1 %.
    """
    pts = []
    for r in range(n_rows):
        shift = 0.5 * (r % 2)
        for c in range(n_cols):
            pts.append(((c + shift) / n_cols, r / n_rows))
    return np.asarray(pts)


def torus_diff(a, b):
    d = np.abs(a - b)
    return np.minimum(d, 1.0 - d)


def dart_throwing(rng, n, delta, batch=2048):
    """n points on the torus, pairwise >= r = delta * d_max(n) apart (random sequential adsorption).

    Background grid with cells of diagonal <= r (at most one point per cell); candidates
    are tested in batches against the 5x5 cell neighbourhood, then one by one.
    """
    r = delta * ps.d_max(n)
    r2 = r * r
    g = math.ceil(math.sqrt(2.0) / r)
    grid = -np.ones((g, g), dtype=np.int64)
    pts = np.zeros((n, 2))
    m = 0
    off = np.arange(-2, 3)
    while m < n:
        c = rng.random((batch, 2))
        ci = np.minimum((c * g).astype(np.int64), g - 1)
        nx = (ci[:, 0, None, None] + off[None, None, :]) % g
        ny = (ci[:, 1, None, None] + off[None, :, None]) % g
        nb = grid[ny, nx].reshape(len(c), -1)
        d = torus_diff(pts[np.maximum(nb, 0)], c[:, None, :])
        d2 = (d * d).sum(-1)
        d2[nb < 0] = np.inf
        keep = d2.min(axis=1) >= r2
        for p, (cx, cy) in zip(c[keep], ci[keep]):
            nbr = grid[(cy + off[:, None]) % g, (cx + off[None, :]) % g].ravel()
            nbr = nbr[nbr >= 0]
            if nbr.size:
                dd = torus_diff(pts[nbr], p)
                if (dd * dd).sum(-1).min() < r2:
                    continue
            pts[m] = p
            grid[cy, cx] = m
            m += 1
            if m == n:
                break
    return pts, r


# --------------------------------------------------------------------------
# periodogram
# --------------------------------------------------------------------------
def test_periodogram_matches_direct_double_loop():
    rng = np.random.default_rng(3)
    xy = rng.random((20, 2))
    kmax = 5
    P = ps.periodogram(xy, kmax)
    assert P.shape == (11, 11) and P.dtype == np.float64
    ref = np.empty((11, 11))
    for iy, ky in enumerate(range(-kmax, kmax + 1)):
        for ix, kx in enumerate(range(-kmax, kmax + 1)):
            s = 0j
            for x, y in xy:
                s += np.exp(-2j * np.pi * (kx * x + ky * y))
            ref[iy, ix] = abs(s) ** 2 / len(xy)
    np.testing.assert_allclose(P, ref, rtol=1e-10, atol=1e-12)
    assert P[kmax, kmax] == pytest.approx(20.0)  # DC left at N
    assert ps.periodogram(xy, kmax, zero_dc=True)[kmax, kmax] == 0.0


def test_periodogram_axes_and_blocks():
    # points on 5 vertical lines x = i/5 with random y: the x-structure shows at
    # kx = ±5 on the ky = 0 row only
    rng = np.random.default_rng(4)
    n = 5000  # more than one block of the matrix products
    xy = np.column_stack([rng.integers(0, 5, n) / 5.0, rng.random(n)])
    kmax = 6
    P = ps.periodogram(xy, kmax)
    kx = np.arange(-kmax, kmax + 1)
    # direct vectorised reference
    K = np.stack(np.meshgrid(kx, kx, indexing="xy"), -1)  # K[iy, ix] = (kx, ky)
    phase = -2j * np.pi * (xy[:, 0, None, None] * K[..., 0] + xy[:, 1, None, None] * K[..., 1])
    ref = np.abs(np.exp(phase).sum(0)) ** 2 / n
    np.testing.assert_allclose(P, ref, rtol=1e-9, atol=1e-6)
    # the x-structure shows at kx = ±5 on the ky = 0 row, i.e. along the columns
    assert P[kmax, kmax + 5] > 0.1 * n and P[kmax + 5, kmax] < 0.01 * n


def test_periodogram_of_lattice_is_N_on_reciprocal_lattice_and_zero_elsewhere():
    n = 32
    for offset in (0.0, 0.5):
        xy = square_grid(n, offset)
        N = n * n
        kmax = 70
        P = ps.periodogram(xy, kmax)
        k = np.arange(-kmax, kmax + 1)
        on = (k[:, None] % n == 0) & (k[None, :] % n == 0)  # 0, ±32, ±64 per axis
        assert on.sum() == 25
        np.testing.assert_allclose(P[on], N, rtol=1e-9)
        assert P[~on].max() < 1e-8


def test_mean_periodogram_is_mean():
    rng = np.random.default_rng(5)
    sets = [rng.random((50, 2)), rng.random((70, 2))]
    M = ps.mean_periodogram(sets, 8)
    np.testing.assert_allclose(M, 0.5 * (ps.periodogram(sets[0], 8) + ps.periodogram(sets[1], 8)))
    assert M[8, 8] == pytest.approx(60.0)  # DC: the mean N
    assert ps.mean_periodogram(sets, 8, zero_dc=True)[8, 8] == 0.0


# --------------------------------------------------------------------------
# radial power and anisotropy
# --------------------------------------------------------------------------
def test_radial_annuli_known_answer():
    kmax = 10
    k = np.arange(-kmax, kmax + 1)
    r = np.hypot(k[:, None], k[None, :])
    P = np.floor(r + 0.5)  # the value of every frequency is its annulus index
    P[kmax, kmax] = 1e9  # DC must be excluded
    f, power = ps.radial_power(P)
    np.testing.assert_array_equal(f, np.arange(1, kmax + 1))
    np.testing.assert_array_equal(power, f)
    f, a = ps.anisotropy(P)
    assert np.all(np.isneginf(a))  # constant over every annulus
    # annulus 1 = the 8 neighbours of DC; annulus 2 has |k| in [1.5, 2.5)
    P2 = np.zeros_like(P)
    P2[kmax - 1:kmax + 2, kmax - 1:kmax + 2] = 3.0
    P2[kmax, kmax] = 0.0
    P2[kmax, kmax + 1] = 11.0  # one of the 8 differs
    f, power = ps.radial_power(P2)
    vals = np.array([11.0] + [3.0] * 7)
    assert power[0] == pytest.approx(vals.mean())
    assert np.all(power[1:] == 0.0)
    f, a = ps.anisotropy(P2)
    assert a[0] == pytest.approx(10 * np.log10(vals.var(ddof=1) / vals.mean() ** 2))
    assert np.all(np.isnan(a[1:]))  # zero power: nan, and no warning (filterwarnings = error)


def test_white_noise_radial_power_is_flat_one_and_anisotropy_matches_theory():
    rng = np.random.default_rng(11)
    M = 10
    sets = [rng.random((2000, 2)) for _ in range(M)]
    P = ps.mean_periodogram(sets, 64)
    f, power = ps.radial_power(P)
    assert abs(power.mean() - 1.0) < 0.03
    assert np.all(np.abs(power[f >= 8] - 1.0) < 0.25)
    f, a = ps.anisotropy(P)
    # mean of M periodograms of exponential(1) values: variance 1/M -> -10 log10(M) dB
    assert ps.white_noise_anisotropy_db(M) == pytest.approx(-10.0)
    assert abs(a[f >= 16].mean() - ps.white_noise_anisotropy_db(M)) < 0.5
    # one periodogram: ~0 dB (small-sample bias of log(s^2/mean^2) is slightly negative)
    f, a1 = ps.anisotropy(ps.periodogram(sets[0], 64))
    assert -0.8 < a1[f >= 16].mean() < 0.3


def test_normalized_frequencies_and_d_max():
    np.testing.assert_allclose(ps.normalized_frequencies([10.0, 20.0], 400), [0.5, 1.0])
    assert ps.d_max(1000) == pytest.approx(math.sqrt(2 / (math.sqrt(3) * 1000)))


# --------------------------------------------------------------------------
# nearest-neighbour distances
# --------------------------------------------------------------------------
def test_nn_distances_wraps_around():
    xy = np.array([[0.01, 0.5], [0.99, 0.5]])
    np.testing.assert_allclose(ps.nn_distances(xy), [0.02, 0.02], rtol=1e-12)
    np.testing.assert_allclose(ps.nn_distances(xy, periodic=False), [0.98, 0.98], rtol=1e-12)
    xy = np.array([[0.995, 0.997], [0.004, 0.002], [0.5, 0.5]])  # across the corner
    d = ps.nn_distances(xy)
    assert d[0] == pytest.approx(math.hypot(0.009, 0.005)) and d[1] == d[0]


@pytest.mark.parametrize("periodic", [True, False])
def test_nn_distances_match_brute_force(periodic):
    rng = np.random.default_rng(7)
    cases = [rng.random((n, 2)) for n in (2, 3, 7, 64, 1500)]
    cases.append(0.05 * rng.random((300, 2)))  # clustered in a corner: long ring searches
    cases.append(np.vstack([0.02 * rng.random((200, 2)), rng.random((5, 2))]))  # far outliers
    dup = rng.random((100, 2))
    cases.append(np.vstack([dup, dup[:10]]))  # duplicate points
    for xy in cases:
        np.testing.assert_allclose(ps.nn_distances(xy, periodic), nearest_neighbour_distances(xy, periodic),
                                   rtol=1e-12, atol=0)
    if not periodic:  # the plane: any coordinates
        xy = 50.0 * rng.normal(size=(400, 2))
        np.testing.assert_allclose(ps.nn_distances(xy, False), nearest_neighbour_distances(xy, False), rtol=1e-12)
    if periodic:  # coordinates are taken modulo 1
        xy = rng.random((200, 2))
        np.testing.assert_allclose(ps.nn_distances(xy + [3.0, -2.0]), nearest_neighbour_distances(xy, True), rtol=1e-12)
    assert np.isinf(ps.nn_distances([[0.3, 0.3]], periodic)[0])
    assert ps.nn_distances(np.zeros((0, 2)), periodic).shape == (0,)


# --------------------------------------------------------------------------
# delta_min / delta_avg
# --------------------------------------------------------------------------
def test_delta_min_of_square_grid_is_spacing_over_d_max():
    n = 32
    xy = square_grid(n)
    expected = (1.0 / n) / ps.d_max(n * n)  # = sqrt(sqrt(3)/2) = 0.9306
    assert ps.delta_min(xy) == expected
    assert ps.delta_avg(xy) == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(math.sqrt(math.sqrt(3) / 2))
    # jittered grid: smaller, but still > 0
    rng = np.random.default_rng(2)
    jit = xy + rng.uniform(-0.25, 0.25, xy.shape) / n
    dj = ps.delta_min(jit)
    assert 0.0 < dj < expected
    assert dj >= 0.5 * expected - 1e-12  # jitter of ±1/4 cell per axis keeps half a spacing


def test_delta_min_of_hexagonal_lattice_is_one():
    xy = hex_lattice()
    assert ps.delta_min(xy) == pytest.approx(1.0, abs=0.005)
    assert ps.delta_avg(xy) == pytest.approx(1.0, abs=0.005)


def test_delta_of_white_noise():
    rng = np.random.default_rng(8)
    xy = rng.random((1000, 2))
    assert ps.delta_min(xy) < 0.1
    # mean nn distance of a Poisson process is 1/(2 sqrt(N)): delta_avg = 0.4653
    assert ps.delta_avg(xy) == pytest.approx(0.5 / math.sqrt(1000) / ps.d_max(1000), abs=0.03)


def test_delta_of_dart_throwing():
    rng = np.random.default_rng(9)
    xy, r = dart_throwing(rng, 1000, 0.75)
    assert ps.delta_min(xy) >= r / ps.d_max(1000)
    assert ps.delta_min(xy) < 0.76  # random sequential adsorption: the bound is nearly reached
    # measured: 0.803-0.809 over seeds for delta = 0.75
    assert 0.78 < ps.delta_avg(xy) < 0.84


# --------------------------------------------------------------------------
# effective Nyquist frequency, oscillation, summary
# --------------------------------------------------------------------------
def test_effective_nyquist_and_oscillation_known_answers():
    f = np.arange(1, 11) / 10.0
    p = np.array([0.0, 0.05, 0.09, 0.2, 0.05, 1.0, 1.0, 2.0, 1.0, 1.0])
    assert ps.effective_nyquist(f, p) == pytest.approx(0.3)  # last before the first >= 0.1
    assert ps.effective_nyquist(f, p, threshold=0.3) == pytest.approx(0.5)
    assert ps.effective_nyquist(f, np.ones(10)) == 0.0
    assert ps.effective_nyquist(f, np.zeros(10)) == pytest.approx(1.0)
    # cumulative: area-weighted disk mean, C(0.4) = (0.1*0 + 0.2*.05 + 0.3*.09 + 0.4*.2)/1.0 = 0.117
    assert ps.effective_nyquist(f, p, cumulative=True) == pytest.approx(0.3)
    assert ps.effective_nyquist(f, p, cumulative=True, threshold=0.12) == pytest.approx(0.5)
    # Omega: area-weighted mean of (P-1)^2 above nu_eff = 0.3
    sel = f > 0.3
    expected = np.sum(f[sel] * (p[sel] - 1) ** 2) / np.sum(f[sel])
    assert ps.oscillation(f, p) == pytest.approx(expected)
    assert ps.oscillation(f, p, nu_eff=0.55, nu_max=0.75) == pytest.approx(0.0)
    assert ps.oscillation(f, p, nu_eff=0.75, nu_max=0.85) == pytest.approx(1.0)
    assert np.isnan(ps.oscillation(f, p, nu_eff=2.0))


def test_effective_nyquist_blue_noise_above_white_noise():
    rng = np.random.default_rng(10)
    n, kmax, M = 1000, 80, 4
    pd = [dart_throwing(rng, n, 0.75)[0] for _ in range(M)]
    wn = [rng.random((n, 2)) for _ in range(M)]
    fr, p_pd = ps.radial_power(ps.mean_periodogram(pd, kmax))
    _, p_wn = ps.radial_power(ps.mean_periodogram(wn, kmax))
    nu = ps.normalized_frequencies(fr, n)
    # measured over seeds: 0.41-0.51 (radial), 0.60 (cumulative) for dart throwing; 0 for white
    assert ps.effective_nyquist(nu, p_wn) == 0.0
    assert ps.effective_nyquist(nu, p_pd) > 0.25
    assert ps.effective_nyquist(nu, p_pd, cumulative=True) > 0.4
    assert ps.effective_nyquist(nu, p_wn, cumulative=True) == 0.0
    # the dart-throwing peak makes it oscillate more than white noise
    assert ps.oscillation(nu, p_pd) > 10 * ps.oscillation(nu, p_wn)


def test_summary():
    xy = hex_lattice()
    s = ps.summary(xy)
    assert set(s) == {"N", "delta_min", "delta_avg", "nu_eff", "omega"}
    assert s["N"] == 780
    assert s["delta_min"] == pytest.approx(ps.delta_min(xy))
    # no power below the first ring of peaks at sqrt(2/sqrt(3)) = 1.0746 (units of sqrt(N))
    assert 1.0 < s["nu_eff"] < 1.075
    assert s["omega"] > 10.0  # a lattice is all peaks
    rng = np.random.default_rng(12)
    w = ps.summary(rng.random((2000, 2)))
    assert w["nu_eff"] == 0.0
    assert w["omega"] < 0.02


def test_bad_input():
    with pytest.raises(LbganimError):
        ps.periodogram(np.zeros((5, 3)), 4)
    with pytest.raises(LbganimError):
        ps.periodogram(np.zeros((5, 2)), 0)
    with pytest.raises(LbganimError):
        ps.nn_distances([[0.1, np.nan], [0.2, 0.3]])
    with pytest.raises(LbganimError):
        ps.radial_power(np.zeros((4, 4)))
    with pytest.raises(LbganimError):
        ps.delta_min([[0.1, 0.1]])
    with pytest.raises(LbganimError):
        ps.effective_nyquist([0.2, 0.1], [0.0, 0.0])
