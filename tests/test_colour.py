"""Colour stippling: separations that reproduce the colour under the ink model, each
ink's dots carrying its layer's darkness, CIEDE2000 against published values, and the
colour CLI's outputs and one-line errors."""
import numpy as np
import pytest

from lbganim import colour as C
from lbganim.errors import LbganimError
from lbganim.params import DensityParams, StippleParams
from lbganim.stipple import ink


# Sharma, Wu and Dalal (2005), table 1: (Lab1, Lab2, dE00)
SHARMA = [((50.0, 2.6772, -79.7751), (50.0, 0.0, -82.7485), 2.0425),
          ((50.0, 0.0, 0.0), (50.0, -1.0, 2.0), 2.3669),
          ((50.0, 2.5, 0.0), (73.0, 25.0, -18.0), 27.1492),
          ((60.2574, -34.0099, 36.2677), (60.4626, -34.1751, 39.4387), 1.2644),
          ((50.0, 2.5, 0.0), (50.0, 0.0, -2.5), 4.3065)]


def test_ciede2000_matches_published_pairs():
    a = np.array([s[0] for s in SHARMA])
    b = np.array([s[1] for s in SHARMA])
    np.testing.assert_allclose(C.ciede2000(a, b), [s[2] for s in SHARMA], atol=1e-4)
    np.testing.assert_allclose(C.ciede2000(b, a), [s[2] for s in SHARMA], atol=1e-4)


def test_lab_of_white_and_black():
    np.testing.assert_allclose(C.lab(np.array([1.0, 1.0, 1.0])), [100, 0, 0], atol=1e-3)
    np.testing.assert_allclose(C.lab(np.array([0.0, 0.0, 0.0])), [0, 0, 0], atol=1e-9)


@pytest.mark.parametrize("gcr", [0.0, 0.5, 1.0])
def test_cmyk_separation_reproduces_every_colour(rng, gcr):
    rgb = rng.random((40, 50, 3))
    cov = C.separate_cmyk(rgb, gcr)
    assert cov.shape == (4, 40, 50) and cov.min() >= 0 and cov.max() <= 1
    inks = np.array([C._rgb(h) for _, h in C.CMYK])
    np.testing.assert_allclose(C.reflectance(cov, inks), C.srgb_to_linear(rgb), atol=1e-5)
    if gcr == 1.0:  # full replacement: one of c, m, y is zero at every pixel
        assert np.all(cov[:3].min(axis=0) <= 1e-6)


def test_palette_separation_reproduces_in_gamut_colours(rng):
    inks = C.parse_palette("#00ffff,#ff00ff,#ffff00")
    a = rng.random((500, 3)) * 0.9
    target = C.reflectance(a.T[:, :, None], inks)[:, 0, :]  # colours the inks can make
    rgb = C.linear_to_srgb(target)[None]
    cov = C.separate(rgb, inks, ink_cost=0.0)
    got = C.reflectance(cov, inks)[0]
    # 6-bit colour quantisation bounds the error
    assert np.abs(C.linear_to_srgb(got) - rgb[0]).max() < 0.02


@pytest.mark.parametrize("text,word", [("", "empty"), (" , ", "empty"), ("#12345", "malformed"),
                                       ("#00ffff,", "empty entry"), ("red", "malformed"),
                                       ("#fff", "white"), ("#000,#000000", "twice")])
def test_bad_palettes(text, word):
    with pytest.raises(LbganimError, match=word):
        C.parse_palette(text)


def _stipple(rgb, **kw):
    cp = C.ColourParams(**kw)
    return C.stipple_colour(rgb, cp, StippleParams(size=2.0), DensityParams(epsilon=0.002))


def test_pure_cyan_puts_all_ink_in_the_cyan_layer():
    rgb = np.zeros((48, 64, 3))
    rgb[..., 1:] = 1.0  # cyan
    res = _stipple(rgb, colors="cmyk")
    inks = [ink(r.diameter).sum() for r in res.layers]
    assert res.names[0] == "cyan"
    assert inks[0] > 0.98 * sum(inks), inks


def test_grey_with_cmyk_is_mostly_black():
    rgb = np.full((48, 64, 3), 0.45)
    res = _stipple(rgb, colors="cmyk")
    inks = [ink(r.diameter).sum() for r in res.layers]
    assert res.names[3] == "black"
    assert inks[3] > 0.95 * sum(inks), inks


