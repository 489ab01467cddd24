"""Drawing styles: exact ink per dot, orientation, the line, bad input, plotter files."""
import math
import re
import subprocess
import sys
from itertools import combinations

import numpy as np
import pytest

from lbganim.errors import LbganimError
from lbganim.styles import NAMES, Style, check_style, orientation as O, shapes as S
from lbganim.styles import line as L

SHAPED = [n for n in NAMES if n not in ("dots", "line")]


def _grid_dots(n_side=6, pitch=12.0, seed=0):
    rng = np.random.default_rng(seed)
    g = (np.arange(n_side) + 0.5) * pitch
    xy = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2) + rng.uniform(-0.5, 0.5, (n_side * n_side, 2))
    d = rng.uniform(2.0, 4.0, len(xy))
    return xy, d, n_side * pitch


def _naive_coverage(poly, h, w, ss=24):
    """Slow reference: the share of ss x ss sample points of each pixel inside the polygon
    (even-odd crossing test)."""
    s = (np.arange(ss) + 0.5) / ss
    xs = (np.arange(w)[:, None] + s[None, :]).reshape(-1)
    ys = (np.arange(h)[:, None] + s[None, :]).reshape(-1)
    px, py = np.meshgrid(xs, ys)
    inside = np.zeros(px.shape, bool)
    x0, y0 = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    for a, b, c, d in zip(x0, y0, x1, y1):
        cross = ((b > py) != (d > py)) & (px < (c - a) * (py - b) / (d - b + 1e-300) + a)
        inside ^= cross
    return inside.reshape(h, ss, w, ss).mean(axis=(1, 3))


@pytest.mark.parametrize("name", ["square", "star", "cross"])
def test_coverage_matches_supersampled_reference(name):
    from lbganim.kernels import shapes as K

    sh = S.builtin(name)
    c, s = math.cos(0.4), math.sin(0.4)
    poly = np.ascontiguousarray(sh.contours[0] @ np.array([[c, s], [-s, c]]) * 9.0 + [8.3, 7.6])
    out = np.zeros((16, 16))
    K.coverage(poly, np.array([0, len(poly)], np.int64), 0, 1, 16, 16, out)
    assert out.sum() == pytest.approx(81.0 * math.pi / 4, rel=1e-9)  # exact area
    assert np.abs(out - _naive_coverage(poly, 16, 16)).max() < 0.04


def test_unit_shapes_have_the_dot_area():
    for name in S.BUILTIN:
        assert S.builtin(name).area() == pytest.approx(math.pi / 4, rel=1e-12)
    for r in (1.0, 2.5, 4.0):
        assert S.dash(r).area() == pytest.approx(math.pi / 4, rel=1e-12)


@pytest.mark.parametrize("name", SHAPED + ["line"])
def test_raster_ink_of_every_dot(name):
    """Far-apart dots: the ink in each dot's block is its disk's area (within 3 %)."""
    xy, d, size = _grid_dots()
    st = Style(name, "random")
    if name == "line":  # the line's bands meet: compare the whole drawing
        img = st.raster(xy, d, size, size)
        ink = (1.0 - img / 255.0).sum()
        assert ink == pytest.approx((math.pi / 4 * d * d).sum(), rel=0.03)
        return
    img = st.raster(xy, d, size, size)
    cov = 1.0 - img / 255.0
    blocks = cov.reshape(6, 12, 6, 12).sum(axis=(1, 3)).reshape(-1)
    np.testing.assert_allclose(blocks, math.pi / 4 * d * d, rtol=0.03)


def _svg_area(shape_d):
    """Exact area of a unit shape's SVG path: shoelace over its vertices plus the arcs'
    circular segments (the dash)."""
    if "A" not in shape_d:
        area = 0.0
        for sub in shape_d.split("Z"):
            pts = np.array([list(map(float, p.split(","))) for p in re.findall(r"-?[\d.]+,-?[\d.]+", sub)])
            if len(pts) >= 3:
                area += S.polygon_area(pts)
        return abs(area)
    nums = [float(v) for v in re.findall(r"-?\d+\.?\d*", shape_d)]
    if "L" not in shape_d:  # M-r,0 A...: a dash of ratio 1, a circle
        return math.pi * nums[0] ** 2
    h, r = -nums[0], -nums[1]  # M-h,-r: the straight part's half length and the end radius
    return 2 * h * 2 * r + math.pi * r * r


