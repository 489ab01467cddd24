"""Deep zoom: perturbation against a direct arbitrary-precision iteration, glitches, guards,
agreement with the float64 kernel, the band origin, --counts-out and coherence."""
import math

import numpy as np
import pytest

mpmath = pytest.importorskip("mpmath")

from naive import smooth_count_mp  # noqa: E402
from lbganim import mandelbrot as M  # noqa: E402
from lbganim.cli import main  # noqa: E402
from lbganim.errors import LbganimError  # noqa: E402
from lbganim.mandelbrot.deep import DeepView, deep_counts  # noqa: E402
from lbganim.mandelbrot.places import MISIUREWICZ_24_1 as MIS  # noqa: E402
from lbganim.mandelbrot.reference import precision_bits, reference_orbit  # noqa: E402
from lbganim.params import MandelbrotParams  # noqa: E402

B2 = M.ESCAPE_RADIUS ** 2


def escape_n(mu):
    """The escape iteration behind a smooth count ``n + 1 - log2(ln|z_n|)``, 256 < |z_n| <= 256^2."""
    return math.floor(mu - 1.0 + math.log2(math.log(256.0 ** 2))) if mu >= 0 else None


def direct(view, rows, cols, max_iter):
    """(n, mu) of pixel centres by mpmath, at the kernel's pixel size (53-bit mantissa), with
    64 bits more than the kernel's reference orbit."""
    prec = precision_bits(view.log2_step) + 64
    sm, se = view.step_binary()
    out = {}
    with mpmath.workprec(prec):
        step = mpmath.ldexp(mpmath.mpf(sm), se)
        for r in rows:
            for c in cols:
                re_ = mpmath.mpf(view.center[0]) + (c + 0.5 - view.out_w / 2) * step
                im_ = mpmath.mpf(view.center[1]) - (r + 0.5 - view.out_h / 2) * step
                out[r, c] = smooth_count_mp(re_, im_, max_iter, prec)
    return out


def compare(view, max_iter, rows, cols):
    """Every sampled pixel: the same escape iteration (or both inside) and the smooth count
    within 1e-6 of the direct iteration. Returns (share close, inside, boundary, ref, work)."""
    ref = reference_orbit(view.center, prec=precision_bits(view.log2_step), max_iter=max_iter,
                          bailout2=B2)
    mu, gpx, work = deep_counts(view, ref, max_iter=max_iter, bailout2=B2)
    want = direct(view, rows, cols, max_iter)
    close, n_inside, n_boundary = 0, 0, 0
    for (r, c), (n, m) in want.items():
        got = mu[r, c]
        if m < 0:
            assert got < 0, (r, c, got)
            n_inside += 1
            close += 1
            continue
        assert got >= 0, (r, c, got, n, m)
        assert escape_n(got) == n, (r, c, got, n, m, gpx[r, c])
        # the count changes gpx per pixel: past about 1e5 (closer than 1e-5 pixel to the set)
        # the float64 pass cannot place the sample to 1e-6 in mu; the double-double redo does
        n_boundary += gpx[r, c] > 1e5
        assert abs(got - m) <= 1e-6, (r, c, got, m, gpx[r, c])
        close += 1
    return close / len(want), n_inside, n_boundary, ref, work


#: the period-3 component's centre (superattracting): every pixel about it is inside
PERIOD_3 = ("-1.7548776662466927600495088963585286918946066177727931439892839706460806551280810"
            "907382270928422503036", "0")


@pytest.mark.parametrize("width, max_iter, digits, size", [
    ("1e-5", 1500, 20, (12, 12)), ("1e-20", 3000, 38, (12, 12)), ("1e-60", 6000, 100, (12, 7)),
    ("1e-300", 20000, 320, (7, 3))])
def test_perturbation_matches_direct_iteration(width, max_iter, digits, size):
    center = (MIS[0][:digits], MIS[1][:digits])
    # the direct iteration costs ~0.2 s per pixel at 1e-300 (18000 iterations at 1060 bits);
    # there the middle pixel's centre is the centre itself, 1e-320 from the Misiurewicz point
    w, h = size
    view = DeepView(center, width, w, h)
    share, _, n_boundary, ref, work = compare(view, max_iter, range(h), range(w))
    assert share == 1.0  # every sample: 99.9 % of them
    assert ref.escaped  # the centre, rounded to its digits, lies just outside the set
    assert n_boundary >= 1 and work[2] >= 1  # boundary samples, some redone
    if width in ("1e-60", "1e-300"):
        assert work[1] > work[0]  # most iterations are skipped at depth


