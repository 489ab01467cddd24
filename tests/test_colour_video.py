"""Colour video (``lbganim video --colors cmyk`` / ``--palette``): every ink follows the one
flow of the frame, its ink lands in the right layer, the points files carry the colour
arrays and split back to the inks, the outputs show the subtractive rendering, resume
and --workers give the sequential result, and the palette gamut warning."""
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from helpers import texture, write_mp4
from lbganim import colour as C
from lbganim.cli import main
from lbganim.io.points import load_points
from lbganim.stipple import ink

H, W, N, SHIFT = 96, 128, 8, 2.0
CYAN, MAGENTA, RADIUS = (40.0, 48.0), (88.0, 46.0), 20.0


def _frame(i):
    """Frame i: a light yellow textured paper with a pure-cyan and a pure-magenta disc,
    all of it panning right by SHIFT px per frame."""
    y, x = np.mgrid[0:H, 0:W].astype(np.float64) + 0.5
    xs = x - SHIFT * i
    img = np.ones((H, W, 3))
    img[..., 2] = 0.35 + 0.6 * texture(xs, y, seed=5)          # yellow ink varies: flow everywhere
    cyan = np.hypot(xs - CYAN[0], y - CYAN[1]) < RADIUS
    mag = np.hypot(xs - MAGENTA[0], y - MAGENTA[1]) < RADIUS
    img[cyan] = np.stack([0.1 + 0.5 * texture(xs, y, seed=6), np.ones_like(x), np.ones_like(x)], -1)[cyan]
    img[mag] = np.stack([np.ones_like(x), 0.1 + 0.5 * texture(xs, y, seed=7), np.ones_like(x)], -1)[mag]
    return (img * 255).round().astype(np.uint8)


def _inside(xy, centre, i, margin):
    """Dots of frame i inside the disc at ``centre`` (at frame 0), ``margin`` px in."""
    return np.hypot(xy[:, 0] - centre[0] - SHIFT * i, xy[:, 1] - centre[1]) < RADIUS - margin


FAST = ["--size", "2.5", "-q"]


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    d = tmp_path_factory.mktemp("colour_clip")
    path = d / "clip.mp4"
    write_mp4(path, [_frame(i) for i in range(N)], crf=4)
    return path


@pytest.fixture(scope="module")
def render(clip, tmp_path_factory):
    out = tmp_path_factory.mktemp("colour_render")
    args = ["video", str(clip), "-o", str(out / "v.mp4"), "-o", str(out / "png/%06d.png"),
            "-o", str(out / "svg/%06d.svg"), "--points-dir", str(out / "pts"), "--colors", "cmyk", *FAST]
    assert main(args) == 0
    return out


def _points(render):
    return [load_points(render / "pts" / f"frame_{k:06d}.npz") for k in range(N)]


def test_every_ink_follows_the_known_motion(render):
    """Per-ink coherence: the surviving dots of the cyan disc, the magenta disc and the
    yellow paper all move by the pan (the one flow every ink shares)."""
    pts = _points(render)
    for k in range(1, N):
        a, b = C.split_points(pts[k - 1]), C.split_points(pts[k])
        for layer, where in ((0, CYAN), (1, MAGENTA), (2, None)):
            pa, pb = a[layer], b[layer]
            if where is None:  # the paper: away from both discs and the picture's sides
                sel = ((np.hypot(*(pa["xy"] - np.add(CYAN, (SHIFT * (k - 1), 0))).T) > RADIUS + 6)
                       & (np.hypot(*(pa["xy"] - np.add(MAGENTA, (SHIFT * (k - 1), 0))).T) > RADIUS + 6)
                       & (pa["xy"][:, 0] > 6) & (pa["xy"][:, 0] < W - 6))
            else:
                sel = _inside(pa["xy"], where, k - 1, 5)
            ids, ia, ib = np.intersect1d(pa["id"][sel], pb["id"], return_indices=True)
            assert sel.sum() > 20 and len(ids) > 0.8 * sel.sum(), (k, layer, sel.sum(), len(ids))
            d = pb["xy"][ib] - pa["xy"][sel][ia]
            assert abs(np.median(d[:, 0]) - SHIFT) < 0.3 and abs(np.median(d[:, 1])) < 0.3, (k, layer, np.median(d, 0))


