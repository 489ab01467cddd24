"""Broken and unusual input: one-line errors (exit 2) before any work, no lost or corrupt
file, and valid-but-odd input (names, signals) handled correctly."""
from __future__ import annotations

import os
import resource
import signal
import struct
import subprocess
import sys
import time
import tomllib
import xml.etree.ElementTree as ET
import zlib

import numpy as np
import pytest

from helpers import one_line, write_mp4, write_png
from helpers import run_cli as run
from lbganim.io.points import load_points, save_points

FAST = ["--size", "3", "-q"]


def grey(h=48, w=64):
    yy, xx = np.mgrid[0:h, 0:w]
    return np.clip(60 + 150 * xx / (w - 1) + 30 * np.sin(yy / 5.0), 0, 255).astype(np.uint8)


@pytest.fixture
def png(tmp_path):
    p = tmp_path / "in.png"
    write_png(p, grey())
    return p


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    p = tmp_path_factory.mktemp("clip") / "v.mp4"
    write_mp4(p, [np.repeat(np.roll(grey(), 2 * k, axis=1)[:, :, None], 3, axis=2) for k in range(6)])
    return p


def no_part_files(*dirs):
    for d in dirs:
        left = [str(p) for p in d.rglob(".*part*")]
        assert not left, left


# ---------------------------------------------------------------------------------------
# 1. outputs that are inputs
# ---------------------------------------------------------------------------------------
def test_image_output_is_its_input(capsys, png):
    before = png.read_bytes()
    rc, err = run(capsys, "image", png, "-o", png, *FAST)
    assert rc == 2
    one_line(err, "would overwrite the input")
    assert png.read_bytes() == before
    # the same file by another path and by a hard link
    link = png.parent / "link.png"
    os.link(png, link)
    for other in (png.parent / "." / "in.png", link):
        rc, err = run(capsys, "image", png, "-o", other, *FAST)
        assert rc == 2 and "would overwrite" in err
    assert png.read_bytes() == before


def test_sidecar_is_the_config_being_read(capsys, png, tmp_path):
    cfg = tmp_path / "out.config.toml"
    cfg.write_text("# my notes\n[stipple]\nsize = 5.0\n")
    rc, err = run(capsys, "image", png, "-o", tmp_path / "out.png", "--config", cfg, "-q")
    assert rc == 2
    one_line(err, "would overwrite the input", "out.config.toml")
    assert cfg.read_text().startswith("# my notes")


def test_output_is_the_size_map(capsys, png, tmp_path):
    smap = tmp_path / "map.png"
    write_png(smap, grey())
    before = smap.read_bytes()
    rc, err = run(capsys, "image", png, "-o", smap, "--size-model", "map", "--size-map", smap, "-q")
    assert rc == 2 and "would overwrite" in err and smap.read_bytes() == before


def test_video_output_is_its_input(capsys, clip):
    before = clip.read_bytes()
    rc, err = run(capsys, "video", clip, "-o", clip, "--frames", "3", *FAST)
    assert rc == 2
    one_line(err, "would overwrite the input")
    assert clip.read_bytes() == before


def test_sequence_pattern_over_its_input_frames(capsys, tmp_path):
    seq = tmp_path / "seq"
    seq.mkdir()
    for k in range(4):
        write_png(seq / f"f{k}.png", grey())
    before = {p.name: p.read_bytes() for p in seq.iterdir()}
    rc, err = run(capsys, "video", f"{seq}/*.png", "-o", f"{seq}/f%d.png", *FAST)
    assert rc == 2
    one_line(err, "would overwrite the input", "f0.png")
    assert {p.name: p.read_bytes() for p in seq.iterdir()} == before


def test_metrics_json_over_a_points_file(capsys, tmp_path):
    pdir = tmp_path / "pts"
    for k in range(3):
        save_points(pdir / f"frame_{k:06d}.npz", [[5.0, 5.0]], [2.0], [0], 20, 20, frame=k)
    target = pdir / "frame_000001.npz"
    before = target.read_bytes()
    rc, err = run(capsys, "metrics", pdir, "--zoom", "1.01", "--json", target)
    assert rc == 2
    one_line(err, "would overwrite the input")
    assert target.read_bytes() == before