@pytest.mark.parametrize("name", SHAPED)
@pytest.mark.parametrize("dark", [False, True])
def test_svg_shape_area_is_exact(name, dark):
    """Every shape written (one, or the fitted steps of dashes and rings on a dark
    picture) has area pi/4; every dot uses one of them at its diameter."""
    if dark:
        res = _stipple(_dark_picture(48))
        xy, d, size = res.xy, res.diameter, 48
    else:
        xy, d, size = _grid_dots(3)
    text = Style(name).svg(xy, d, size, size)
    defs = dict(re.findall(r'<path id="([^"]+)" d="([^"]+)"', text))
    assert defs and all(k == "s0" or k.startswith("s0-") for k in defs)
    for shape_d in defs.values():
        assert _svg_area(shape_d) == pytest.approx(math.pi / 4, rel=2e-4)  # 5 digits in the file
    used = re.findall(r'xlink:href="#([^"]+)"', text)
    assert len(used) == len(d) and set(used) == set(defs)
    scales = [float(v) for v in re.findall(r"scale\(([\d.]+)\)", text)]
    np.testing.assert_allclose(scales, d, atol=6e-4)
    assert text.count("<use ") == len(d)
    if name in ("dashes", "ring"):
        assert (len(defs) > 1) == dark  # far-apart dots: the one full shape


def test_line_svg_ink():
    xy, d, size = _grid_dots(4)
    text = Style("line").svg(xy, d, size, size)
    sub = re.search(r'<path fill-rule="nonzero" d="([^"]+)"', text).group(1).split("Z")
    areas = [abs(S.polygon_area(np.array([list(map(float, p.split(",")))
                                          for p in re.findall(r"-?[\d.]+,-?[\d.]+", s)])))
             for s in sub if s.strip()]
    assert len(areas) == len(d)
    assert sum(areas) == pytest.approx((math.pi / 4 * d * d).sum(), rel=0.01)


def _stripes(deg, size=128, period=16.0):
    yy, xx = np.mgrid[0:size, 0:size] + 0.5
    th = math.radians(deg)
    c = -math.sin(th) * xx + math.cos(th) * yy
    return (0.5 + 0.45 * np.cos(2 * math.pi * c / period)).astype(np.float32)


@pytest.fixture(scope="module")
def stripes30():
    from lbganim.params import StippleParams
    from lbganim.stipple import Stippler

    return Stippler(_stripes(30.0), StippleParams(size=2.5, seed=3)).run()


def _angle_err(a, deg):
    return np.degrees(np.abs((a - math.radians(deg) + math.pi / 2) % math.pi - math.pi / 2))


def test_dashes_follow_stripes(stripes30):
    res = stripes30
    a = O.angles(res.xy, res.diameter, 128, 128, "structure")
    inner = (res.xy > 16).all(1) & (res.xy < 112).all(1)
    assert np.median(_angle_err(a[inner], 30.0)) <= 5.0


def test_strokes_turn_with_a_rotating_picture(stripes30):
    res = stripes30
    c = np.array([64.0, 64.0])
    th = math.radians(20)
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    xy2 = (res.xy - c) @ rot.T + c
    keep = np.hypot(*(xy2 - c).T) < 60  # the rotated picture, inside the frame
    a = O.angles(xy2[keep], res.diameter[keep], 128, 128, "structure")
    inner = np.hypot(*(xy2[keep] - c).T) < 36  # away from the disk's rim
    a0 = O.angles(res.xy, res.diameter, 128, 128, "structure")
    inner0 = np.hypot(*(res.xy - c).T) < 36
    assert np.median(_angle_err(a0[inner0], 30.0)) <= 5.0
    assert np.median(_angle_err(a[inner], 50.0)) <= 5.0


def test_flat_background_strokes_hold_still():
    from lbganim.params import StippleParams
    from lbganim.stipple import Stippler

    res = Stippler(np.full((96, 96), 0.4, np.float32), StippleParams(size=2.5, seed=1)).run()
    a0 = O.angles(res.xy, res.diameter, 96, 96, "structure")
    moved = res.xy + np.random.default_rng(2).normal(0, 0.05, res.xy.shape)
    a1 = O.angles(moved, res.diameter, 96, 96, "structure")
    assert np.percentile(_angle_err(a1 - a0, 0.0), 95) < 2.0


