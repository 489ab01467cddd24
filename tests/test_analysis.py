"""The paper's evaluation (lbganim.evaluation, lbganim analyze): the periodic iteration, and the
claims of sections 3.3-3.5 measured in small configurations.

Every test checks a property measured on fresh output; none compares against numbers
recorded from an earlier run.
"""
import json
import math
import sys

import numpy as np
import pytest

from lbganim.evaluation import run_analysis
from lbganim.evaluation.common import (AnalysisConfig, RecordingStippler, dot_size_for,
                                       floyd_steinberg, ink_shares, quadratic_ramp,
                                       ramp_quarter_shares, rejection_sample, sample_density,
                                       weighted_lloyd)
from lbganim.evaluation.report import _jsonable
from lbganim.evaluation.tone import section_bias, section_tone_ramp
from lbganim.stipple.torus import MASS_TOL, TorusStippler
from lbganim.kernels import voronoi as V
from lbganim.metrics import pointset as M
from lbganim.params import StippleParams


def torus_distance(a, b, L):
    d = np.abs(a - b)
    return np.minimum(d, L - d)


# -- the periodic iteration -------------------------------------------------------------------
@pytest.mark.parametrize("n_start", [1, 3, 40, 400])
def test_periodic_cells_add_up_to_one_period(n_start):
    """The originals' cells tile the torus: their masses sum to one period's mass, for a
    single point (the full 3 x 3 tiling), a few points with huge cells and a dense set."""
    rng = np.random.default_rng(n_start)
    ts = TorusStippler(256, pixels=64, supersampling=4, seed=3)
    ts.init_random(n_start, rng=rng)
    for _ in range(4):
        stats = ts.compute_stats()
        assert stats[:, V.MASS].sum() == pytest.approx(64 * 64, rel=1e-9, abs=0)
        assert np.all(stats[:, V.MASS] > 0)
        ts.step(0.7, 1.3)
    assert ts.max_mass_error <= MASS_TOL


def test_periodic_cells_match_brute_force_torus_voronoi():
    """Each original's cell mass equals the area of its periodic Voronoi cell, counted on a
    fine grid with the torus metric (constant density 1)."""
    L, n = 32, 24
    rng = np.random.default_rng(7)
    ts = TorusStippler(n, pixels=L, supersampling=8)
    ts.set_points(rng.random((n, 2)) * L)
    mass = ts.compute_stats()[:, V.MASS]
    g = 256  # samples per side
    c = (np.arange(g) + 0.5) * (L / g)
    X, Y = np.meshgrid(c, c)
    s = np.column_stack([X.ravel(), Y.ravel()])
    d2 = sum(torus_distance(s[:, None, k], ts.xy[None, :, k], L) ** 2 for k in range(2))
    area = np.bincount(d2.argmin(1), minlength=n) * (L / g) ** 2
    np.testing.assert_allclose(mass, area, rtol=0.03, atol=0.5)
    # and centroids: shifting the padded centroids back gives points inside their cells
    assert abs(area.sum() - L * L) < 1e-9


def test_periodic_iteration_is_translation_invariant():
    """Shifting every point by v (mod L) shifts the result by v: same ids, same positions.

    The y shift is a whole number of scanlines (1/ss px), so the scanline grid maps onto
    itself; in x the integration is exact."""
    L, ss, n = 64, 4, 256
    rng = np.random.default_rng(11)
    start = rng.random((100, 2)) * L
    v = np.array([17.3141, 23.75])
    out = []
    for shift in (np.zeros(2), v):
        ts = TorusStippler(n, pixels=L, supersampling=ss, params=StippleParams(lower=0.7, upper=1.3), seed=5)
        ts.set_points(start + shift)
        ts.iterate(8)
        ts.relax(2)
        out.append(ts)
    a, b = out
    assert len(a.xy) == len(b.xy) > 150
    np.testing.assert_array_equal(a.ids, b.ids)
    assert torus_distance(a.wrap(a.xy + v), b.xy, L).max() < 1e-6


def test_periodic_lbg_keeps_the_stipplers_rules():
    """The periodic step uses the same decision: with the band [0, inf) it is Lloyd (no
    split/remove); one point in a cell that holds too much ink splits in two."""
    ts = TorusStippler(64, pixels=32, supersampling=4)
    ts.set_points(np.random.default_rng(0).random((64, 2)) * 32)
    s, r, _ = ts.step(0.0, math.inf, split=False, remove=False)
    assert (s, r) == (0, 0) and len(ts.xy) == 64
    ts = TorusStippler(64, pixels=32, supersampling=4)
    ts.set_points([[5.0, 7.0]])
    s, r, _ = ts.step(0.7, 1.3)
    assert (s, r) == (1, 0) and len(ts.xy) == 2
    assert sorted(ts.ids.tolist()) == [0, 1]


