"""The starting set: the dither start (error diffusion of the density) against the
paper's single random point, and the diffusion kernel against a plain reference."""
import numpy as np
import pytest

from lbganim.evaluation.common import ink_shares, quadratic_ramp, ramp_quarter_shares
from lbganim.kernels.dither import diffuse
from lbganim.kernels.lbg import _hash01
from lbganim.params import StippleParams
from lbganim.stipple import Stippler, ink
from lbganim.stipple.start import THRESHOLD_JITTER, dither_points, expected_dots

from helpers import at_thread_counts
from naive import dither_reference

RAMP_W, RAMP_H, RAMP_DOTS = 256, 64, 600


def _size(rho, n):
    return float(np.sqrt(4.0 * rho.sum(dtype=np.float64) / (np.pi * n)))


@pytest.fixture(scope="module")
def qramp():
    return quadratic_ramp(RAMP_W, RAMP_H)


def _run(rho, **kw):
    st = Stippler(rho, StippleParams(size=_size(rho, RAMP_DOTS), **kw))
    return st, st.run()


def test_diffusion_matches_the_reference():
    rng = np.random.default_rng(4)
    q = (rng.random((9, 13)) * 0.6).astype(np.float32)
    out = np.empty((200, 2))
    for seed, jitter in ((0, 0.0), (7, THRESHOLD_JITTER)):
        n = diffuse(q, seed, jitter, out)
        want = dither_reference(q, seed, jitter, _hash01)  # the kernels' hash, called from Python
        assert n == len(want) > 0
        np.testing.assert_allclose(out[:n], want, rtol=0, atol=1e-12)


def test_diffusion_count_and_places(qramp):
    q = expected_dots(qramp, StippleParams(size=_size(qramp, RAMP_DOTS)))
    assert q.dtype == np.float32 and q.sum(dtype=np.float64) == pytest.approx(RAMP_DOTS, rel=1e-5)
    xy = dither_points(q, 3)
    assert abs(len(xy) - RAMP_DOTS) <= 0.02 * RAMP_DOTS
    # each quarter of the ramp gets its share of the dots
    quarter = np.clip((xy[:, 0] * 4 / RAMP_W).astype(int), 0, 3)
    want = np.array([q[:, i * RAMP_W // 4:(i + 1) * RAMP_W // 4].sum() for i in range(4)])
    np.testing.assert_allclose(np.bincount(quarter, minlength=4), want, rtol=0.05, atol=3)
    assert xy[:, 0].min() >= 0 and xy[:, 0].max() < RAMP_W and xy[:, 1].max() < RAMP_H
    # a flat area gives no lattice: the threshold noise breaks error diffusion's patterns
    flat = dither_points(np.full((64, 64), 0.1), 3)
    cols = np.bincount(flat[:, 0].astype(int), minlength=64)
    assert len(np.unique(np.diff(np.sort(flat[:, 0])))) > len(flat) // 2 and cols.max() <= 12


def test_dither_start_reaches_the_tone_in_fewer_iterations(qramp):
    want = ramp_quarter_shares(qramp)
    its, err, bias = {}, {}, {}
    for start in ("point", "dither"):
        shares, n, b = [], [], []
        for seed in range(4):
            st, res = _run(qramp, start_set=start, seed=seed)
            shares.append(ink_shares(res.xy, res.diameter, RAMP_W))
            assert abs(float(np.mean(res.mass_ratio)) - 1.0) <= 0.01
            n.append(len(res.history))
            _, nb = _run(qramp, start_set=start, seed=seed, balance=False)
            b.append(float(np.mean(nb.mass_ratio)))
        its[start], bias[start] = n, float(np.mean(b))
        err[start] = float(np.abs(np.mean(shares, axis=0) - want).max())
    assert max(its["dither"]) < min(its["point"]) - 8, its
    assert max(its["dither"]) <= 14, its
    assert err["dither"] <= 0.005 and err["point"] <= 0.005, err
    # without balancing the bias the hysteresis leaves stays small from either start
    # (paper 3.5: 1.02-1.06); with it, the mean mass/ink ratio is 1 (checked above per run)
    assert abs(bias["dither"] - 1.0) <= 0.02 and abs(bias["point"] - 1.0) <= 0.02, bias


def test_dither_start_is_reproducible_from_the_seed(qramp):
    a = _run(qramp, seed=5)[1]
    b = _run(qramp, seed=5)[1]
    c = _run(qramp, seed=6)[1]
    assert np.array_equal(a.xy, b.xy) and np.array_equal(a.id, b.id) and np.array_equal(a.diameter, b.diameter)
    assert not (len(a) == len(c) and np.array_equal(a.xy, c.xy))
    s1, s2 = Stippler(qramp, StippleParams(seed=5)), Stippler(qramp, StippleParams(seed=5))
    s1.init_dither()
    s2.init_dither()
    assert np.array_equal(s1.xy, s2.xy) and s1.schedule_iteration == StippleParams().dither_ramp_start


def test_thread_count_does_not_change_the_dither_start(qramp):
    out = at_thread_counts(lambda: _run(qramp, seed=2)[1])
    assert np.array_equal(out[0].xy, out[1].xy) and np.array_equal(out[0].id, out[1].id)


def _refine_run(history, p):
    """The iterations at the refine band, which end where the settle band begins."""
    lower = np.asarray(history.lower)
    tail = len(lower) - p.relax_iterations - 1 - p.settle_iterations
    k = tail
    while k > 0 and lower[k - 1] == p.refine_lower:
        k -= 1
    return tail - k


def test_each_start_its_refine_count(qramp):
    st, res = _run(qramp, start_set="point", seed=1)
    p = st.params
    # from one point the count doubles, then the point start's refine iterations
    assert list(res.history.points[:4]) == [1, 2, 4, 8] and not st.dithered
    assert _refine_run(res.history, p) == p.refine_iterations == 6
    st, res = _run(qramp, seed=1)
    assert st.dithered and res.history.points[0] > 0.9 * RAMP_DOTS
    assert _refine_run(res.history, p) == p.dither_refine_iterations == 2
    st, res = _run(qramp, seed=1, dither_refine_iterations=3)
    assert _refine_run(res.history, st.params) == 3


def test_dither_start_other_size_models_and_counts(qramp):
    for kw in (dict(size_model="greyscale", size_min=3.0, size_max=6.0), dict(size_model="radial", size_min=3.0,
               size_max=6.0), dict(points=400)):
        st = Stippler(qramp, StippleParams(**kw))
        st.init_dither()
        res = Stippler(qramp, StippleParams(**kw)).run()
        # the start holds about the dots the run ends with
        assert 0.8 * len(res) <= len(st.xy) <= 1.25 * len(res), (kw, len(st.xy), len(res))
    assert len(Stippler(qramp, StippleParams(points=400)).run()) == 400


def test_too_little_ink_for_one_dot_starts_from_one_point():
    rho = np.full((8, 8), 0.01, np.float32)
    st = Stippler(rho, StippleParams(size=4.0))
    assert float(rho.sum() / ink(np.float64(4.0))) < 0.5
    st.init_dither()
    assert len(st.xy) == 1 and not st.dithered
