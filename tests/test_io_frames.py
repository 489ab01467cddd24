"""Frame sources (lbganim.io.frames) and raster sinks (lbganim.io.sinks).

All inputs are generated here, small (64×48, ~10 frames), each frame carrying its number in its
content (the grey level of the left half is 10 + 20·i) so order and selection can be checked even
through lossy H.264.
"""
from __future__ import annotations

import os
import subprocess
import threading

import imageio_ffmpeg
import numpy as np
import pytest
from PIL import Image

from helpers import write_mp4 as _write_mp4
from helpers import write_png
from lbganim.errors import LbganimError
from lbganim.io.frames import open_source, to_rgb_u8
from lbganim.io.sinks import BackgroundSink, FrameSink, GifSink, PngSequenceSink, VideoSink, open_sink

W, H = 64, 48
N = 10
FPS = 12


def pattern(i, w=W, h=H):
    """RGB uint8 (h, w, 3): left half grey 10 + 20·i, top-right red, bottom-right white."""
    f = np.full((h, w, 3), 255, np.uint8)
    f[:, : w // 2] = 10 + 20 * i
    f[: h // 2, w // 2:] = (255, 0, 0)
    return f


def level(frame):
    """Recover the frame number from the left half (robust to compression)."""
    h, w = frame.shape[:2]
    return int(round((frame[2:-2, 2: w // 2 - 2].astype(float).mean() - 10) / 20))


def write_mp4(path, frames, fps=FPS, faststart=False):
    _write_mp4(path, frames, fps=fps, faststart=faststart, crf=12)


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    path = tmp_path_factory.mktemp("video") / "clip.mp4"
    write_mp4(path, [pattern(i) for i in range(N)])
    return path


@pytest.fixture
def seq_dir(tmp_path):
    """frame1.png … frame12.png written in a scrambled order, plus files that must be ignored."""
    d = tmp_path / "seq"
    d.mkdir()
    order = [7, 1, 12, 3, 10, 2, 5, 11, 4, 9, 6, 8]
    for n in order:  # file frameN holds level N-1
        write_png(d / f"frame{n}.png", pattern(n - 1))
    (d / "notes.txt").write_text("not an image")
    write_png(d / ".frame_99.part.png", pattern(0))  # a stale hidden temp file
    return d


def levels(source):
    return [(index, level(frame)) for index, frame in source]


# --------------------------------------------------------------------------------------------------
# image sequences
# --------------------------------------------------------------------------------------------------

def test_directory_natural_sort_and_frames(seq_dir):
    src = open_source(seq_dir)
    assert src.n_frames == 12 and src.fps == 24.0 and src.size == (W, H)
    got = levels(src)
    assert got == [(i, i) for i in range(12)]  # frame2 before frame10, hidden/txt ignored
    for _, frame in open_source(seq_dir, frames=1):
        assert frame.dtype == np.uint8 and frame.shape == (H, W, 3) and frame.flags.c_contiguous
        assert frame.flags.writeable
        assert tuple(frame[2, W - 2]) == (255, 0, 0)  # RGB order, not BGR


def test_glob_natural_sort_start_frames(seq_dir):
    src = open_source(str(seq_dir / "frame*.png"), start=3, frames=4)
    assert src.n_frames == 4 and src.start == 3
    assert levels(src) == [(3, 3), (4, 4), (5, 5), (6, 6)]
    assert levels(open_source(str(seq_dir / "frame*.png"), start=10)) == [(10, 10), (11, 11)]


def test_single_image_is_one_frame(tmp_path):
    p = tmp_path / "one.png"
    write_png(p, pattern(4))
    src = open_source(p)
    assert src.n_frames == 1 and src.size == (W, H)
    assert levels(src) == [(0, 4)]
    with pytest.raises(LbganimError, match="one.png.*start=1"):
        open_source(p, start=1)


def test_fps_override(seq_dir):
    assert open_source(seq_dir, fps=30).fps == 30.0


def test_resize_scale_and_size(seq_dir):
    src = open_source(seq_dir, resize=0.5, frames=2)
    assert src.size == (32, 24) and src.source_size == (W, H)
    frames = [f for _, f in src]
    assert all(f.shape == (24, 32, 3) for f in frames) and [level(f) for f in frames] == [0, 1]
    src = open_source(seq_dir, resize=(100, 60), frames=1)
    (_, f), = list(src)
    assert src.size == (100, 60) and f.shape == (60, 100, 3) and level(f) == 0


def test_rgba_composited_over_white(tmp_path):
    rgba = np.zeros((H, W, 4), np.uint8)  # black everywhere
    rgba[:, :20, 3] = 0      # fully transparent -> white
    rgba[:, 20:40, 3] = 255  # opaque -> black
    rgba[:, 40:, 3] = 128    # half -> mid grey
    write_png(tmp_path / "a.png", rgba)
    (_, f), = list(open_source(tmp_path / "a.png"))
    assert (f[:, :20] == 255).all() and (f[:, 20:40] == 0).all()
    assert np.all(np.abs(f[:, 40:].astype(int) - 127) <= 1)


def test_16bit_png_scaled_to_8bit(tmp_path):
    grey = np.zeros((H, W), np.uint16)
    grey[:, 10:20] = 257 * 100
    grey[:, 20:] = 65535
    write_png(tmp_path / "g16.png", grey)
    (_, f), = list(open_source(tmp_path / "g16.png"))
    assert f.dtype == np.uint8 and f.shape == (H, W, 3)
    assert (f[:, :10] == 0).all() and (f[:, 10:20] == 100).all() and (f[:, 20:] == 255).all()
    rgb16 = np.zeros((H, W, 3), np.uint16)
    rgb16[..., 0] = 65535
    rgb16[..., 2] = 257 * 50
    write_png(tmp_path / "c16.png", rgb16)
    (_, f), = list(open_source(tmp_path / "c16.png"))
    assert tuple(f[0, 0]) == (255, 0, 50)


def test_to_rgb_u8_conversions():
    flt = np.array([[0.0, 0.5, 1.0, 2.0, -1.0]], np.float32)
    assert to_rgb_u8(flt)[..., 0].tolist() == [[0, 128, 255, 255, 0]]
    for bad in (np.nan, np.inf):  # as `lbganim image` refuses them
        with pytest.raises(LbganimError, match="NaN or infinite"):
            to_rgb_u8(np.array([[0.5, bad]], np.float32))
    ga = np.array([[[0, 0], [0, 255], [255, 0]]], np.uint8)  # grey + alpha
    assert to_rgb_u8(ga)[..., 1].tolist() == [[255, 0, 255]]
    assert to_rgb_u8(np.array([[True, False]]))[..., 2].tolist() == [[255, 0]]
    rgb = np.ascontiguousarray(pattern(1))
    assert to_rgb_u8(rgb) is rgb  # no copy on the fast path
    with pytest.raises(LbganimError):
        to_rgb_u8(np.zeros((4, 4, 5), np.uint8))


# --------------------------------------------------------------------------------------------------
# videos
# --------------------------------------------------------------------------------------------------

def test_video_fps_count_order_and_colour(video):
    src = open_source(video)
    assert src.fps == pytest.approx(FPS) and src.n_frames == N and src.size == (W, H)
    frames = list(src)
    assert [i for i, _ in frames] == list(range(N))
    assert [level(f) for _, f in frames] == list(range(N))
    f = frames[0][1]
    assert f.dtype == np.uint8 and f.shape == (H, W, 3) and f.flags.c_contiguous and f.flags.writeable
    r, g, b = f[4:H // 2 - 4, W // 2 + 4:-4].reshape(-1, 3).mean(axis=0)
    assert r > 200 and g < 60 and b < 60  # RGB order
    assert not src.truncated and src.warning is None
    assert len(list(src)) == N  # a source can be iterated again


def test_video_start_frames_resize(video):
    src = open_source(video, start=4, frames=3, resize=0.5)
    assert src.n_frames == 3 and src.size == (32, 24)
    got = list(src)
    assert [(i, level(f)) for i, f in got] == [(4, 4), (5, 5), (6, 6)]
    assert all(f.shape == (24, 32, 3) for _, f in got)
    assert [i for i, _ in open_source(video, start=7)] == [7, 8, 9]


def test_video_start_beyond_end(video):
    with pytest.raises(LbganimError, match=r"clip\.mp4.*start=10.*beyond"):
        open_source(video, start=10)


def test_truncated_video_yields_frames_and_flags(tmp_path):
    rng = np.random.default_rng(1)
    frames = [rng.integers(0, 256, (H, W, 3), dtype=np.uint8) for _ in range(N)]  # big P-frames
    full = tmp_path / "full.mp4"
    write_mp4(full, frames, faststart=True)  # index first, so the cut file still opens
    cut = tmp_path / "cut.mp4"
    data = full.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.6)])
    src = open_source(cut)
    got = list(src)
    assert 1 <= len(got) < N
    assert src.truncated and "cut.mp4" in src.warning and "\n" not in src.warning
    assert src.n_frames == len(got)  # the exact count after the pass
    complete = open_source(full)
    assert len(list(complete)) == N and not complete.truncated


def test_truncated_gif_yields_frames_and_flags(tmp_path):
    rng = np.random.default_rng(2)
    full = tmp_path / "full.gif"
    with GifSink(full, fps=10) as sink:
        for _ in range(N):
            sink.write(rng.integers(0, 256, (H, W), dtype=np.uint8))
    cut = tmp_path / "cut.gif"
    data = full.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.6)])
    src = open_source(cut)
    got = list(src)
    assert 1 <= len(got) < N and src.truncated and "cut.gif" in src.warning
    assert len(list(open_source(full))) == N


def test_gif_source_transparency_over_white(tmp_path):
    frames = []
    for i in range(3):
        im = Image.new("P", (W, H), 0)
        im.putpalette([0, 0, 0, 40 * i, 40 * i, 40 * i] + [0] * 762)
        im.paste(1, (0, 0, W // 2, H))
        frames.append(im)
    p = tmp_path / "t.gif"
    frames[0].save(p, save_all=True, append_images=frames[1:], duration=100, loop=0, transparency=0,
                   disposal=2)
    src = open_source(p)
    assert src.n_frames == 3 and src.fps == pytest.approx(10.0)
    got = [f for _, f in src]
    assert all((f[:, W // 2:] == 255).all() for f in got)  # transparent -> white
    assert [int(f[0, 0, 0]) for f in got] == [0, 40, 80]


# --------------------------------------------------------------------------------------------------
# source errors: LbganimError, one line, naming the path
# --------------------------------------------------------------------------------------------------

def _zero_frame_mp4(path):
    cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-v", "error", "-y", "-f", "rawvideo",
           "-pix_fmt", "rgb24", "-s", f"{W}x{H}", "-r", "12", "-i", "-", "-c:v", "libx264", str(path)]
    subprocess.run(cmd, input=b"", check=True, capture_output=True)


def _source_error_cases(tmp_path):
    d = tmp_path
    (d / "empty").mkdir()
    (d / "empty" / "readme.txt").write_text("x")
    (d / "text.png").write_text("this is not a png")
    (d / "noise.mp4").write_bytes(np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8).tobytes())
    _zero_frame_mp4(d / "zero.mp4")
    (d / "mixed").mkdir()
    for n in (1, 2, 4):
        write_png(d / "mixed" / f"frame{n}.png", pattern(n))
    write_png(d / "mixed" / "frame3.png", pattern(3, w=W + 2))
    (d / "data.xyz").write_bytes(b"123")
    return {
        "missing": (d / "nope.mp4", {}, "nope.mp4"),
        "missing_dir": (d / "nodir", {}, "nodir"),
        "empty_dir": (d / "empty", {}, "empty"),
        "glob_nothing": (str(d / "empty" / "*.png"), {}, "*.png"),
        "text_png": (d / "text.png", {}, "text.png"),
        "noise_mp4": (d / "noise.mp4", {}, "noise.mp4"),
        "zero_frames": (d / "zero.mp4", {}, "zero.mp4"),
        "mixed_sizes": (d / "mixed", {}, "frame3.png"),
        "start_beyond_dir": (d / "mixed", {"start": 4}, "start=4"),
        "unsupported": (d / "data.xyz", {}, "data.xyz"),
        "bad_start": (d / "mixed", {"start": -1}, "start"),
        "bad_frames": (d / "mixed", {"frames": 0}, "frames"),
    }


@pytest.mark.parametrize("case", ["missing", "missing_dir", "empty_dir", "glob_nothing", "text_png",
                                  "noise_mp4", "zero_frames", "mixed_sizes", "start_beyond_dir",
                                  "unsupported", "bad_start", "bad_frames"])
def test_source_errors(tmp_path, case):
    spec, kwargs, needle = _source_error_cases(tmp_path)[case]
    with pytest.raises(LbganimError) as info:
        src = open_source(spec, **kwargs)
        list(src)
    msg = str(info.value)
    assert needle in msg and "\n" not in msg
    assert os.path.basename(str(spec)) in msg or str(spec) in msg


@pytest.mark.parametrize("resize", [0, -1, 4.5, float("nan"), (0, 10), (10.5, 3), (10,), "x", True])
def test_bad_resize(seq_dir, resize):
    with pytest.raises(LbganimError, match="resize") as info:
        open_source(seq_dir, resize=resize)
    assert str(seq_dir) in str(info.value)


# --------------------------------------------------------------------------------------------------
# MP4 sink
# --------------------------------------------------------------------------------------------------

def test_mp4_sink_roundtrip_even_padding_h264(tmp_path):
    w, h = W + 1, H - 1  # odd sides: padded with white to 66x48, never rescaled
    frames = [pattern(i, w, h) for i in range(N)]
    for f in frames:
        f[:, -1] = 0  # a black last column: the pad column beside it must still be white
    out = tmp_path / "out.mp4"
    with open_sink(out, fps=FPS, size=(w, h)) as sink:
        assert isinstance(sink, VideoSink)
        for f in frames:
            sink.write(f)
    assert sink.frames_written == N
    assert sorted(os.listdir(tmp_path)) == ["out.mp4"]  # no temporary file left
    src = open_source(out)
    assert src.size == (w + 1, h + 1) and src.fps == pytest.approx(FPS)
    got = [f for _, f in src]
    assert len(got) == N
    for f, ref in zip(got, frames):
        diff = np.abs(f[:h, : w - 2].astype(int) - ref[:, : w - 2].astype(int))
        assert diff.mean() < 4 and np.percentile(diff, 99) < 40
        assert f[2:-4, -1].mean() > 200 and f[-1, 2:-2].mean() > 200  # white padding
    assert src.codec == "h264" and src.pix_fmt.startswith("yuv420p")
    meta = next(imageio_ffmpeg.read_frames(str(out)))  # independent check of the stream
    assert meta["codec"] == "h264" and meta["pix_fmt"].startswith("yuv420p") and meta["size"] == (66, 48)
    assert imageio_ffmpeg.count_frames_and_secs(str(out))[0] == N
    data = out.read_bytes()
    assert 0 <= data.find(b"moov") < data.find(b"mdat")  # +faststart: index before the data


def test_mp4_sink_grey_frames_and_checks(tmp_path):
    out = tmp_path / "grey.mp4"
    with open_sink(out, fps=24, crf=23, preset="ultrafast") as sink:
        for i in range(3):
            sink.write(np.full((H, W), 40 * i, np.uint8))
        with pytest.raises(LbganimError, match="grey.mp4.*expected 64x48"):
            sink.write(np.zeros((H, W + 2), np.uint8))
        with pytest.raises(LbganimError, match="uint8"):
            sink.write(np.zeros((H, W), np.float32))
    got = [f for _, f in open_source(out)]
    # 8-bit limited-range Y (16..235) cannot hold every grey level: allow 2 levels
    assert np.allclose([f.mean() for f in got], [0, 40, 80], atol=2)
    with pytest.raises(LbganimError, match="none.mp4.*no frames"):
        with open_sink(tmp_path / "none.mp4", fps=24):
            pass
    assert not (tmp_path / "none.mp4").exists()


def test_mp4_sink_exception_leaves_no_file(tmp_path):
    out = tmp_path / "keep.mp4"
    out.write_bytes(b"previous render")
    with pytest.raises(RuntimeError, match="boom"):
        with open_sink(out, fps=FPS) as sink:
            for i in range(3):
                sink.write(pattern(i))
            raise RuntimeError("boom")
    assert out.read_bytes() == b"previous render"  # untouched
    assert sorted(os.listdir(tmp_path)) == ["keep.mp4"]  # temporary file removed
    with pytest.raises(RuntimeError):
        with open_sink(tmp_path / "new.mp4", fps=FPS) as sink:
            sink.write(pattern(0))
            raise RuntimeError("interrupted")
    assert sorted(os.listdir(tmp_path)) == ["keep.mp4"]


def test_mp4_sink_ffmpeg_failure_is_reported(tmp_path):
    with pytest.raises(LbganimError, match="bad.mp4.*ffmpeg"):
        with open_sink(tmp_path / "bad.mp4", fps=FPS, preset="no-such-preset") as sink:
            for i in range(N):
                sink.write(pattern(i))
    assert os.listdir(tmp_path) == []


# --------------------------------------------------------------------------------------------------
# GIF and PNG sequence sinks, open_sink dispatch
# --------------------------------------------------------------------------------------------------

def test_gif_roundtrip_count_duration_loop(tmp_path):
    frames = [np.full((H, W), 20 * i, np.uint8) for i in range(6)]
    frames[2][:10, :10] = 255
    out = tmp_path / "a.gif"
    with open_sink(out, fps=20) as sink:
        assert isinstance(sink, GifSink)
        for f in frames:
            sink.write(f)
    assert sorted(os.listdir(tmp_path)) == ["a.gif"]
    with Image.open(out) as im:
        assert im.n_frames == 6 and im.info["loop"] == 0
        durations = []
        for k in range(6):
            im.seek(k)
            durations.append(im.info["duration"])
    assert durations == [50] * 6
    src = open_source(out)
    assert src.fps == pytest.approx(20.0) and src.n_frames == 6
    got = [f for _, f in src]
    assert all(np.array_equal(g[..., 0], f) for g, f in zip(got, frames))  # grey palette: lossless
    # 12 fps is not a whole number of centiseconds: delays alternate, total time stays right
    ms = GifSink(tmp_path / "b.gif", fps=12).durations_ms(12)
    assert set(ms) <= {80, 90} and sum(ms) == 1000


def test_gif_rgb_frames(tmp_path):
    out = tmp_path / "c.gif"
    with open_sink(out, fps=10) as sink:
        for i in range(3):
            sink.write(pattern(i))
    got = [f for _, f in open_source(out)]
    assert [level(f) for f in got] == [0, 1, 2]
    assert np.abs(got[0][2, W - 2].astype(int) - (255, 0, 0)).max() < 10


def test_png_sequence_names_resume_and_roundtrip(tmp_path):
    d = tmp_path / "pngs"
    with open_sink(d, fps=FPS) as sink:
        assert isinstance(sink, PngSequenceSink)
        for i in range(3):
            sink.write(pattern(i))
    assert sorted(os.listdir(d)) == ["frame_000000.png", "frame_000001.png", "frame_000002.png"]
    with PngSequenceSink(d, start_index=3) as sink:  # resumed render continues the numbering
        sink.write(pattern(3))
        sink.write(pattern(4)[..., 0])  # grey frame -> grey PNG
    assert sorted(os.listdir(d))[-2:] == ["frame_000003.png", "frame_000004.png"]
    got = list(open_source(d))
    assert [i for i, _ in got] == [0, 1, 2, 3, 4]
    assert all(np.array_equal(f, pattern(i)) for i, f in got[:4])  # PNG is lossless
    assert np.array_equal(got[4][1][..., 1], pattern(4)[..., 0])


def test_png_sequence_patterns(tmp_path):
    with open_sink(str(tmp_path / "p" / "f_%04d.png"), fps=1, start_index=7) as sink:
        sink.write(pattern(0))
    assert os.listdir(tmp_path / "p") == ["f_0007.png"]
    with open_sink(str(tmp_path / "q" / "img{frame}.png"), fps=1) as sink:
        for i in range(11):
            sink.write(pattern(i % 12))
    assert "img10.png" in os.listdir(tmp_path / "q")
    assert [level(f) for _, f in open_source(tmp_path / "q")] == list(range(11))  # natural order


def test_png_sequence_interrupt_keeps_finished_frames(tmp_path):
    d = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        with open_sink(d, fps=FPS) as sink:
            for i in range(3):
                sink.write(pattern(i))
            raise KeyboardInterrupt
    assert sorted(os.listdir(d)) == ["frame_000000.png", "frame_000001.png", "frame_000002.png"]
    assert [level(f) for _, f in open_source(d)] == [0, 1, 2]


def test_open_sink_errors(tmp_path):
    with pytest.raises(LbganimError) as info:
        open_sink(tmp_path / "out.xyz", fps=24)
    msg = str(info.value)
    assert "out.xyz" in msg and ".xyz" in msg and ".mp4" in msg and ".gif" in msg and "PNG" in msg
    with pytest.raises(LbganimError, match="unknown option.*quality"):
        open_sink(tmp_path / "out.mp4", fps=24, quality=5)
    with pytest.raises(LbganimError, match="fps"):
        open_sink(tmp_path / "out.mp4", fps=0)
    with pytest.raises(LbganimError, match="crf"):
        open_sink(tmp_path / "out.mp4", fps=24, crf=99)


# --------------------------------------------------------------------------------------------------
# BackgroundSink
# --------------------------------------------------------------------------------------------------

class RecordingSink(FrameSink):
    def __init__(self, fail_at=None):
        super().__init__("memory")
        self.frames, self.fail_at, self.aborted, self.thread_names = [], fail_at, False, set()

    def write(self, frame):
        self.thread_names.add(threading.current_thread().name)
        if self.fail_at is not None and len(self.frames) == self.fail_at:
            raise OSError("disk full")
        self.frames.append(frame)
        self.frames_written += 1

    def close(self):
        self.closed = True

    def abort(self):
        self.aborted = True
        self.closed = True


def test_background_sink_writes_everything_in_order():
    inner = RecordingSink()
    buf = np.zeros((H, W), np.uint8)
    with BackgroundSink(inner, maxsize=2) as sink:
        for i in range(20):
            buf[:] = i  # the caller reuses its buffer: frames must have been copied
            sink.write(buf)
    assert not sink._thread.is_alive() and inner.closed and not inner.aborted
    assert [int(f[0, 0]) for f in inner.frames] == list(range(20))
    assert threading.current_thread().name not in inner.thread_names  # written on the worker


def test_background_sink_propagates_worker_exception():
    inner = RecordingSink(fail_at=3)
    sink = BackgroundSink(inner, maxsize=2)
    with pytest.raises(OSError, match="disk full"):
        for i in range(50):
            sink.write(np.full((H, W), i, np.uint8))
    with pytest.raises(OSError, match="disk full"):
        sink.close()
    assert not sink._thread.is_alive() and inner.aborted and len(inner.frames) == 3
    # ... and when the failure only shows at close
    inner = RecordingSink(fail_at=1)
    sink = BackgroundSink(inner)
    sink.write(np.zeros((H, W), np.uint8))
    sink.write(np.zeros((H, W), np.uint8))
    with pytest.raises(OSError, match="disk full"):
        sink.close()


def test_background_sink_draws_later_frames_on_its_worker():
    inner = RecordingSink(fail_at=4)
    drawn_on = set()

    def make(i):
        drawn_on.add(threading.current_thread().name)
        return np.full((H, W), i, np.uint8)

    sink = BackgroundSink(inner, maxsize=2)
    for i in range(3):
        sink.write_later(lambda i=i: make(i))
    sink.write(np.full((H, W), 3, np.uint8))  # plain frames keep their place among them
    sink.close()
    assert [int(f[0, 0]) for f in inner.frames] == [0, 1, 2, 3]
    assert threading.current_thread().name not in drawn_on | inner.thread_names
    # a failing writer reaches the caller as with plain frames
    sink = BackgroundSink(RecordingSink(fail_at=1))
    with pytest.raises(OSError, match="disk full"):
        for i in range(50):
            sink.write_later(lambda i=i: make(i))
        sink.close()


def test_background_sink_with_mp4(tmp_path):
    out = tmp_path / "bg.mp4"
    with BackgroundSink(open_sink(out, fps=FPS)) as sink:
        for i in range(N):
            sink.write(pattern(i))
    assert [level(f) for _, f in open_source(out)] == list(range(N))
    with pytest.raises(RuntimeError):
        with BackgroundSink(open_sink(tmp_path / "gone.mp4", fps=FPS)) as sink:
            sink.write(pattern(0))
            raise RuntimeError("stop")
    assert sorted(os.listdir(tmp_path)) == ["bg.mp4"]


def test_one_pattern_parser_for_the_cli_and_the_sink(tmp_path):
    """The video command's sequence outputs and open_sink name frames alike."""
    from lbganim.io.patterns import FramePattern
    from lbganim.video.pipeline import parse_outputs

    for pattern, name7 in (("a/f_%06d.png", "f_000007.png"), ("a/{frame:04d}.png", "0007.png"),
                           ("a/100%%_%d.png", "100%_7.png"), ("a/x{y}_%03d.png", "x{y}_007.png"),
                           ("a/", "frame_000007.png")):
        text = str(tmp_path / pattern) + ("/" if pattern.endswith("/") else "")
        (out,) = parse_outputs([text])
        assert out.frame_path(7) == tmp_path / "a" / name7
        sink = open_sink(text, fps=10)
        assert sink.path_for(7) == tmp_path / "a" / name7
        assert FramePattern.parse(text).path(7) == tmp_path / "a" / name7
    for bad in ("%d/x_%d.png", "x_%d_%d.png", "x_{frame:q}.png"):
        with pytest.raises(LbganimError):
            parse_outputs([str(tmp_path / bad)])
        with pytest.raises(LbganimError):
            open_sink(str(tmp_path / bad), fps=10)