def test_pure_cyan_ink_lands_in_the_cyan_layer(render):
    for k, p in enumerate(_points(render)):
        sel = _inside(p["xy"], CYAN, k, 3)
        by_ink = np.bincount(p["ink"][sel], weights=ink(p["diameter"][sel]), minlength=4)
        assert by_ink[0] > 0.9 * by_ink.sum(), (k, by_ink)
        sel = _inside(p["xy"], MAGENTA, k, 3)
        by_ink = np.bincount(p["ink"][sel], weights=ink(p["diameter"][sel]), minlength=4)
        assert by_ink[1] > 0.9 * by_ink.sum(), (k, by_ink)


def test_points_files_carry_the_ink_arrays(render):
    pts = _points(render)
    seen = {}
    for k, p in enumerate(pts):
        assert p["frame"] == k and p["ink"].dtype == np.int64 and len(p["ink"]) == len(p["id"])
        assert list(p["inks"]) == [h for _, h in C.CMYK]
        assert p["ink_id_offset"].dtype == np.int64 and len(p["ink_id_offset"]) == 4
        assert len(np.unique(p["id"])) == len(p["id"])  # unique across inks
        parts = C.split_points(p)
        assert [len(q["id"]) for q in parts] == np.bincount(p["ink"], minlength=4).tolist()
        assert all(len(q["id"]) > 0 for q in parts)
        for j, (q, off) in enumerate(zip(parts, p["ink_id_offset"])):  # its own ids, offset taken off
            assert np.array_equal(np.sort(q["id"] + off), np.sort(p["id"][p["ink"] == j]))
            assert q["id"].min() >= 0 and q["id"].max() < int(p["ink_id_offset"][1])
        for i, j in zip(p["id"].tolist(), p["ink"].tolist()):  # an id never changes ink
            assert seen.setdefault(i, j) == j
    assert np.all(pts[0]["next_id"] > pts[0]["id"])


def test_outputs_show_the_colour_rendering(render):
    import imageio.v3 as iio

    from lbganim.video.distributed import count_frames

    assert count_frames(render / "v.mp4") == N
    # the project's own reader: imageio's ffmpeg plugin leaves its pipes to the garbage
    # collector, whose ResourceWarning then fails whichever test is running
    from lbganim.io.frames import open_source

    with open_source(str(render / "v.mp4"), start=N - 1, frames=1) as src:
        video = next(iter(src))[1]
    for k, p in enumerate(_points(render)):
        png = iio.imread(render / "png" / f"{k:06d}.png")
        layers = [C._Layer(q["xy"], q["diameter"], W, H) for q in C.split_points(p)]
        assert np.array_equal(png, C.render(layers, C.parse_palette(",".join(h for _, h in C.CMYK))))
        root = ET.parse(render / "svg" / f"{k:06d}.svg").getroot()
        groups = [g for g in root.iter("{http://www.w3.org/2000/svg}g")
                  if g.get("{http://www.inkscape.org/namespaces/inkscape}groupmode") == "layer"]
        assert [g.get("fill") for g in groups] == [h for _, h in C.CMYK]
        assert [len(list(g)) for g in groups] == np.bincount(p["ink"], minlength=4).tolist()
    # the video's last frame: cyan where the cyan disc is (red absorbed, green and blue not)
    cx, cy = int(CYAN[0] + SHIFT * (N - 1)), int(CYAN[1])
    patch = video[cy - 8:cy + 8, cx - 8:cx + 8].reshape(-1, 3).mean(0)
    assert patch[0] < patch[1] - 60 and patch[0] < patch[2] - 60, patch
    assert "[colour]" in (render / "v.config.toml").read_text()
    assert 'colors = "cmyk"' in (render / "pts" / "config.toml").read_text()


def test_resume_equals_an_uninterrupted_run(clip, render, tmp_path):
    pdir = tmp_path / "pts"
    shutil.copytree(render / "pts", pdir)
    for k in range(4, N):
        (pdir / f"frame_{k:06d}.npz").unlink()
    assert main(["video", str(clip), "-o", str(tmp_path / "v.mp4"), "--points-dir", str(pdir),
                 "--colors", "cmyk", "--resume", *FAST]) == 0
    for k in range(N):
        a, b = (load_points(d / f"frame_{k:06d}.npz") for d in (render / "pts", pdir))
        assert a.keys() == b.keys()
        for key in a:
            assert np.array_equal(a[key], b[key]), (k, key)