# ---------------------------------------------------------------------------------------
# 5. the size map in animations
# ---------------------------------------------------------------------------------------
def test_size_map_in_video_and_mandelbrot(capsys, clip, tmp_path):
    smap = tmp_path / "map.png"
    m = np.zeros((48, 64), np.uint8)
    m[:, 32:] = 255  # small dots on the left, large on the right
    write_png(smap, m)
    rc, err = run(capsys, "video", clip, "--points-dir", tmp_path / "v", "--frames", "2", "-q",
                  "--size-model", "map", "--size-map", smap, "--size-min", "2", "--size-max", "4")
    assert rc == 0, err
    p = load_points(tmp_path / "v" / "frame_000001.npz")
    left, right = p["diameter"][p["xy"][:, 0] < 28], p["diameter"][p["xy"][:, 0] > 36]
    assert left.max() < right.min()
    rc, err = run(capsys, "mandelbrot", "--points-dir", tmp_path / "z", "--frames", "2", "-q",
                  "--resolution", "64x48", "--size-model", "map", "--size-map", smap,
                  "--size-min", "1.5", "--size-max", "3")
    assert rc == 0, err
    p = load_points(tmp_path / "z" / "frame_000000.npz")
    assert p["diameter"][p["xy"][:, 0] < 28].max() < p["diameter"][p["xy"][:, 0] > 36].min()


# ---------------------------------------------------------------------------------------
# 6. memory, estimated from the header before decoding
# ---------------------------------------------------------------------------------------
def png_header_only(path, w, h):
    """A PNG whose header says w x h but whose data is tiny (decoding it would fail)."""
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr)
                     + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b""))


@pytest.mark.parametrize("command", ["image", "video"])
def test_memory_refused_from_the_header(tmp_path, command):
    """13000² under a 3 GiB address-space limit: refused before decoding, in one line."""
    big = tmp_path / "big.png"
    png_header_only(big, 13000, 13000)
    limit = 3 * 2**30
    r = subprocess.run([sys.executable, "-m", "lbganim", command, str(big), "-o",
                        str(tmp_path / ("o.png" if command == "image" else "o.gif")), "-q"],
                       preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_AS, (limit, limit)),
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    one_line(r.stderr, "13000x13000", "memory")


# ---------------------------------------------------------------------------------------
# 7. metrics on inconsistent points directories
# ---------------------------------------------------------------------------------------
def test_metrics_frame_sizes_differ(capsys, tmp_path):
    pdir = tmp_path / "pts"
    for k, w in enumerate((20, 20, 30)):
        save_points(pdir / f"frame_{k:06d}.npz", [[5.0, 5.0]], [2.0], [0], w, 20, frame=k)
    for extra in (["--zoom", "1.01"], ["--source", tmp_path]):
        rc, err = run(capsys, "metrics", pdir, *extra)
        assert rc == 2
        one_line(err, "frame_000002.npz", "different renders")


def test_metrics_missing_frame_in_the_middle(capsys, tmp_path):
    pdir = tmp_path / "pts"
    for k in (0, 1, 5):
        save_points(pdir / f"frame_{k:06d}.npz", [[5.0, 5.0]], [2.0], [0], 20, 20, frame=k)
    rc, err = run(capsys, "metrics", pdir, "--zoom", "1.01")
    assert rc == 2
    one_line(err, "no frame 2")


# ---------------------------------------------------------------------------------------
# 8. unbounded runs
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("args", [["--size", "0.1"], ["--points", "1000000"],
                                  ["--initial-points", "10000000"]])