def test_each_layer_carries_its_darkness(rng):
    """The ink-ratio check of the black stipple, per ink: total dot ink = total coverage."""
    import cv2

    rgb = cv2.GaussianBlur(rng.random((64, 80, 3)), (0, 0), 6)
    rgb = (rgb - rgb.min()) / np.ptp(rgb)
    for overlap in (False, True):
        res = _stipple(rgb, colors="cmyk", overlap=overlap)
        floors = C.ink_floors(C.ColourParams(colors="cmyk"), DensityParams(epsilon=0.002))
        for r, cov, floor in zip(res.layers, res.coverage, floors):
            rho = C.compensate(cov) if overlap else cov
            mass = np.maximum(rho, np.float32(floor)).sum()  # black's floor, the colour inks' tokens
            assert ink(r.diameter).sum() == pytest.approx(mass, rel=0.03)


@pytest.mark.parametrize("level", [0.5, 0.9])
def test_overlap_compensation_brings_dark_coverage_to_its_tone(level):
    """Dots of a flat dark ink overlap: drawn coverage falls short of the ink's coverage
    unless the darkness goes through the measured coverage curve."""
    rgb = np.full((64, 64, 3), 1.0)
    rgb[..., 0] = C.linear_to_srgb(1.0 - level)  # cyan coverage = level
    err = {}
    for overlap in (False, True):
        res = _stipple(rgb, palette="#00ffff", overlap=overlap)
        got = C.dot_coverage(res.layers[0])[8:-8, 8:-8].mean()
        err[overlap] = abs(got - level)
    assert err[True] < 0.02, err
    if level > 0.8:
        assert err[False] > 0.02, err


def test_render_draws_inks_subtractively():
    from lbganim.stipple import Result

    def one(x, y):
        return Result(np.array([[x, y]]), np.array([8.0]), np.array([0]), 20, 10, None, np.ones(1))

    cyan, yellow = one(6.0, 5.0), one(10.0, 5.0)
    pic = C.render([cyan, yellow], C.parse_palette("#00ffff,#ffff00"))
    assert tuple(pic[5, 4]) == (0, 255, 255)      # cyan only
    assert tuple(pic[5, 8]) == (0, 255, 0)        # cyan over yellow: green
    assert tuple(pic[5, 12]) == (255, 255, 0)     # yellow only
    assert tuple(pic[0, 19]) == (255, 255, 255)   # paper


def test_colour_cli_outputs(tmp_path):
    import imageio.v3 as iio
    import xml.etree.ElementTree as ET

    from lbganim.cli import main
    from lbganim.io.points import load_points

    y, x = np.mgrid[0:40, 0:56]
    img = np.stack([x / 55, y / 39, 1 - x / 55], -1)
    src = tmp_path / "c.png"
    iio.imwrite(src, (img * 255).round().astype(np.uint8))
    outs = [tmp_path / f"o.{e}" for e in ("png", "svg", "npz")]
    args = ["image", str(src), "--colors", "cmyk", "--size", "2.5", "-q"]
    for o in outs:
        args += ["-o", str(o)]
    assert main(args) == 0
    pic = iio.imread(outs[0])
    assert pic.shape == (40, 56, 3)
    root = ET.parse(outs[1]).getroot()
    layers = [g for g in root.iter("{http://www.w3.org/2000/svg}g")
              if g.get("{http://www.inkscape.org/namespaces/inkscape}groupmode") == "layer"]
    assert [g.get("fill") for g in layers] == [h for _, h in C.CMYK]
    pts = load_points(outs[2])
    assert set(np.unique(pts["ink"])) <= {0, 1, 2, 3} and list(pts["inks"]) == [h for _, h in C.CMYK]
    assert len(np.unique(pts["id"])) == len(pts["id"])
    assert sum(len(list(g)) for g in layers) == len(pts["xy"])
    parts = C.split_points(pts)  # back to one point set per ink, each with its own ids
    assert [len(p["id"]) for p in parts] == [len(list(g)) for g in layers]
    assert all(len(np.unique(p["id"])) == len(p["id"]) and p["id"].min() >= 0 for p in parts)
    assert (tmp_path / "o.config.toml").read_text().count("[colour]") == 1


BAD = [(["--page", "B9", "--plotter", "-o", "x.svg"], "unknown page size"),
       (["--pen-width", "0", "--plotter", "-o", "x.svg"], "pen_width"),
       (["--pen-width", "95", "--page", "100x100mm", "--plotter", "-o", "x.svg"], "pen width"),
       (["--palette", "", "-o", "x.png"], "empty"),
       (["--palette", "#00ffff,#12zz45", "-o", "x.png"], "malformed colour"),
       (["--colors", "cmyk", "--invert", "-o", "x.png"], "invert")]