def test_workers_equal_the_sequential_render(clip, render, tmp_path):
    pytest.importorskip("distributed")
    import imageio.v3 as iio

    assert main(["video", str(clip), "-o", str(tmp_path / "v.gif"), "-o", str(tmp_path / "png/%06d.png"),
                 "--points-dir", str(tmp_path / "pts"), "--colors", "cmyk", "--workers", "2", *FAST]) == 0
    for k in range(N):
        a, b = (load_points(d / "pts" / f"frame_{k:06d}.npz") for d in (render, tmp_path))
        assert all(np.array_equal(a[key], b[key]) for key in a)
        assert np.array_equal(iio.imread(render / "png" / f"{k:06d}.png"),
                              iio.imread(tmp_path / "png" / f"{k:06d}.png"))
    assert iio.imread(tmp_path / "v.gif").shape == (N, H, W, 3)  # encoded from the points, in colour


@pytest.mark.parametrize("args,word", [(["--colors", "rgb"], "invalid choice"),
                                       (["--palette", ""], "empty"),
                                       (["--palette", "#00ffff,#zz0000"], "malformed colour"),
                                       (["--colors", "cmyk", "--invert"], "invert")])
def test_bad_colour_input_exits_2_in_one_line(clip, tmp_path, args, word):
    p = subprocess.run([sys.executable, "-m", "lbganim", "video", str(clip), "-o", str(tmp_path / "v.mp4"),
                        *args, "-q"], capture_output=True, text=True)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and word in lines[0], p.stderr
    assert not (tmp_path / "v.mp4").exists()


def _warnings(capsys, argv):
    capsys.readouterr()
    assert main(argv) == 0
    return [ln for ln in capsys.readouterr().err.splitlines() if "warning" in ln]


def test_gamut_warning_for_a_hopeless_palette_only(clip, tmp_path, capsys):
    one = ["--frames", "1", "-q", "--size", "3"]
    bad = _warnings(capsys, ["video", str(clip), "-o", str(tmp_path / "a.mp4"), "--palette", "000000", *one])
    assert len(bad) == 1 and "CIEDE2000" in bad[0] and "#000000" in bad[0], bad
    err = float(bad[0].split("CIEDE2000 of ")[1].split()[0])
    assert err > C.GAMUT_WARN
    assert _warnings(capsys, ["video", str(clip), "-o", str(tmp_path / "b.mp4"), "--colors", "cmyk", *one]) == []
    # a yellow picture and pens that absorb no blue; then the same picture in CMYK (stills)
    import imageio.v3 as iio

    src = tmp_path / "yellow.png"
    iio.imwrite(src, np.broadcast_to(np.array([250, 230, 30], np.uint8), (40, 60, 3)).copy())
    bad = _warnings(capsys, ["image", str(src), "-o", str(tmp_path / "y.png"), "--palette", "#00ffff,#ff00ff", "-q"])
    assert len(bad) == 1 and "CIEDE2000" in bad[0], bad
    assert _warnings(capsys, ["image", str(src), "-o", str(tmp_path / "z.png"), "--colors", "cmyk", "-q"]) == []


def test_colour_animator_ids_stay_apart_across_inks_and_shots():
    """Ink k's ids are its animator's plus k * span: no two inks share an id in any shot,
    and a frame index whose ids would not fit is refused."""
    from lbganim.video.animate import AnimateParams
    from lbganim.errors import LbganimError
    from lbganim.params import DensityParams, StippleParams
    from lbganim.video.shots import SHOT_STRIDE

    ca = C.ColourAnimator(C.ColourParams(colors="cmyk"), StippleParams(size=3.0), DensityParams(),
                          AnimateParams(), flow=None)
    assert ca.offsets.tolist() == [k * (2**31 // 4) * SHOT_STRIDE for k in range(4)]
    assert ca.frame_limit == 2**29 - 1
    with pytest.raises(LbganimError, match="out of range"):
        ca.frame(2**29, _frame(0))
