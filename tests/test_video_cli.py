"""``lbganim video`` and ``lbganim metrics`` end to end, through :func:`lbganim.cli.main`.

Inputs are generated here: a small H.264 clip of a moving texture (96x64, 6 frames, 12 fps) and
PNG directories. Outputs are read back with imageio / numpy / the XML parser, never with the
code under test, and the points files are checked against the public contract (docs/formats.md).
"""
from __future__ import annotations

import json
import os
import xml.etree.ElementTree as ET

import cv2
import imageio.v3 as iio
import numpy as np
import pytest

from helpers import read_video, texture, write_png
from helpers import write_mp4 as _write_mp4
from lbganim.cli import main

W, H, N, FPS = 96, 64, 6, 12
SHIFT = (1.3, 0.6)  # px per frame
FAST = ["--size", "3", "-q"]  # ~450 dots per frame


# --------------------------------------------------------------------------------------------------
# generated inputs
# --------------------------------------------------------------------------------------------------

def moving_frames(n=N, w=W, h=H, shift=SHIFT):
    gx, gy = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    out = []
    for t in range(n):
        g = (texture(gx - t * shift[0], gy - t * shift[1]) * 255 + 0.5).astype(np.uint8)
        out.append(np.repeat(g[:, :, None], 3, axis=2))
    return out


def write_mp4(path, frames, fps=FPS, faststart=False):
    _write_mp4(path, frames, fps=fps, faststart=faststart, crf=10)


