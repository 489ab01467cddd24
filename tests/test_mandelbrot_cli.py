"""``lbganim mandelbrot``: the zoom animation end to end, scored with the analytic flow."""
import numpy as np
import pytest

from lbganim.cli import main
from lbganim.flow.analytic import ZoomFlow
from lbganim.io.points import load_points
from lbganim.metrics import coherence as M

W, H, S = 192, 108, 1.02


@pytest.fixture(scope="module")
def zoom_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("zoom")
    rc = main(["mandelbrot", "-o", str(d / "zoom.mp4"), "--points-dir", str(d / "pts"), "-q",
               "--resolution", f"{W}x{H}", "--frames", "8", "--zoom", str(S), "--size", "2.0",
               "--start-width", "0.05"])
    assert rc == 0
    return d


def test_zoom_is_coherent_with_the_analytic_flow(zoom_dir):
    frames = [load_points(zoom_dir / "pts" / f"frame_{k:06d}.npz") for k in range(8)]
    flow = ZoomFlow((W / 2, H / 2), S, W, H)
    rows = [M.pair(a, b, moved=flow.move(a["xy"])) for a, b in zip(frames, frames[1:])]
    s = M.summarize(rows)
    assert s["survival"] >= 0.95
    # a zoom must give birth to 1 - 1/s^2 of the dots every frame, and each split shifts
    # its neighbours: typical dots move under 0.1 spacing, the mean carries the births
    assert s["residual_median"] <= 0.1
    assert s["residual"] <= 0.15
    # zooming in by s pushes 1 - 1/s^2 of the area out of the frame: as many dots die at
    # the border, and about as many are born inside, where the spreading leaves too little ink
    expected = 1 - 1 / S**2
    assert 0.5 * expected < s["births"] < 1.5 * expected
    assert abs(s["deaths"] - expected) < 0.5 * expected + 0.02


def test_without_the_zoom_flow_coherence_breaks(zoom_dir):
    frames = [load_points(zoom_dir / "pts" / f"frame_{k:06d}.npz") for k in range(8)]
    rows = [M.pair(a, b, moved=a["xy"]) for a, b in zip(frames, frames[1:])]
    assert M.summarize(rows)["residual"] > 0.3


def test_outputs_and_points_contract(zoom_dir):
    import imageio.v3 as iio

    p = load_points(zoom_dir / "pts" / "frame_000003.npz")
    assert p["xy"].dtype == np.float64 and p["id"].dtype == np.int64
    assert (p["width"], p["height"], p["frame"]) == (W, H, 3)
    assert len(np.unique(p["id"])) == len(p["id"])
    n = sum(1 for _ in iio.imiter(zoom_dir / "zoom.mp4", plugin="pyav")) if _has_pyav() else \
        _count_frames(zoom_dir / "zoom.mp4")
    assert n == 8
    assert (zoom_dir / "zoom.config.toml").exists()


def _has_pyav():
    try:
        import av  # noqa: F401
    except ImportError:
        return False
    return True


def _count_frames(path):
    import imageio_ffmpeg

    return imageio_ffmpeg.count_frames_and_secs(str(path))[0]


def test_too_deep_a_zoom_is_refused(capsys):
    # past the deep renderer's limit (1e-1500): frame 99999 would be about 1e-17618 wide
    rc = main(["mandelbrot", "-o", "never.mp4", "--start-width", "1e-9", "--zoom", "1.5",
               "--frames", "100000", "-q"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "precision" in err.lower() and len(err.strip().splitlines()) == 1


def test_bad_resolution_is_refused(capsys):
    assert main(["mandelbrot", "-o", "never.mp4", "--resolution", "big", "-q"]) == 2
    assert "resolution" in capsys.readouterr().err


def test_mapping_options_reach_the_density():
    from lbganim.mandelbrot.source import zoom_frames as frames
    from lbganim.params import MandelbrotParams

    base = dict(resolution="64x36", frames=1, start_width=4.5)
    _, dark = next(frames(MandelbrotParams(**base)))
    _, light = next(frames(MandelbrotParams(**base, inside=0.3, paper=0.0)))
    inside = dark >= 0.999  # the set's interior at the default inside = 1
    assert inside.any()
    assert np.allclose(light[inside], 0.3, atol=0.02)
    assert light[~inside].mean() < dark[~inside].mean()


def test_a_new_render_replaces_older_points_files(tmp_path):
    base = ["mandelbrot", "--points-dir", str(tmp_path / "p"), "-q", "--resolution", "64x36",
            "--start-width", "0.05"]
    assert main(base + ["--frames", "4"]) == 0
    assert main(base + ["--frames", "2", "--replace"]) == 0  # without it: refused
    assert sorted(f.name for f in (tmp_path / "p").glob("frame_*.npz")) == \
        ["frame_000000.npz", "frame_000001.npz"]


def test_density_out_writes_each_frames_density(tmp_path):
    import imageio.v3 as iio

    from lbganim.mandelbrot.source import zoom_frames as frames
    from lbganim.params import MandelbrotParams

    args = ["--resolution", "96x54", "--frames", "3", "--zoom", "1.05", "--size", "2.0",
            "--start-width", "0.05"]
    rc = main(["mandelbrot", "--density-out", str(tmp_path / "dens" / "%04d.png"), "-q", *args])
    assert rc == 0
    mp = MandelbrotParams(resolution="96x54", frames=3, zoom=1.05, start_width=0.05)
    for k, rho in frames(mp):
        img = iio.imread(tmp_path / "dens" / f"{k:04d}.png")
        assert img.shape == (54, 96) and img.dtype == np.uint8
        # black is full ink: grey = 1 - density, to the 8-bit step
        assert np.abs(img / 255.0 - (1.0 - rho)).max() <= 0.5 / 255 + 1e-6
        assert img.min() < 64 and img.max() > 192  # the set's ink and the paper both there
    assert not (tmp_path / "dens" / "0003.png").exists()


def test_density_out_must_be_a_png_sequence(capsys):
    assert main(["mandelbrot", "--density-out", "dens.mp4", "-q", "--frames", "2"]) == 2
    assert "PNG sequence" in capsys.readouterr().err


def test_a_single_png_holds_one_view_only(tmp_path, capsys):
    out = tmp_path / "f.png"
    rc = main(["mandelbrot", "--frames", "3", "--resolution", "32x18", "-o", str(out), "-q"])
    assert rc == 2 and not out.exists() and not any(tmp_path.iterdir())
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "a single PNG holds one frame" in err[0] and "3" in err[0]
    assert main(["mandelbrot", "--frames", "1", "--resolution", "32x18", "-o", str(out), "-q"]) == 0
    import imageio.v3 as iio

    assert iio.imread(out).shape[:2] == (18, 32)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.config.toml", "f.png"]