def test_unbounded_image_runs_refused(capsys, tmp_path, args):
    img = tmp_path / "in.png"
    write_png(img, np.full((128, 128), 128, np.uint8))
    t = time.perf_counter()
    rc, err = run(capsys, "image", img, "-o", tmp_path / "o.png", "-q", *args)
    assert rc == 2 and time.perf_counter() - t < 30  # refused, not run for minutes
    one_line(err, args[0])
    assert not (tmp_path / "o.png").exists()


def test_points_on_a_one_pixel_image(capsys, tmp_path):
    img = tmp_path / "dot.png"
    write_png(img, np.zeros((1, 1), np.uint8))
    rc, err = run(capsys, "image", img, "-o", tmp_path / "o.npz", "--points", "1000", "-q")
    assert rc == 2
    one_line(err, "--points 1000", "1x1", "at most 2")


def test_unbounded_animation_dots_refused(capsys, clip, tmp_path):
    rc, err = run(capsys, "video", clip, "-o", tmp_path / "o.gif", "--size", "0.1", "-q")
    assert rc == 2
    one_line(err, "--size 0.1")
    rc, err = run(capsys, "mandelbrot", "-o", tmp_path / "z.gif", "--size", "0.1", "-q",
                  "--resolution", "64x48", "--frames", "2")
    assert rc == 2
    one_line(err, "--size 0.1")


def test_analyze_runs_bounded(capsys, tmp_path):
    rc, err = run(capsys, "analyze", "-o", tmp_path / "r", "--runs", "99999999999", "-q")
    assert rc == 2
    one_line(err, "--runs")


# ---------------------------------------------------------------------------------------
# 9. resume
# ---------------------------------------------------------------------------------------
def test_resume_needs_the_saved_config(capsys, clip, tmp_path):
    pdir = tmp_path / "pts"
    rc, err = run(capsys, "video", clip, "--points-dir", pdir, "--frames", "2", *FAST)
    assert rc == 0, err
    (pdir / "config.toml").unlink()
    rc, err = run(capsys, "video", clip, "--points-dir", pdir, "--frames", "3", "--resume", *FAST)
    assert rc == 2
    one_line(err, "no config.toml")
    rc, err = run(capsys, "video", clip, "--points-dir", tmp_path / "b", "--frames", "2", *FAST)
    rc, err = run(capsys, "video", clip, "--points-dir", tmp_path / "b", "--frames", "2", "--resume",
                  "--size", "4", "-q")
    assert rc == 2
    one_line(err, "parameters differ")


def test_resume_removes_a_killed_runs_temp_files(capsys, clip, tmp_path):
    pdir, seq = tmp_path / "pts", tmp_path / "png"
    argv = ["video", clip, "--points-dir", pdir, "-o", f"{seq}/%04d.png", "--frames", "3", *FAST]
    rc, err = run(capsys, *argv)
    assert rc == 0, err
    (pdir / "frame_000002.npz").unlink()  # as if killed while writing frame 2
    (pdir / ".frame_000002.x1y2.part.npz").write_bytes(b"half")
    (seq / ".0002.abcd.part.png").write_bytes(b"half")
    # another writer's work in the same folders (a parallel render's other shot) is not touched
    others = [pdir / ".frame_000007.z9z9.part.npz", seq / ".0007.efgh.part.png",
              pdir / ".shot_000007.ijkl.part.mp4"]
    for p in others:
        p.write_bytes(b"in progress")
    rc, err = run(capsys, *argv, "--resume")
    assert rc == 0, err
    assert all(p.exists() for p in others)
    for p in others:
        p.unlink()
    no_part_files(tmp_path)
    assert (pdir / "frame_000002.npz").exists()