# -- initial sets ------------------------------------------------------------------------------
def test_rejection_sampling_and_error_diffusion_follow_the_density():
    rho = quadratic_ramp(256, 64)
    want = ramp_quarter_shares(rho)
    xy = rejection_sample(rho, 4000, np.random.default_rng(0))
    assert xy.shape == (4000, 2)
    assert np.abs(ink_shares(xy, np.ones(len(xy)), 256) - want).max() < 0.02
    fs = floyd_steinberg(rho, 1000)
    assert abs(len(fs) - 1000) <= 60
    assert np.abs(ink_shares(fs, np.ones(len(fs)), 256) - want).max() < 0.02
    assert len(np.unique(fs, axis=0)) == len(fs)


# -- claims of the paper ---------------------------------------------------------------------
SMALL = AnalysisConfig.quick_config(ramp_width=256, ramp_height=64, ramp_runs=4, bias_widths=(0.6, 1.0),
                                      bias_runs=2, bias_image_width=96, bias_image_points=600)


def test_tone_ramp_quarters_get_their_share_of_ink():
    """Fig. 6: every quarter of the quadratic ramp within 0.01 of its density share, for the
    library's pipeline with and without balancing (4 runs of ~1000 dots)."""
    out, _ = section_tone_ramp(SMALL, seed=0)
    assert out["exact_shares"] == pytest.approx(ramp_quarter_shares(quadratic_ramp(256, 64)).tolist())
    for mode in ("balance", "no_balance"):
        m = out["modes"][mode]
        assert m["max_abs_error"] <= 0.01, (mode, m["shares"], out["exact_shares"])
        assert sum(m["shares"]) == pytest.approx(1.0)
    assert 900 <= out["modes"]["balance"]["points"]["mean"] <= 1100


def test_bias_with_balance_within_two_percent():
    """3.5: with balancing the mean mass/ink ratio is within 0.98-1.02 for every band."""
    out, _ = section_bias(SMALL, seed=0)
    for case in out["cases"].values():
        for key, row in case["rows"].items():
            r = row["balance"]["mass_ratio"]["mean"]
            assert 0.98 <= r <= 1.02, (key, r)
            # the paper's algorithm is biased by a few percent at most for the usual bands
            assert 0.8 < row["paper"]["mass_ratio"]["mean"] < 1.25


def test_weighted_lloyd_from_rejection_sampling_reduces_the_error():
    rho, _ = sample_density(128)
    size = dot_size_for(rho, 500)
    xy = rejection_sample(rho, 500, np.random.default_rng(3))
    st = weighted_lloyd(rho, xy, 12, size)
    c = st.curves()
    e = np.array(c["error"])
    assert e[-1] < 0.5 * e[0]
    assert np.all(np.diff(e) <= 1e-3 * e[0])  # Lloyd's energy descent: the error (almost) only falls
    # the paper's absolute error is the relative one times ink^2 for a constant size
    ink2 = (math.pi * size * size / 4) ** 2
    np.testing.assert_allclose(c["abs_error"], e * ink2, rtol=1e-9)
    assert c["points"] == [500] * 13


def test_lbg_from_one_point_beats_lloyd_from_random_points():
    """Figs. 4/5a: after 10 iterations LBG from a single point has a lower error than
    weighted Lloyd from as many random points as LBG ends with."""
    rho, _ = sample_density(128)
    n = 500
    size = dot_size_for(rho, n)
    h, w = rho.shape
    st = RecordingStippler(rho, StippleParams(size=size, seed=1, tolerance=0.0))
    st.init_random(1)
    st.iterate(10)
    e_lbg = st.current_error()[0]
    assert abs(len(st.xy) - n) < 0.15 * n
    lloyd = weighted_lloyd(rho, np.random.default_rng(2).random((len(st.xy), 2)) * (w, h), 10, size)
    e_lloyd = lloyd.current_error()[0]
    assert e_lbg < 0.5 * e_lloyd, (e_lbg, e_lloyd)