@pytest.mark.parametrize("args,word", BAD)
def test_bad_colour_and_plotter_input_exit_2_one_line(tmp_path, capsys, args, word):
    import imageio.v3 as iio

    from lbganim.cli import main

    src = tmp_path / "in.png"
    iio.imwrite(src, np.full((30, 40, 3), 128, np.uint8))
    args = [a if a not in ("x.svg", "x.png") else str(tmp_path / a) for a in args]
    capsys.readouterr()
    rc = main(["image", str(src), *args])
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err and word in lines[0], err
    assert not any(p.suffix in (".svg", ".png") and p.name != "in.png" for p in tmp_path.iterdir())


def test_colour_video_layers_share_one_flow_and_follow_it(rng):
    """A colour picture sliding right 2 px a frame: one flow computation per frame for all
    inks, and every ink's surviving dots move with it."""
    import cv2

    from lbganim.video.animate import AnimateParams
    from lbganim.flow import FlowProvider

    class Slide(FlowProvider):
        calls = 0

        def __call__(self, prev, next, frame_index=0):
            Slide.calls += 1
            f = np.zeros(prev.shape + (2,), np.float32)
            f[..., 0] = 2.0
            return f

    base = cv2.GaussianBlur(rng.random((64, 140, 3)), (0, 0), 5)
    base = (base - base.min()) / np.ptp(base)
    frames = [base[:, 40 - 2 * i:120 - 2 * i] for i in range(4)]
    ca = C.ColourAnimator(C.ColourParams(colors="cmyk"), StippleParams(size=2.0), DensityParams(),
                          AnimateParams(), Slide())
    prev = None
    for i, fr in enumerate(frames):
        out = ca.frame(i, fr).result.layers
        assert len(out) == 4
        if prev is not None:
            for a, b in zip(prev, out):
                ids, ia, ib = np.intersect1d(a.id, b.id, return_indices=True)
                assert len(ids) > 0.7 * len(a.id)
                dx = b.xy[ib, 0] - a.xy[ia, 0]
                assert abs(np.median(dx) - 2.0) < 0.25, np.median(dx)
        prev = out
    assert Slide.calls == len(frames) - 1


def test_multiclass_relaxation_keeps_counts_and_moves_inks_apart():
    """Two light inks on a flat colour: the relaxation keeps every ink's dots (count, ids)
    and lowers the area where dots of the two inks overlap."""
    rgb = np.empty((64, 64, 3))
    rgb[:] = C.linear_to_srgb(np.array([0.75, 0.75, 1.0]))  # cyan and magenta at 25 % each
    cp = dict(palette="#00ffff,#ff00ff")
    a = C.stipple_colour(rgb, C.ColourParams(**cp), StippleParams(size=2.5))
    b = C.stipple_colour(rgb, C.ColourParams(**cp, multiclass=6), StippleParams(size=2.5))

    def overlap(res):
        c = [C.dot_coverage(r).astype(np.float64) for r in res.layers]
        return float((c[0] * c[1]).mean())

    for ra, rb in zip(a.layers, b.layers):
        assert np.array_equal(np.sort(ra.id), np.sort(rb.id))
    assert overlap(b) < 0.7 * overlap(a), (overlap(a), overlap(b))


def test_palette_table_does_not_depend_on_what_it_saw_before(rng):
    """A video's palette table keeps the colours it solved: a frame's coverages must not
    depend on the frames before it (a resumed or shot-parallel render sees fewer), and
    equal the still's separation; the first-order correction beats the bare 6-bit grid."""
    import cv2

    inks = C.parse_palette("#00ffff,#ff00ff,#ffff00,#000000")
    a = cv2.GaussianBlur(rng.random((30, 40, 3)), (0, 0), 3)
    b = cv2.GaussianBlur(rng.random((30, 40, 3)), (0, 0), 3)
    seen = C.PaletteTable(inks)
    seen(a)
    assert np.array_equal(seen(b), C.PaletteTable(inks)(b))
    assert np.array_equal(seen(b), C.separate(b, inks))
    # exact colours the inks can make: the corrected table reproduces them closely
    cov = rng.random((4, 30, 40)) * 0.8
    cov[3] *= 0.2
    rgb = C.linear_to_srgb(C.reflectance(cov, inks))
    table = C.PaletteTable(inks, ink_cost=0.0)
    err = np.abs(C.linear_to_srgb(C.reflectance(table(rgb), inks)) - rgb)
    table.sens[:] = 0.0  # the bare grid: up to half a 6-bit step off
    bare = np.abs(C.linear_to_srgb(C.reflectance(table(rgb), inks)) - rgb)
    assert err.max() < 0.01 and err.mean() < 0.001 and bare.mean() > 0.002, (err.mean(), bare.mean())