def test_fixed_random_and_cell_orientation():
    xy, d, size = _grid_dots()
    assert np.allclose(O.angles(xy, d, size, size, 30.0), math.radians(30))
    ids = np.arange(len(xy)) * 7 + 3
    r1 = O.angles(xy, d, size, size, "random", ids)
    r2 = O.angles(xy[::-1], d[::-1], size, size, "random", ids[::-1])
    assert np.array_equal(r1, r2[::-1]) and r1.std() > 0.5  # by id, not by place
    # a row of dots 4 px apart: each cell is a tall strip, its long axis vertical
    xy = np.column_stack([np.arange(10) * 4.0 + 2.0, np.full(10, 20.0)])
    a = O.angles(xy, np.ones(10), 40, 40, "cell")
    assert np.all(_angle_err(a, 90.0) < 1.0)


# -- the line ------------------------------------------------------------------------------
def _crossings(xy, t):
    e = [(t[i], t[(i + 1) % len(t)]) for i in range(len(t))]

    def ccw(a, b, c):
        return (c[1] - a[1]) * (b[0] - a[0]) - (b[1] - a[1]) * (c[0] - a[0])

    n = 0
    for (a, b), (c, d) in combinations(e, 2):
        if len({a, b, c, d}) < 4:
            continue
        p, q, r, s = xy[a], xy[b], xy[c], xy[d]
        if ccw(p, q, r) * ccw(p, q, s) < 0 and ccw(r, s, p) * ccw(r, s, q) < 0:
            n += 1
    return n


@pytest.mark.parametrize("seed", range(6))
def test_closed_tour_is_two_optimal(seed):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 100, (30, 2))
    t = L.two_opt(xy, rng.permutation(30), k=29)
    assert sorted(t.tolist()) == list(range(30))
    assert _crossings(xy, t) == 0
    # brute force: no pair of edges whose exchange shortens the cycle
    d = lambda a, b: math.dist(xy[a], xy[b])  # noqa: E731
    for i in range(30):
        for j in range(i + 2, 30):
            a, b, c, e = t[i], t[i + 1], t[j], t[(j + 1) % 30]
            if e == a:
                continue
            assert d(a, c) + d(b, e) >= d(a, b) + d(c, e) - 1e-9


def test_line_tour_small_case_against_optimum():
    from itertools import permutations

    xy = np.random.default_rng(4).uniform(0, 10, (8, 2))
    t = L.closed_tour(xy)

    def length(p):
        return sum(math.dist(xy[p[i]], xy[p[(i + 1) % len(p)]]) for i in range(len(p)))

    best = min(length((0,) + p) for p in permutations(range(1, 8)))
    assert sorted(t.tolist()) == list(range(8))
    assert length(t.tolist()) <= 1.1 * best


def _stipple(rho, seed=0):
    from lbganim.params import StippleParams
    from lbganim.stipple import Stippler

    return Stippler(rho, StippleParams(size=2.5, seed=seed)).run()


def test_line_repair_keeps_the_edges_on_a_still_picture():
    res = _stipple(_stripes(0.0, 96))
    st = L.LineState()
    t0 = st.update(res.xy, res.id)
    rng = np.random.default_rng(5)
    xy, ids = res.xy.copy(), res.id.copy()
    for _ in range(3):  # jitter, a few deaths and births
        xy = xy + rng.normal(0, 0.05, xy.shape)
        keep = rng.random(len(xy)) > 0.01
        xy, ids = xy[keep], ids[keep]
        born = rng.uniform(10, 86, (5, 2))
        xy = np.vstack([xy, born])
        ids = np.concatenate([ids, ids.max() + 1 + np.arange(5)])
        t = st.update(xy, ids)
        assert sorted(t.tolist()) == list(range(len(xy)))
        assert st.kept >= 0.9
    assert len(t0) == len(res.xy)


def test_line_follows_a_pan():
    res = _stipple(_stripes(0.0, 96))
    st = L.LineState()
    st.update(res.xy, res.id)
    t = st.update(res.xy + [3.0, 0.0], res.id)
    assert st.kept >= 0.9
    fresh = L.closed_tour(res.xy + [3.0, 0.0])
    d = lambda tt, p: np.hypot(*np.diff(p[np.append(tt, tt[0])], axis=0).T).sum()  # noqa: E731
    assert d(t, res.xy) <= 1.1 * d(fresh, res.xy)


# -- the tone --------------------------------------------------------------------------------
def _dark_picture(size=128):
    """Dark tones (0.69-0.95) with soft structure: dots fill most of their cells."""
    yy, xx = np.mgrid[0:size, 0:size] + 0.5
    return (0.82 + 0.13 * np.cos(xx / size * 7.0) * np.sin(yy / size * 5.0 + 0.5)).astype(np.float32)