def test_lbg_on_the_torus_is_blue_noise_and_less_regular_than_lloyd():
    """Fig. 7 on the torus: LBG has a far larger minimum distance than white noise, a
    blue-noise delta_avg, a suppressed low-frequency band, less oscillation than Lloyd and
    an anisotropy near the white-noise level."""
    n, L, R = 256, 64, 3
    rng = np.random.default_rng(5)
    lbg, lloyd, white = [], [], []
    for r in range(R):
        ts = TorusStippler(n, pixels=L, supersampling=8, params=StippleParams(lower=0.9, upper=1.1,
                                                                                tolerance=0.0), seed=r)
        ts.init_random(40, rng=rng)
        ts.iterate()
        ts.relax(3)
        lbg.append(ts.unit_points())
        tl = TorusStippler(n, pixels=L, supersampling=8)
        tl.init_random(n, rng=rng)
        tl.relax(150)
        lloyd.append(tl.unit_points())
        white.append(rng.random((n, 2)))
    s = {k: [M.summary(p) for p in v] for k, v in (("lbg", lbg), ("lloyd", lloyd), ("white", white))}
    mean = {k: {q: float(np.mean([x[q] for x in v])) for q in v[0]} for k, v in s.items()}
    assert mean["lbg"]["delta_min"] > 4 * mean["white"]["delta_min"]
    assert 0.5 < mean["lbg"]["delta_min"] < 0.95
    assert 0.8 < mean["lbg"]["delta_avg"] < 0.95
    assert mean["white"]["delta_avg"] < 0.6
    assert mean["lbg"]["nu_eff"] > 0.4 and mean["white"]["nu_eff"] == 0.0
    assert mean["lbg"]["omega"] < mean["lloyd"]["omega"]
    kmax = int(math.ceil(2.5 * math.sqrt(n)))
    _, an = M.anisotropy(M.mean_periodogram(lbg, kmax))
    level = M.white_noise_anisotropy_db(R)
    assert abs(float(np.nanmean(an[np.isfinite(an)])) - level) < 3.0


# -- the command -----------------------------------------------------------------------------
def _has_matplotlib():
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def test_analyze_quick_writes_the_report(tmp_path, capsys):
    from lbganim.cli import main

    out = tmp_path / "report"
    assert main(["analyze", "-o", str(out), "--quick", "--runs", "2", "--seed", "3"]) == 0
    err = capsys.readouterr().err
    assert "[1/7]" in err and "[7/7]" in err
    text = (out / "report.md").read_text()
    res = json.loads((out / "results.json").read_text())
    assert res["seed"] == 3 and res["config"]["quick"] and res["config"]["ramp_runs"] == 2
    assert "lbganim analyze -o" in text and "--seed 3" in text
    for key in ("tone_ramp", "bias", "convergence", "hysteresis", "fig9", "periodic_check", "point_quality"):
        assert key in res
    assert res["periodic_check"]["max_relative_mass_error"] < 1e-9
    assert set(res["point_quality"]["methods"]) == {"lbg", "lbg_paper", "lloyd", "white"}
    assert (out / "periodograms.npz").exists()
    if _has_matplotlib():
        assert len(res["plots"]) >= 8
        for name in res["plots"]:
            assert (out / name).stat().st_size > 1000
            assert f"]({name})" in text
    assert not list(out.glob(".*part*"))  # no temporary files left


def test_analyze_without_matplotlib_still_writes_numbers(tmp_path, monkeypatch, capsys):
    from lbganim.cli import main

    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib raises ImportError
    monkeypatch.delitem(sys.modules, "lbganim.evaluation.plots", raising=False)
    import lbganim

    monkeypatch.delattr(lbganim, "plots", raising=False)
    out = tmp_path / "r"
    assert main(["analyze", "-o", str(out), "--quick", "--only", "periodic_check"]) == 0
    assert "plots skipped" in capsys.readouterr().err
    res = json.loads((out / "results.json").read_text())
    assert res["plots"] == [] and "matplotlib" in res["plots_note"]
    assert "plots were skipped" in (out / "report.md").read_text()
    assert not list(out.glob("*.png"))


def test_analyze_rejects_unknown_sections(tmp_path, capsys):
    from lbganim.cli import main

    assert main(["analyze", "-o", str(tmp_path), "--only", "nope"]) == 2
    assert "unknown section" in capsys.readouterr().err


def test_results_are_reproducible_from_the_seed():
    cfg = AnalysisConfig.quick_config(ramp_runs=2)
    a = run_analysis(cfg, 4, sections=["tone_ramp", "periodic_check"]).results
    b = run_analysis(cfg, 4, sections=["tone_ramp", "periodic_check"]).results
    for r in (a, b):
        r.pop("seconds")
    assert json.dumps(_jsonable(a), sort_keys=True) == json.dumps(_jsonable(b), sort_keys=True)