@pytest.mark.parametrize("width", ["1e-5", "1e-20", "1e-60", "1e-300"])
def test_inside_pixels_match_at_every_depth(width):
    digits = 100 if width != "1e-300" else 340
    view = DeepView((PERIOD_3[0][:digits], PERIOD_3[1]), width, 3, 2)
    share, n_inside, _, ref, _ = compare(view, 400, range(2), range(3))
    assert n_inside == 6 and share == 1.0 and not ref.escaped


@pytest.mark.parametrize("width", ["1e-5", "1e-20"])
def test_inside_and_slow_boundary_pixels_match(width):
    # the cusp of the period-3 mini-brot: interior to the left, parabolic slow escape around
    im = "0.000003" if width == "1e-5" else "0.000000000000000000003"
    view = DeepView(("-1.75", im), width, 6, 3)
    share, n_inside, _, _, _ = compare(view, 1200, range(3), range(6))
    assert n_inside >= 3 and share == 1.0


def test_an_early_escaping_reference_still_matches():
    # the centre lies 0.45 widths off the spiral's centre: its reference escapes about 90
    # iterations before the pixels near the spiral, which must rebase to go on (a glitch
    # without rebasing)
    width = mpmath.mpf("1e-20")
    with mpmath.workprec(200):
        re_ = mpmath.nstr(mpmath.mpf(MIS[0][:60]) + width * 0.45, 50)
    view = DeepView((re_, MIS[1][:60]), "1e-20", 8, 4)
    share, _, _, ref, _ = compare(view, 3000, range(4), range(8))
    assert share == 1.0
    mu, _, _ = deep_counts(view, ref, max_iter=3000, bailout2=B2)
    assert ref.escaped and ref.n_ref < mu.max() - 30


def test_shallow_views_agree_with_the_float64_kernel():
    w, h = 48, 27
    fv = M.MandelbrotView(*M.DEFAULT_CENTER, 0.01, w, h)
    mu64, grad64 = M.smooth_counts(fv, max_iter=2000)
    view = DeepView(tuple(repr(v) for v in M.DEFAULT_CENTER), "0.01", w, h)
    ref = reference_orbit(view.center, prec=80, max_iter=2000, bailout2=B2)
    mu, gpx, _ = deep_counts(view, ref, max_iter=2000, bailout2=B2)
    assert ((mu < 0) == (mu64 < 0)).all()
    diff = np.abs(mu - mu64)
    # within 1e-9 wherever float64 can tell (the count changing less than 1e3 per pixel:
    # most of the frame); closer to the set both kernels round, to about 1e-12 gpx
    tell = gpx < 1e3
    assert tell.mean() > 0.9 and (diff[tell] <= 1e-9).all()
    assert (diff <= 1e-9 + 2e-12 * gpx).all()
    assert np.allclose(gpx[tell & (mu > 0)], grad64[tell & (mu > 0)] * fv.step, rtol=1e-6)