def _tone_err(img, rho, sigma=3.0):
    import cv2

    m = int(3 * sigma)
    dark = 1.0 - img.astype(np.float64) / 255.0
    b = cv2.GaussianBlur(dark, (0, 0), sigma)
    r = cv2.GaussianBlur(rho.astype(np.float64), (0, 0), sigma)
    return np.abs(b - r)[m:-m, m:-m].mean()


@pytest.fixture(scope="module")
def dark_stipple():
    rho = _dark_picture()
    return rho, _stipple(rho)


@pytest.mark.parametrize("name", NAMES[1:])
def test_tone_error_within_dots_on_a_dark_picture(name, dark_stipple):
    """Where dots fill most of their cells, every style's blurred rendering is within
    1.3 times the dots' tone error (long dashes and wide rings overlap and lose ink
    unless fitted to their cells)."""
    from lbganim.render import raster

    rho, res = dark_stipple
    base = _tone_err(raster(res.xy, res.diameter, 128, 128), rho)
    e = _tone_err(raster(res.xy, res.diameter, 128, 128, style=Style(name), ids=res.id), rho)
    assert e <= 1.3 * base, (name, e, base)


@pytest.mark.parametrize("name", ["dashes", "ring"])
def test_fitted_shapes_keep_every_dot_ink(name, dark_stipple):
    """On a dark picture dashes and rings change shape per dot, each polygon still of
    its dot's ink; where there is room (light tone) they keep the requested shape."""
    from lbganim.styles import fit

    _, res = dark_stipple
    st = Style(name)
    verts, cstart, dstart = st.polygons(res.xy, res.diameter, 128, 128, ids=res.id)
    area = np.array([sum(S.polygon_area(verts[cstart[c]:cstart[c + 1]]) for c in range(dstart[i], dstart[i + 1]))
                     for i in range(len(dstart) - 1)])
    np.testing.assert_allclose(np.sort(np.abs(area)), np.sort(math.pi / 4 * res.diameter ** 2), rtol=1e-9)
    _, shapes, index = st.geometry(res.xy, res.diameter, 128, 128, res.id)
    assert index.min() < fit.LEVELS and len(np.unique(index)) > 2  # fitted in dark tone
    light = _stipple(np.full((64, 64), 0.15, np.float32))
    _, shapes, index = st.geometry(light.xy, light.diameter, 64, 64, light.id)
    inner = (light.xy > 6).all(1) & (light.xy < 58).all(1)
    assert np.mean(index[inner] == fit.LEVELS) > 0.95  # the requested ratio / hole
    if name == "dashes":
        assert shapes[fit.LEVELS].ratio == st.dash_ratio and shapes[0].ratio == 1.0


def test_dash_ratio_of_length_known_answers():
    from lbganim.styles import fit

    for r in (1.0, 1.7, 3.0):
        w = math.sqrt((math.pi / 4) / (r - 1 + math.pi / 4))
        assert fit.dash_ratio_of_length(np.array([math.pi / 4]), np.array([r * w]), 5.0)[0] == pytest.approx(r)
    # capped by the requested ratio; too short for even a disk: ratio 1
    assert fit.dash_ratio_of_length(np.array([1.0]), np.array([100.0]), 3.0)[0] == 3.0
    assert fit.dash_ratio_of_length(np.array([1.0]), np.array([0.1]), 3.0)[0] == 1.0


def test_tone_error_within_dots():
    """A blurred rendering of each style matches the darkness about as well as the dots."""
    import cv2

    from lbganim.render import raster

    yy, xx = np.mgrid[0:96, 0:96]
    rho = (0.15 + 0.7 * xx / 95.0 * (0.6 + 0.4 * np.cos(yy / 15.0))).astype(np.float32)
    res = _stipple(rho)

    def err(img):
        dark = 1.0 - img.astype(np.float64) / 255.0
        b = cv2.GaussianBlur(dark, (0, 0), 3.0)
        r = cv2.GaussianBlur(rho.astype(np.float64), (0, 0), 3.0)
        return np.abs(b - r)[8:-8, 8:-8].mean()

    base = err(raster(res.xy, res.diameter, 96, 96))
    for name in ("dashes", "square", "star", "ring", "line"):
        e = err(raster(res.xy, res.diameter, 96, 96, style=Style(name), ids=res.id))
        assert e <= 1.3 * base + 0.005, (name, e, base)