# ---------------------------------------------------------------------------------------
# signals: one line, 128 + signal, nothing half-written left
# ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def long_sequence(tmp_path_factory):
    src = tmp_path_factory.mktemp("long")
    for k in range(200):
        write_png(src / f"f{k:03d}.png", np.roll(grey(), k, axis=1))
    return src


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_stop_signals(tmp_path, long_sequence, sig):
    src = long_sequence
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "lbganim", "video", str(src), "-o", str(out / "v.mp4"),
                             "-o", f"{out}/png/%04d.png", "--points-dir", str(out / "pts"), *FAST],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not (out / "pts" / "frame_000003.npz").exists():  # stop it in the middle of its work
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    proc.send_signal(sig)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 128 + sig
    one_line(err, "lbganim video")
    assert not (out / "v.mp4").exists()
    no_part_files(tmp_path)


# ---------------------------------------------------------------------------------------
# argument errors, names, directories
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("argv", [["image"], ["image", "a.png", "-o", "b.png", "--size", "abc"],
                                  ["video", "v.mp4", "-o", "o.mp4", "--flow", "nope"], ["nope"]])
def test_argument_errors_are_one_line_with_a_help_hint(capsys, argv):
    rc, err = run(capsys, *argv)
    assert rc == 2
    one_line(err, "--help")


@pytest.mark.parametrize("name", ["with space", "ünï 字", "-dash", "100%d", "q'uo\"te", "amp&<lt>"])
def test_any_file_name(capsys, tmp_path, name):
    src = tmp_path / f"{name}.png"
    write_png(src, grey())
    out = tmp_path / f"{name} out"
    rc, err = run(capsys, "image", "-o", f"{out}.svg", "-o", f"{out}.npz", "--size", "4", "-q", "--", src)
    assert rc == 0, err
    title = ET.parse(f"{out}.svg").getroot().find("{http://www.w3.org/2000/svg}title").text
    assert title.endswith(src.name)
    cfg = tomllib.loads((tmp_path / f"{name} out.config.toml").read_text(encoding="utf-8"))
    assert cfg["stipple"]["size"] == 4.0
    assert len(load_points(f"{out}.npz")["id"]) > 10


def test_control_character_in_a_name(capsys, tmp_path):
    src = tmp_path / "bell\x07\nnl.png"
    write_png(src, grey())
    rc, err = run(capsys, "image", src, "-o", tmp_path / "o.svg", "--size", "4", "-q")
    assert rc == 0, err
    ET.parse(tmp_path / "o.svg")  # still well-formed XML
    assert "stipple" in tomllib.loads((tmp_path / "o.config.toml").read_text(encoding="utf-8"))


def test_a_directory_is_not_a_file(capsys, png, tmp_path, clip):
    d = tmp_path / "d.png"
    d.mkdir()
    rc, err = run(capsys, "image", d, "-o", tmp_path / "o.png", "-q")
    assert rc == 2
    one_line(err, "directory")
    rc, err = run(capsys, "image", png, "-o", d, "-q")
    assert rc == 2
    one_line(err, "directory")
    v = tmp_path / "v.mp4"
    v.mkdir()
    rc, err = run(capsys, "video", clip, "-o", v, *FAST)
    assert rc == 2
    one_line(err, "directory")


# ---------------------------------------------------------------------------------------
# numeric options over their whole range, tiny positive values included
# ---------------------------------------------------------------------------------------
def test_tiny_dot_size_is_refused_not_divided_by(capsys, png, tmp_path):
    rc, err = run(capsys, "image", png, "-o", tmp_path / "o.png", "--size", "1e-300", "-q")
    assert rc == 2
    one_line(err, "--size 1e-300", "larger size")


@pytest.mark.parametrize("args,needle", [(["--fps", "1e-9"], "fps"), (["--resize", "0.05"], "12 px"),
                                         (["--flow-scale", "1e-9"], "12 px"),
                                         (["--frames", "99999999999999999999"], "--frames")])
def test_tiny_and_huge_video_options_refused_before_work(capsys, clip, tmp_path, args, needle):
    rc, err = run(capsys, "video", clip, "-o", tmp_path / "o.mp4", "--points-dir", tmp_path / "p",
                  *FAST, *args)
    assert rc == 2
    one_line(err, needle)
    assert not (tmp_path / "p").exists()  # nothing was stippled