@pytest.mark.parametrize("args, says", [
    (["--center", "abc", "0"], "decimal"),
    (["--center", "nan", "0"], "finite"),
    (["--start-width", "0"], "> 0"),
    (["--start-width=-1e-5"], "> 0"),
    (["--start-width", "inf"], "finite"),
    (["--start-width", "1e-1600"], "1e-1500"),
    (["--start-width", "1e-5", "--end-width", "1e-1600", "--zoom", "2"], "1e-1500"),
])
def test_bad_deep_requests_get_one_line_before_any_work(args, says, capsys, tmp_path):
    out = tmp_path / "never.mp4"
    assert main(["mandelbrot", "-o", str(out), "-q", "--frames", "1", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and says in err, err
    assert not any(tmp_path.iterdir())


def test_decimal_centre_and_widths_round_trip_through_the_config():
    from lbganim import params as P

    mp = MandelbrotParams(center=(MIS[0][:120], MIS[1][:120]), start_width="1e-1000",
                          zoom=2.0, frames=1)
    text = P.to_toml([mp])
    import tomllib

    back = P.build(MandelbrotParams, tomllib.loads(text)["mandelbrot"])
    assert back.center == (MIS[0][:120], MIS[1][:120]) and back.start_width == "1e-1000"
    # the default stays a float pair, written as before
    assert MandelbrotParams().center == M.DEFAULT_CENTER


def test_end_width_sets_the_frame_count():
    mp = MandelbrotParams(start_width=4.0, zoom=2.0, end_width="1e-3")
    assert mp.frames == 13  # 4 / 2**12 < 1e-3 <= 4 / 2**11
    assert MandelbrotParams(start_width=4.0, zoom=2.0, end_width="4").frames == 1


def test_width_1e_1000_renders_a_spiral(tmp_path):
    # the extended exponent range: a width float64 cannot even hold
    center = (MIS[0], MIS[1])
    view = DeepView(center, "1e-1000", 24, 14)
    from lbganim.mandelbrot.zoom import frame_budget  # noqa: F401

    ref = reference_orbit(center, prec=precision_bits(view.log2_step), max_iter=70000,
                          bailout2=B2)
    mu, gpx, work = deep_counts(view, ref, max_iter=70000, bailout2=B2)
    assert (mu > 0).all()
    # counts grow about 60 per decade at this point: ~ 60000 at 1e-1000
    assert 50000 < mu.min() < mu.max() < 70000
    assert mu.max() - mu.min() > 20  # structure, not a flat tone
    assert work[1] > 10 * work[0]
    # the same pixels at the float64 scaling limit side agree with a direct spot check
    want = direct(view, [3], [5], 70000)[3, 5]
    assert escape_n(mu[3, 5]) == want[0] and abs(mu[3, 5] - want[1]) < 1e-6


def test_single_deep_frame_and_counts_out(tmp_path):
    c = tmp_path / "c" / "%06d.npy"
    png = tmp_path / "f.png"
    rc = main(["mandelbrot", "--center", MIS[0][:80], MIS[1][:80], "--start-width", "1e-60",
               "--frames", "1", "--resolution", "32x18", "-o", str(png), "--counts-out", str(c),
               "-q"])
    assert rc == 0 and png.exists()
    counts = np.load(tmp_path / "c" / "000000.npy")
    assert counts.shape == (18, 32) and counts.dtype == np.float32
    view = DeepView((MIS[0][:80], MIS[1][:80]), "1e-60", 32, 18)
    want = direct(view, [2, 9], [3, 20], M.escape_budget(1e-60, 0.04))
    for (r, col), (n, m) in want.items():
        assert abs(counts[r, col] - m) < 1e-3  # float32
    # the picture, its config beside it (as every render saves its config), the counts
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c", "f.config.toml", "f.png"]


def deep_zoom(frames, **kw):
    return MandelbrotParams(center=(MIS[0][:80], MIS[1][:80]), resolution="96x54",
                            frames=frames, **kw)


def test_band_origin_keeps_deep_frames_readable():
    from lbganim.mandelbrot.frame import ZoomRenderer

    mp = deep_zoom(6, start_width="1e-40", zoom=1.1)
    r = ZoomRenderer(mp)
    assert r.follow  # auto: the zoom is deep
    for k, rho in r.frames():
        assert 0.15 <= rho.mean() <= 0.7, (k, rho.mean())
        assert rho.std() > 0.1  # bands and filaments, not a flat tone
    assert r.origin.value > 2000  # counts of ~2300 at 1e-40


def test_band_origin_changes_less_than_the_picture():
    from lbganim.kernels.perturbation import darkness_from_counts
    from lbganim.mandelbrot.frame import ZoomRenderer

    # through the float64 kernel's depths into perturbation's, at 1.25 per frame
    mp = deep_zoom(12, start_width="1e-8", zoom=1.25, bands="follow")
    trace = []
    r = ZoomRenderer(mp, trace=trace)
    outs = [rho for _, rho in r.frames()]
    origins = [t["origin"] for t in trace]
    w, h = mp.size()
    assert origins[-1] > origins[0] + 10  # it moves

    def dark(mu, gpx, shift):
        out = np.empty((h, w), dtype=np.float32)
        darkness_from_counts(mu, gpx, mp.supersample, shift, mp.period, 4.0, mp.paper, mp.ink,
                             mp.inside, mp.line_px, 0.9, True, out)
        return out

    for k in range(1, mp.frames):
        mu, gpx, _ = r.sample_counts(k, mp.supersample)
        assert np.array_equal(dark(mu, gpx, origins[k]), outs[k])
        before = dark(mu, gpx, origins[k - 1])
        mapping = np.abs(outs[k] - before).mean()
        picture = np.abs(outs[k - 1] - before).mean()
        assert mapping <= picture, (k, mapping, picture)


def test_deep_zoom_stays_coherent():
    from lbganim.metrics import coherence as PS
    from lbganim.mandelbrot.source import zoom_animator, zoom_frames
    from lbganim.params import AnimateParams, StippleParams

    s = 1.05
    mp = deep_zoom(10, start_width="1e-40", zoom=s)
    anim = zoom_animator(mp, StippleParams(size=2.5), AnimateParams())
    pts = []
    w, h = mp.size()
    for k, rho in zoom_frames(mp):
        res = anim.frame(k, rho).result
        pts.append(dict(xy=res.xy, diameter=res.diameter, id=res.id, width=w, height=h))
    c = np.array([w / 2, h / 2])
    rows = [PS.pair(a, b, moved=c + s * (a["xy"] - c)) for a, b in zip(pts, pts[1:])]
    expected = 1.0 - 1.0 / s ** 2
    late = np.mean([r["births"] for r in rows[4:]])
    # measured: survival 0.93-0.97, births 0.11-0.16 (the shallow zoom at this size:
    # 0.98-0.99 and 0.10-0.12; the deep view holds more filaments)
    assert min(r["survival"] for r in rows) >= 0.9
    assert 0.6 * expected <= late <= 1.6 * expected, late


def test_deep_request_without_mpmath_names_the_extra(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "mpmath", None)  # import mpmath now fails
    with pytest.raises(LbganimError, match=r"lbganim\[deep\]"):
        MandelbrotParams(start_width="1e-20", frames=1)
    MandelbrotParams(start_width=1e-5, frames=1)  # shallow zooms need no mpmath


def test_deep_zoom_resumes_to_the_same_frames(tmp_path, monkeypatch):
    from lbganim.video.animate import Animator

    def argv(d):
        return ["mandelbrot", "--center", MIS[0][:80], MIS[1][:80], "--start-width", "1e-40",
                "--zoom", "1.1", "--frames", "4", "--resolution", "48x27", "-q",
                "--points-dir", str(d / "pts"), "--density-out", str(d / "dens") + "/"]

    a, b = tmp_path / "a", tmp_path / "b"
    assert main(argv(a)) == 0
    original, calls = Animator.frame, []

    def frame(self, *args, **kwargs):
        calls.append(1)
        if len(calls) > 2:
            raise KeyboardInterrupt
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Animator, "frame", frame)
    assert main(argv(b)) == 130
    monkeypatch.undo()
    assert main(argv(b) + ["--resume"]) == 0
    names = sorted(p.name for p in (a / "pts").glob("frame_*.npz"))
    assert len(names) == 4 and names == sorted(p.name for p in (b / "pts").glob("frame_*.npz"))
    for name in names:
        pa, pb = np.load(a / "pts" / name), np.load(b / "pts" / name)
        assert np.array_equal(pa["xy"], pb["xy"]) and np.array_equal(pa["id"], pb["id"])
    for p in sorted((a / "dens").iterdir()):
        assert p.read_bytes() == (b / "dens" / p.name).read_bytes()
    # the exact decimal centre is in the saved config
    assert MIS[0][:80] in (a / "pts" / "config.toml").read_text()


def test_workers_give_the_same_frames_and_resume(tmp_path):
    def argv(d, *extra):
        return ["mandelbrot", "--center", MIS[0][:80], MIS[1][:80], "--start-width", "1e-40",
                "--zoom", "1.1", "--frames", "5", "--resolution", "48x27", "-q",
                "--points-dir", str(d / "pts"), "--counts-out", str(d / "c") + "/", *extra]

    a, b = tmp_path / "a", tmp_path / "b"
    assert main(argv(a)) == 0
    assert main(argv(b, "--workers", "2")) == 0
    names = sorted(p.name for p in (a / "pts").iterdir())
    assert len([n for n in names if n.endswith(".npz")]) == 5
    for sub in ("pts", "c"):
        assert sorted(p.name for p in (b / sub).iterdir()) == sorted(p.name for p in (a / sub).iterdir())
        for p in (a / sub).iterdir():
            assert p.read_bytes() == (b / sub / p.name).read_bytes(), (sub, p.name)
    # a render made with one worker count resumes with another (the frames are the same)
    (b / "pts" / "frame_000004.npz").unlink()
    (b / "pts" / "frame_000003.npz").unlink()
    assert main(argv(b, "--workers", "3", "--resume")) == 0
    for p in (a / "pts").iterdir():
        assert p.read_bytes() == (b / "pts" / p.name).read_bytes(), p.name


def test_workers_is_checked_against_its_range(capsys, tmp_path):
    assert main(["mandelbrot", "-o", str(tmp_path / "x.mp4"), "-q", "--workers", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "workers" in err, err


def test_ctrl_c_with_workers_stops_with_one_line(tmp_path):
    """Ctrl-C (SIGINT to the whole process group) while workers compute frames ahead: exit
    130 with the command's one line, the workers gone, the finished frames kept."""
    import os
    import signal
    import subprocess
    import sys
    import time

    pts = tmp_path / "pts"
    proc = subprocess.Popen(
        [sys.executable, "-m", "lbganim", "mandelbrot", "--center", MIS[0][:60], MIS[1][:60],
         "--start-width", "1e-30", "--frames", "200", "--resolution", "96x54", "--workers", "2",
         "-q", "--points-dir", str(pts)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 180
    while not list(pts.glob("frame_*.npz")):
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    err = proc.communicate(timeout=90)[1]
    assert proc.returncode == 130, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    deadline = time.monotonic() + 30
    while True:  # the workers are terminated; the kernel may take a moment to reap them
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        assert time.monotonic() < deadline, "workers left behind"
        time.sleep(0.1)
    assert list(pts.glob("frame_*.npz"))