# -- bad input -----------------------------------------------------------------------------
def test_bad_style_names(tmp_path):
    with pytest.raises(LbganimError, match="unknown style"):
        check_style("blobs", "structure")
    with pytest.raises(LbganimError, match="stroke orientation"):
        check_style("dashes", "sideways")
    (tmp_path / "a.svg").write_text("not an svg at all")
    (tmp_path / "open.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg"><path d="M0,0 L1,0 L1,1"/></svg>')
    (tmp_path / "two.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg"><path d="M0,0 L1,0 L1,1 Z"/>'
                                      '<path d="M0,0 L1,0 L0,1 Z"/></svg>')
    (tmp_path / "flat.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg"><path d="M0,0 L1,0 L2,0 Z"/></svg>')
    (tmp_path / "none.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg"></svg>')
    for f, msg in [("a.svg", "not an SVG"), ("open.svg", "not closed"), ("two.svg", "2 paths"),
                   ("flat.svg", "zero area"), ("none.svg", "no path"), ("missing.svg", "does not exist")]:
        with pytest.raises(LbganimError, match=msg):
            check_style(f"glyph:{tmp_path / f}", "structure")


def test_glyph_file(tmp_path):
    f = tmp_path / "drop.svg"
    f.write_text('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10">'
                 '<path d="M5,0 C9,5 9,10 5,10 C1,10 1,5 5,0 Z"/></svg>')
    st = Style(f"glyph:{f}")
    assert st.shape.area() == pytest.approx(math.pi / 4)
    xy, d, size = _grid_dots()
    cov = 1.0 - st.raster(xy, d, size, size) / 255.0
    np.testing.assert_allclose(cov.reshape(6, 12, 6, 12).sum(axis=(1, 3)).reshape(-1),
                               math.pi / 4 * d * d, rtol=0.03)


def test_cli_rejects_unknown_style_before_work(tmp_path):
    import cv2

    img = tmp_path / "in.png"
    cv2.imwrite(str(img), np.full((16, 16), 128, np.uint8))
    r = subprocess.run([sys.executable, "-m", "lbganim", "image", str(img), "-o", str(tmp_path / "o.png"),
                        "--style", "blobs", "-q"], capture_output=True, text=True)
    assert r.returncode != 0 and "unknown style" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert not (tmp_path / "o.png").exists()


# -- plotter files -------------------------------------------------------------------------
@pytest.mark.parametrize("name", SHAPED + ["line"])
def test_plotter_svg_reads_in_vpype(tmp_path, name):
    vp = pytest.importorskip("vpype")
    from lbganim.plotter import PenLayer, PlotterParams, plot

    xy, d, size = _grid_dots(5)
    pl = plot([PenLayer(xy, d)], size, size, PlotterParams(pen_width=0.5), style=Style(name))
    f = tmp_path / "p.svg"
    f.write_text(pl.svg)
    doc = vp.read_multilayer_svg(str(f), 0.1)
    n_paths = sum(len(lc) for lc in doc.layers.values())
    assert n_paths == (1 if name == "line" else len(xy))
    assert pl.strokes == n_paths
    if name == "line":
        assert pl.pen_up == 0.0


def test_vpype_plugin_runs_in_vpype(tmp_path):
    pytest.importorskip("vpype")
    import tomllib
    from pathlib import Path

    import cv2
    import vpype as vp
    import vpype_cli

    from lbganim.cli.vpype_plugin import lbganim

    meta = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    assert meta["project"]["entry-points"]["vpype.plugins"]["lbganim"] == "lbganim.cli.vpype_plugin:lbganim"
    img = tmp_path / "in.png"
    yy, xx = np.mgrid[0:40, 0:40]
    cv2.imwrite(str(img), (255 * xx / 39.0).astype(np.uint8))
    if "lbganim" not in vpype_cli.cli.commands:  # the entry point of an older install
        vpype_cli.cli.add_command(lbganim)
    for style, want in [("dashes", None), ("line", 1)]:
        doc = vpype_cli.execute(f"lbganim {img} --size 3 --style {style} linesort")
        n = sum(len(lc) for lc in doc.layers.values())
        assert isinstance(doc, vp.Document) and n > 20 if want is None else n == want


# -- glyph files with holes -------------------------------------------------------------------
HOLED = {  # a square with a square hole: even-odd with both wound alike, non-zero wound apart
    "evenodd": '<path fill-rule="evenodd" d="M0,0 L10,0 L10,10 L0,10 Z M3,3 L7,3 L7,6 L3,7 Z"/>',
    "nonzero": '<path d="M0,0 L10,0 L10,10 L0,10 Z M3,3 L3,7 L7,6 L7,3 Z"/>',
}


def _seg_dist(p, a, b):
    """Distance of points p (K, 2) to segments a-b (M, 2): (K, M)."""
    ab = b - a
    t = np.clip(((p[:, None] - a[None]) * ab[None]).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-300)[None], 0, 1)
    q = a[None] + t[..., None] * ab[None]
    return np.hypot(*(p[:, None] - q).transpose(2, 0, 1))


@pytest.mark.parametrize("rule", sorted(HOLED))
def test_glyph_with_a_hole(tmp_path, rule):
    """A glyph file's hole is empty in the raster and never crossed by a plotter stroke,
    whichever fill rule the path uses; the rest of the glyph is filled by the strokes."""
    from lbganim.plotter import PenLayer, PlotterParams, plot
    from lbganim.styles import plot as P

    f = tmp_path / "holed.svg"
    f.write_text(f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10">{HOLED[rule]}</svg>')
    st = Style(f"glyph:{f}", "25")
    sh = st.shape
    assert sh.area() == pytest.approx(math.pi / 4) and len(sh.contours) == 2
    # the raster: each dot its ink, the hole's middle white
    img = st.raster(np.array([[20.0, 20.0]]), np.array([24.0]), 40, 40)
    assert (1 - img / 255.0).sum() == pytest.approx(math.pi / 4 * 24 ** 2, rel=0.01)
    c, s = math.cos(math.radians(25)), math.sin(math.radians(25))
    rot = np.array([[c, -s], [s, c]])
    centre = (sh.contours[1].mean(0) * 24) @ rot.T + 20.0
    assert img[int(centre[1]), int(centre[0])] == 255
    # the pen strokes of one large glyph (mm)
    pen, size = 0.3, 8.0
    polys = P.strokes(st, np.array([[50.0, 40.0]]), np.array([size]), np.array([math.radians(25)]), pen)
    assert 1 <= len(polys) <= 4  # joined where the join crosses no edge
    outer, hole = ((cc * size) @ rot.T + [50.0, 40.0] for cc in sh.contours)
    pts = np.vstack(polys)
    assert not any(S._inside(p, hole) for p in pts)
    assert all(S._inside(p, outer) for p in pts)
    for poly in polys:  # no stroke crosses the hole's edges (nor the outline)
        for cc in (hole, outer):
            assert not P._crosses(poly[:-1, None], poly[1:, None], cc[None], np.roll(cc, -1, 0)[None])
    # filled: every point of the glyph half a pen from its edges is near a stroke
    lo, hi = outer.min(0), outer.max(0)
    g = np.stack(np.meshgrid(np.linspace(lo[0], hi[0], 60), np.linspace(lo[1], hi[1], 60)), -1).reshape(-1, 2)
    edges_a = np.vstack([outer, hole])
    edges_b = np.vstack([np.roll(outer, -1, 0), np.roll(hole, -1, 0)])
    inside = np.array([S._inside(p, outer) and not S._inside(p, hole) for p in g])
    far = _seg_dist(g, edges_a, edges_b).min(1) > 0.5 * pen
    q = g[inside & far]
    near = np.min([_seg_dist(q, p[:-1], p[1:]).min(1) for p in polys], axis=0)
    assert near.max() <= 0.5 * pen  # under the pen of a stroke
    # the whole plotter file: one path per stroke
    xy, d, sz = _grid_dots(3)
    pl = plot([PenLayer(xy, d)], sz, sz, PlotterParams(pen_width=0.3), style=st)
    assert pl.strokes == pl.svg.count("<path ") > len(xy)


@pytest.mark.parametrize("name", ["dashes", "ring"])
def test_fitted_shapes_of_dots_outside_the_frame_or_on_each_other(name):
    """Every dot gets its own fitted shape (one per dot, its ink), wherever it is."""
    xy = np.array([[-3.0, 5.0], [10.0, 10.0], [10.0, 10.0], [45.0, 41.0], [20.0, 30.0], [5.0, 5.0]])
    d = np.full(6, 3.0)
    st = Style(name, "cell")
    ang, shapes, index = st.geometry(xy, d, 40, 40)
    assert len(ang) == len(index) == 6
    verts, cstart, dstart = st.polygons(xy, d, 40, 40)
    assert len(dstart) == 7
    area = sum(S.polygon_area(verts[cstart[c]:cstart[c + 1]]) for c in range(len(cstart) - 1))
    assert abs(area) == pytest.approx(6 * math.pi / 4 * 9.0, rel=1e-9)