def run_cli(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def load(path):
    """A points file read with plain numpy (it is a public format)."""
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def points_files(d):
    return sorted(p for p in os.listdir(d) if p.startswith("frame_") and p.endswith(".npz"))


def leftovers(*dirs):
    """Temporary files of atomic writes (.name.XXXX.part.ext) anywhere below ``dirs``."""
    found = []
    for d in dirs:
        for root, _, files in os.walk(d):
            found += [os.path.join(root, f) for f in files if ".part" in f]
    return found


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    path = tmp_path_factory.mktemp("clip") / "clip.mp4"
    write_mp4(path, moving_frames())
    return path


@pytest.fixture(scope="module")
def render(clip, tmp_path_factory):
    """One full render of the clip to every output kind."""
    out = tmp_path_factory.mktemp("render")
    argv = ["video", clip, "-o", out / "v.mp4", "-o", out / "v.gif", "-o", out / "png" / "%06d.png",
            "-o", f"{out / 'dir'}/", "-o", out / "svg" / "{frame:06d}.svg", "--points-dir", out / "pts",
            *FAST]
    assert main([str(a) for a in argv]) == 0
    return out


# --------------------------------------------------------------------------------------------------
# outputs
# --------------------------------------------------------------------------------------------------

def test_points_files_follow_the_contract(render):
    names = points_files(render / "pts")
    assert names == [f"frame_{k:06d}.npz" for k in range(N)]
    prev = None
    for k, name in enumerate(names):
        d = load(render / "pts" / name)
        n = len(d["id"])
        assert 200 < n < 2000
        assert d["xy"].dtype == np.float64 and d["xy"].shape == (n, 2)
        assert d["diameter"].dtype == np.float64 and d["diameter"].shape == (n,)
        assert d["id"].dtype == np.int64 and d["id"].shape == (n,)
        assert len(np.unique(d["id"])) == n
        for key, value in (("width", W), ("height", H), ("frame", k)):
            assert d[key].shape == () and np.issubdtype(d[key].dtype, np.integer) and int(d[key]) == value
        assert np.all((d["xy"] >= 0) & (d["xy"] <= (W, H)))
        assert np.allclose(d["diameter"], 3.0)
        if prev is not None:  # coherent: most dots keep their id from frame to frame
            assert np.isin(prev, d["id"]).mean() > 0.9
        prev = d["id"]


def test_points_file_is_a_deflated_npz_that_numpy_reads_exactly(tmp_path):
    import zipfile

    from lbganim.io.points import save_points

    rng = np.random.default_rng(3)
    xy, d, ids = rng.random((500, 2)) * 40, np.full(500, 3.0), np.arange(500, dtype=np.int64) * 7
    extra = dict(mass_ratio=rng.random(500), reference=rng.random((9, 11)).astype(np.float32),
                 next_id=np.int64(4000))
    path = tmp_path / "frame_000004.npz"
    save_points(path, xy, d, ids, 40, 30, frame=4, **extra)
    with zipfile.ZipFile(path) as z:  # numpy's own layout: one NAME.npy member per array, deflated
        infos = z.infolist()
    names = ["xy", "diameter", "id", "width", "height", "frame", "mass_ratio", "reference", "next_id"]
    assert [i.filename for i in infos] == [f"{n}.npy" for n in names]
    assert all(i.compress_type == zipfile.ZIP_DEFLATED for i in infos)
    assert path.stat().st_size < 0.9 * sum(i.file_size for i in infos)  # stored would be > 1
    with np.load(path, allow_pickle=False) as z:
        for name, want in dict(xy=xy, diameter=d, id=ids, width=40, height=30, frame=4, **extra).items():
            got = z[name]
            assert got.dtype == np.asarray(want).dtype and np.array_equal(got, want), name


def test_video_gif_png_svg_outputs(render, clip):
    from lbganim.render import raster

    pts = [load(render / "pts" / f) for f in points_files(render / "pts")]
    src, src_fps = read_video(clip)
    frames, fps = read_video(render / "v.mp4")
    assert len(frames) == len(src) == N and fps == src_fps == FPS
    assert frames.shape[1:3] == (H, W)
    gif = iio.imread(render / "v.gif", index=None)
    assert gif.shape[0] == N and gif.shape[1:3] == (H, W)
    rasters = [raster(p["xy"], p["diameter"], W, H).astype(float) for p in pts]
    for k, p in enumerate(pts):
        img = rasters[k]
        # the PNG sequences hold exactly the rendering of frame k's points
        for path in (render / "png" / f"{k:06d}.png", render / "dir" / f"frame_{k:06d}.png"):
            png = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
            assert png is not None and png.shape[:2] == (H, W)
            png = png if png.ndim == 2 else png[..., 0]
            assert np.array_equal(png, img), path
        # the video's frame k shows frame k's dots (H.264 is lossy: closest, not equal)
        diffs = [np.abs(frames[k][..., 0].astype(float) - r).mean() for r in rasters]
        assert int(np.argmin(diffs)) == k and diffs[k] < 12, diffs
        gdiffs = [np.abs(np.asarray(gif[k], float).reshape(H, W, -1)[..., 0] - r).mean() for r in rasters]
        assert int(np.argmin(gdiffs)) == k and gdiffs[k] < 1, gdiffs
        # SVG: one circle per dot, in input pixels
        root = ET.parse(render / "svg" / f"{k:06d}.svg").getroot()
        assert root.get("viewBox").split() == ["0", "0", str(W), str(H)]
        circles = [e for e in root.iter() if e.tag.endswith("circle")]
        assert len(circles) == len(p["id"])
        cx = np.array(sorted(float(c.get("cx")) for c in circles))
        assert np.allclose(cx, np.sort(p["xy"][:, 0]), atol=1e-3)
    # the frames and the folder's run marker (.lbganim-run.toml)
    assert len(os.listdir(render / "png")) == N + 1 and len(os.listdir(render / "svg")) == N + 1
    assert not leftovers(render)


def test_a_video_alone_is_drawn_on_its_encoder_thread_to_the_same_file(clip, tmp_path, capsys):
    # with one video and no picture sequence its frames are drawn beside the stippling
    # (lbganim.video.pipeline.FrameWriter.later); a PNG sequence beside it draws them on
    # the frame loop's thread: the same H.264 bytes
    import lbganim.io.sinks as sinks

    drawn_later = []
    write_later = sinks.BackgroundSink.write_later

    def spy(self, make_frame):
        drawn_later.append(1)
        write_later(self, make_frame)

    sinks.BackgroundSink.write_later = spy
    try:
        alone, beside = tmp_path / "alone.mp4", tmp_path / "beside.mp4"
        assert run_cli(capsys, "video", clip, "-o", alone, *FAST)[0] == 0
        assert len(drawn_later) == N
        assert run_cli(capsys, "video", clip, "-o", beside, "-o", f"{tmp_path / 'png'}/", *FAST)[0] == 0
        assert len(drawn_later) == N
    finally:
        sinks.BackgroundSink.write_later = write_later
    assert alone.read_bytes() == beside.read_bytes()


def test_config_written_next_to_video_and_in_points_dir(render):
    from lbganim.params import read_toml

    beside, inside = render / "v.config.toml", render / "pts" / "config.toml"
    assert beside.read_text() == inside.read_text()
    cfg = read_toml(inside)
    assert cfg["stipple"]["size"] == 3.0
    assert cfg["animate"]["flow"] == "dis-fast"


def test_fps_override(clip, tmp_path, capsys):
    rc, _, err = run_cli(capsys, "video", clip, "-o", tmp_path / "f.mp4", "--fps", "5", "--frames", "2",
                         *FAST)
    assert rc == 0, err
    frames, fps = read_video(tmp_path / "f.mp4")
    assert len(frames) == 2 and fps == 5.0


def test_resize_halves(clip, tmp_path, capsys):
    rc, _, err = run_cli(capsys, "video", clip, "-o", tmp_path / "r.mp4", "--points-dir", tmp_path / "p",
                         "--resize", "0.5", "--frames", "2", *FAST)
    assert rc == 0, err
    d = load(tmp_path / "p" / "frame_000000.npz")
    assert (int(d["width"]), int(d["height"])) == (W // 2, H // 2)
    assert np.all(d["xy"] <= (W // 2, H // 2))
    frames, _ = read_video(tmp_path / "r.mp4")
    assert frames.shape == (2, H // 2, W // 2, 3)


BAR_W = 16


def bar_x(n):
    """Centre of the dark bar in file frame<n>.png."""
    return 20.0 + 5.0 * (n - 1)


@pytest.fixture
def bar_dir(tmp_path):
    """frame1.png ... frame12.png (written in scrambled order): a dark vertical bar moving right."""
    d = tmp_path / "bars"
    d.mkdir()
    for n in (7, 1, 12, 3, 10, 2, 5, 11, 4, 9, 6, 8):
        img = np.full((H, W), 255, np.uint8)
        x0 = int(bar_x(n) - BAR_W / 2)
        img[:, x0: x0 + BAR_W] = 25
        write_png(d / f"frame{n}.png", img)
    return d


def test_image_directory_natural_order_and_start_frames(bar_dir, tmp_path, capsys):
    # --start 7 --frames 4 selects frame8 ... frame11: across frame9 -> frame10, which a plain
    # string sort would put right after frame1
    rc, _, err = run_cli(capsys, "video", bar_dir, "--points-dir", tmp_path / "p", "--start", "7",
                         "--frames", "4", *FAST)
    assert rc == 0, err
    names = points_files(tmp_path / "p")
    assert len(names) == 4
    for k, name in enumerate(names):
        d = load(tmp_path / "p" / name)
        assert abs(np.median(d["xy"][:, 0]) - bar_x(8 + k)) < 2.0, (k, np.median(d["xy"][:, 0]))


# --------------------------------------------------------------------------------------------------
# interruption and resume
# --------------------------------------------------------------------------------------------------

def test_interrupt_then_resume_equals_uninterrupted(render, clip, tmp_path, capsys, monkeypatch):
    from lbganim.video.animate import Animator

    k = 3
    b = tmp_path / "B"
    argv = ["video", clip, "-o", b / "v.mp4", "-o", f"{b / 'png'}/", "--points-dir", b / "pts", *FAST]
    original, calls = Animator.frame, []

    def frame(self, *args, **kwargs):
        calls.append(1)
        if len(calls) > k:
            raise KeyboardInterrupt
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Animator, "frame", frame)
    rc, _, err = run_cli(capsys, *argv)
    assert rc == 130 and "interrupted" in err and "Traceback" not in err
    monkeypatch.undo()
    assert points_files(b / "pts") == [f"frame_{i:06d}.npz" for i in range(k)]
    assert sorted(os.listdir(b / "png")) == [".lbganim-run.toml"] + [f"frame_{i:06d}.png" for i in range(k)]
    assert not (b / "v.mp4").exists(), "an interrupted render must not leave a (corrupt) video"
    assert not leftovers(b)

    rc, out, err = run_cli(capsys, *argv, "--resume")
    assert rc == 0, err
    a_names, b_names = points_files(render / "pts"), points_files(b / "pts")
    assert a_names == b_names and len(b_names) == N
    for name in a_names:
        pa, pb = load(render / "pts" / name), load(b / "pts" / name)
        for key in ("xy", "diameter", "id"):
            assert np.array_equal(pa[key], pb[key]), (name, key)
    frames, fps = read_video(b / "v.mp4")
    assert len(frames) == N and fps == FPS
    assert len(os.listdir(b / "png")) == N + 1  # and the run marker
    assert not leftovers(b)


def test_print_summary_follows_redirected_stdout():
    """The render summary goes to the CURRENT sys.stdout.

    A default bound at import time would miss redirect_stdout and pytest's capsys.
    """
    import contextlib
    import io

    from lbganim.video.pipeline import RenderStats, print_summary

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        print_summary(RenderStats(frames=2, resumed=3, seconds=1.0, points=[10, 12]), [], None)
    assert "2 frames stippled" in buf.getvalue() and "3 resumed" in buf.getvalue()


# --------------------------------------------------------------------------------------------------
# bad input: exit status 2, one line on stderr, no traceback
# --------------------------------------------------------------------------------------------------

def assert_one_line_error(rc, err, *needles):
    assert rc == 2
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("lbganim video: error:"), err
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], err


def test_random_bytes_named_mp4(tmp_path, capsys):
    bad = tmp_path / "noise.mp4"
    bad.write_bytes(np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8).tobytes())
    rc, _, err = run_cli(capsys, "video", bad, "-o", tmp_path / "o.mp4", *FAST)
    assert_one_line_error(rc, err, "noise.mp4")
    assert not (tmp_path / "o.mp4").exists()


def test_empty_directory(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    rc, _, err = run_cli(capsys, "video", tmp_path / "empty", "-o", tmp_path / "o.mp4", *FAST)
    assert_one_line_error(rc, err, "empty")


def test_frames_of_different_sizes(tmp_path, capsys):
    d = tmp_path / "mixed"
    d.mkdir()
    write_png(d / "a1.png", np.full((H, W), 128, np.uint8))
    write_png(d / "a2.png", np.full((H, W), 128, np.uint8))
    write_png(d / "a3.png", np.full((H + 2, W), 128, np.uint8))
    rc, _, err = run_cli(capsys, "video", d, "-o", tmp_path / "o.mp4", *FAST)
    assert_one_line_error(rc, err, "a3.png")
    assert not (tmp_path / "o.mp4").exists()


def test_no_outputs(clip, capsys):
    rc, _, err = run_cli(capsys, "video", clip, *FAST)
    assert_one_line_error(rc, err)


def test_unknown_output_kind(clip, tmp_path, capsys):
    rc, _, err = run_cli(capsys, "video", clip, "-o", tmp_path / "o.txt", *FAST)
    assert_one_line_error(rc, err, "o.txt")
    assert not os.listdir(tmp_path)


def test_resume_without_points_dir(clip, tmp_path, capsys):
    rc, _, err = run_cli(capsys, "video", clip, "-o", tmp_path / "o.mp4", "--resume", *FAST)
    assert_one_line_error(rc, err, "--points-dir")
    assert not (tmp_path / "o.mp4").exists()


def test_unknown_flow_is_an_argparse_error(clip, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["video", str(clip), "-o", str(tmp_path / "o.mp4"), "--flow", "lucas-kanade"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice" in err.strip().splitlines()[-1] and "Traceback" not in err


def test_truncated_mp4_renders_what_it_has(tmp_path, capsys):
    rng = np.random.default_rng(1)
    n = 8
    frames = [rng.integers(0, 256, (H, W, 3), dtype=np.uint8) for _ in range(n)]  # big frames
    full = tmp_path / "full.mp4"
    write_mp4(full, frames, faststart=True)  # index first, so the cut file still opens
    cut = tmp_path / "cut.mp4"
    data = full.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.6)])
    rc, _, err = run_cli(capsys, "video", cut, "-o", tmp_path / "o.mp4", "--points-dir", tmp_path / "p",
                         *FAST)
    assert rc == 0, err
    got = len(points_files(tmp_path / "p"))
    assert 1 <= got < n
    warnings = [ln for ln in err.splitlines() if "warning" in ln]
    assert len(warnings) == 1 and "cut.mp4" in warnings[0] and f"{got} frames" in warnings[0], err
    assert "Traceback" not in err
    assert len(read_video(tmp_path / "o.mp4")[0]) == got


# --------------------------------------------------------------------------------------------------
# lbganim metrics
# --------------------------------------------------------------------------------------------------

def test_metrics_of_the_coherent_render(render, clip, tmp_path, capsys):
    rc, out, err = run_cli(capsys, "metrics", render / "pts", "--source", clip, "--json", tmp_path / "m.json")
    assert rc == 0, err
    lines = out.strip().splitlines()
    assert lines[0].split()[:3] == ["pair", "survival", "births"]
    assert len(lines) == 1 + (N - 1) + 1 and lines[-1].startswith("mean")
    data = json.loads((tmp_path / "m.json").read_text())
    s = data["summary"]
    assert len(data["pairs"]) == N - 1 and s["pairs"] == N - 1
    assert s["survival"] > 0.95 and s["survival_min"] > 0.9
    assert s["residual"] < 0.25  # re-estimated flow on a lossy clip: looser than the exact tests
    assert s["births"] < 0.1 and s["deaths"] < 0.1
    assert all(k in s for k in ("flicker_dot", "flicker_tone", "tone_error"))


def zoom_render(points_dir, s, n=6, fresh=False):
    """Points files of an analytic zoom (ZoomFlow, densities handed in) via render_animation."""
    from lbganim.video.animate import AnimateParams, Animator
    from lbganim.flow.analytic import ZoomFlow
    from lbganim.params import DensityParams, StippleParams
    from lbganim.video.pipeline import render_animation

    c = np.array([W / 2, H / 2])
    gx, gy = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    dp = DensityParams()

    def frames():
        for t in range(n):
            g = texture(c[0] + (gx - c[0]) / s ** t, c[1] + (gy - c[1]) / s ** t).astype(np.float32)
            yield t, g  # a grey picture: the animator takes its darkness by dp

    def animator():
        return Animator(StippleParams(size=3.0), dp, AnimateParams(), ZoomFlow(tuple(c), s, W, H))

    if not fresh:
        render_animation(frames(), animator(), [], fps=FPS, size=(W, H), points_dir=points_dir)
        return
    # the incoherent reference: every frame converged by a new animator, ids shifted apart
    from lbganim.io.points import save_points

    base = 0
    for t, g in frames():
        res = animator().frame(t, g).result
        save_points(points_dir / f"frame_{t:06d}.npz", res.xy, res.diameter, res.id + base, W, H, frame=t)
        base += res.next_id


def test_metrics_with_analytic_zoom(tmp_path, capsys):
    s = 1.04
    zoom_render(tmp_path / "z", s)
    rc, out, err = run_cli(capsys, "metrics", tmp_path / "z", "--zoom", s, "--json", tmp_path / "z.json")
    assert rc == 0, err
    assert len(out.strip().splitlines()) == 1 + 5 + 1
    z = json.loads((tmp_path / "z.json").read_text())["summary"]
    assert z["survival_min"] >= 0.95
    assert z["residual_median"] < 0.1
    assert 0.3 * (1 - 1 / s ** 2) < z["deaths"] < 2 * (1 - 1 / s ** 2)  # leave the picture
    # the same measure on a points dir of the same zoom stippled from scratch per frame
    fresh = tmp_path / "f"
    fresh.mkdir()
    zoom_render(fresh, s, fresh=True)
    rc, out, err = run_cli(capsys, "metrics", fresh, "--zoom", s, "--json", tmp_path / "f.json", "-q")
    assert rc == 0, err
    lines = out.strip().splitlines()  # quiet: the header and the summary only
    assert len(lines) == 2 and lines[0].startswith("pair") and lines[1].startswith("mean")
    f = json.loads((tmp_path / "f.json").read_text())["summary"]
    assert f["survival"] < 0.05 and z["survival"] - f["survival"] > 0.9


def test_metrics_without_survivors_is_quiet(tmp_path, capsys):
    """An incoherent points dir (no id survives) is a valid input: no RuntimeWarning
    from averaging a residual column that is NaN for every pair."""
    from lbganim.io.points import save_points

    rng = np.random.default_rng(0)
    for t in range(3):
        xy = rng.random((50, 2)) * (W, H)
        save_points(tmp_path / f"frame_{t:06d}.npz", xy, np.full(50, 3.0), np.arange(50) + 100 * t,
                    W, H, frame=t)
    rc, out, err = run_cli(capsys, "metrics", tmp_path, "--zoom", "1.02", "-q")
    assert rc == 0, err
    assert out.strip().splitlines()[-1].split()[:2] == ["mean", "0.0000"]


def test_atomic_writes_from_two_threads_keep_the_umask_and_the_file_modes(tmp_path):
    """Sinks write on their own threads beside the frame loop's files: atomic writes from
    several threads at once must leave the process umask as it was and give every file
    the usual mode (reading the umask sets it)."""
    import os
    import stat
    import threading

    from lbganim.io.atomic import write_bytes

    old = os.umask(0o027)
    try:
        def many(k):
            for j in range(300):
                write_bytes(tmp_path / f"t{k}_{j % 5}.bin", b"x")

        threads = [threading.Thread(target=many, args=(k,)) for k in range(6)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert os.umask(0o027) == 0o027
        modes = {stat.S_IMODE(p.stat().st_mode) for p in tmp_path.glob("t*.bin")}
        assert modes == {0o640}
        assert not list(tmp_path.glob(".*part*"))
    finally:
        os.umask(old)


def test_atomic_write_interrupted_right_after_creating_its_temporary_leaves_nothing(tmp_path, monkeypatch):
    """A stop (Ctrl-C) between creating the temporary file and writing it removes it."""
    import lbganim.io.atomic as A

    def stop(*_):
        raise KeyboardInterrupt

    monkeypatch.setattr(A.os, "chmod", stop)
    with pytest.raises(KeyboardInterrupt):
        A.write_bytes(tmp_path / "f.png", b"x")
    assert list(tmp_path.iterdir()) == []
