"""Plotter output: the pen-up order (a permutation, shorter than nearest neighbour and
creation order, near the known optimum on a grid), disk-filling strokes, and an SVG
that parses back to the same dots, page and pens."""
import math

import numpy as np
import pytest

from lbganim import plotter as PL
from lbganim.plotter import tour as T
from lbganim.errors import LbganimError
from naive import knn_bruteforce


@pytest.mark.parametrize("n", [0, 1, 2, 3, 7, 8, 9, 50, 2000])
def test_order_visits_every_dot_once(rng, n):
    xy = rng.random((n, 2)) * 100
    o = T.order(xy)
    assert o.dtype == np.int64 and sorted(o.tolist()) == list(range(n))


def test_clustered_and_duplicate_points_are_all_visited(rng):
    xy = np.concatenate([rng.normal(10, 0.01, (500, 2)), rng.normal(900, 1, (500, 2)),
                         np.full((20, 2), 5.0)])
    o = T.order(xy)
    assert sorted(o.tolist()) == list(range(len(xy)))


def test_neighbour_lists_match_bruteforce(rng):
    xy = np.concatenate([rng.random((300, 2)) * 50, rng.random((30, 2)) * 2 + 200])
    got = T.neighbour_lists(xy, 8)
    want = knn_bruteforce(xy, 8)
    dist = lambda idx: np.hypot(*(xy[idx] - xy[:, None, :]).transpose(2, 0, 1))  # noqa: E731
    np.testing.assert_allclose(dist(got), dist(want), rtol=0, atol=1e-12)


def test_tour_beats_creation_order_and_nearest_neighbour_on_a_grid(rng):
    """A 40 x 40 unit grid: the best open path has length 40*40 - 1 (unit steps only)."""
    m = 40
    g = np.stack(np.meshgrid(np.arange(m), np.arange(m)), -1).reshape(-1, 2).astype(float)
    xy = g[rng.permutation(len(g))] + rng.normal(0, 1e-4, g.shape)  # ties broken at random
    optimum = m * m - 1
    nn = T.travel(xy, T.nearest_neighbour(xy))
    best = T.travel(xy, T.order(xy))
    assert best < nn < T.travel(xy)
    assert best <= 1.03 * optimum, (best, optimum, nn)


def test_tour_is_deterministic_and_seeded(rng):
    xy = rng.random((3000, 2)) * 300
    a, b = T.order(xy, seed=3), T.order(xy, seed=3)
    assert np.array_equal(a, b)


def test_kicks_do_not_lengthen_the_path(rng):
    xy = rng.random((3000, 2)) * 300
    assert T.travel(xy, T.order(xy, kicks=3000)) <= T.travel(xy, T.order(xy, kicks=0)) + 1e-9


def _dist_to_polyline(p, poly):
    a, b = poly[:-1], poly[1:]
    ab = b - a
    L2 = np.maximum((ab * ab).sum(1), 1e-18)
    t = np.clip(((p[:, None, :] - a[None]) * ab[None]).sum(-1) / L2[None], 0, 1)
    q = a[None] + t[..., None] * ab[None]
    return np.hypot(*(p[:, None, :] - q).transpose(2, 0, 1)).min(1)


@pytest.mark.parametrize("diameter,pen", [(0.2, 0.3), (0.3, 0.3), (1.0, 0.3), (2.5, 0.4), (6.0, 0.5)])
def test_dot_stroke_fills_its_disk_and_stays_inside(diameter, pen):
    cx, cy = 3.0, 4.0
    s = PL.dot_stroke(cx, cy, diameter, pen)
    assert np.allclose(s[0], (cx, cy)) and np.allclose(s[-1], (cx, cy))
    # the ink (the stroke swept by a pen of radius pen/2) stays within the disk ...
    r = np.hypot(s[:, 0] - cx, s[:, 1] - cy)
    assert r.max() + pen / 2 <= max(diameter, pen) / 2 + 1e-9
    # ... and covers all of it: every point of the disk is within pen/2 of the stroke
    if diameter > pen:
        rr, th = np.meshgrid(np.linspace(0, diameter / 2, 25), np.linspace(0, 2 * math.pi, 90))
        p = np.column_stack([cx + (rr * np.cos(th)).ravel(), cy + (rr * np.sin(th)).ravel()])
        # the outer rim is within the 0.05 mm chord tolerance of the closing turn
        assert _dist_to_polyline(p, s).max() <= pen / 2 + 0.06
    else:
        assert len(s) == 2


def test_pages_and_fit():
    assert PL.parse_page("A4") == (210.0, 297.0)
    assert PL.parse_page("letter") == (215.9, 279.4)
    assert PL.parse_page("300x200mm") == (300.0, 200.0)
    lay = PL.fit(400, 200, PL.PlotterParams(page="A4", margin=10))  # landscape drawing
    assert (lay.page_w, lay.page_h) == (297.0, 210.0)
    assert lay.scale == pytest.approx(277 / 400)
    xy = lay.to_mm([[0, 0], [400, 200]])
    assert xy[0, 0] == pytest.approx(10) and xy[1, 0] == pytest.approx(287)
    assert xy[0, 1] + xy[1, 1] == pytest.approx(210)  # centred vertically


@pytest.mark.parametrize("page,margin,pen,word", [
    ("B7", 10, 0.3, "unknown page size"), ("0x100mm", 10, 0.3, "page size"),
    ("A4", 120, 0.3, "margin"), ("100x100mm", 10, 90, "pen width")])
def test_bad_pages_raise(page, margin, pen, word):
    with pytest.raises(LbganimError, match=word):
        PL.fit(100, 100, PL.PlotterParams(page=page, margin=margin, pen_width=pen))


def _layers(rng):
    a = PL.PenLayer(rng.random((300, 2)) * (120, 80), rng.uniform(0.5, 4.0, 300), "#00ffff", "cyan")
    b = PL.PenLayer(rng.random((200, 2)) * (120, 80), np.full(200, 1.0), "#000000", "black")
    return [a, b]


def test_plotter_svg_parses_back_to_the_same_dots_page_and_pens(rng):
    svgelements = pytest.importorskip("svgelements")
    import io

    layers = _layers(rng)
    pp = PL.PlotterParams(page="A4", margin=15, pen_width=0.35)
    pl = PL.plot(layers, 120, 80, pp)
    doc = svgelements.SVG.parse(io.StringIO(pl.svg))
    assert doc.width == pytest.approx(297 * 96 / 25.4) and doc.height == pytest.approx(210 * 96 / 25.4)
    groups = [g for g in doc.elements() if isinstance(g, svgelements.Group)
              and g.values.get("{http://www.inkscape.org/namespaces/inkscape}groupmode") == "layer"]
    assert len(groups) == 2
    for g, layer, order in zip(groups, layers, pl.orders):
        paths = [e for e in g if isinstance(e, svgelements.Path)]
        assert len(paths) == len(layer.xy)
        starts = np.array([[p.first_point.x, p.first_point.y] for p in paths]) * 25.4 / 96  # px -> mm
        want = pl.layout.to_mm(layer.xy)[order]
        np.testing.assert_allclose(starts, want, atol=0.006)
        assert str(g.values["stroke"]).lower() == layer.colour
    # pen-up travel is the path over the dot centres in stroke order
    up = sum(T.travel(pl.layout.to_mm(L.xy), o) for L, o in zip(layers, pl.orders))
    assert pl.pen_up == pytest.approx(up)


def test_vpype_reads_the_plotter_svg(rng, tmp_path):
    vpype = pytest.importorskip("vpype")
    layers = _layers(rng)
    pl = PL.plot(layers, 120, 80, PL.PlotterParams(page="A5", margin=5, pen_width=0.3))
    f = tmp_path / "p.svg"
    f.write_text(pl.svg)
    doc = vpype.read_multilayer_svg(str(f), quantization=0.05)
    assert len(doc.layers) == 2
    assert sorted(len(lc) for lc in doc.layers.values()) == [200, 300]
    assert doc.page_size == pytest.approx((210 * 96 / 25.4, 148 * 96 / 25.4))
    # vpype's own pen-up measure agrees with ours (mm -> px)
    vp_up = sum(lc.pen_up_length()[0] for lc in doc.layers.values())
    assert vp_up * 25.4 / 96 == pytest.approx(pl.pen_up, rel=1e-3)


def test_cli_plotter_svg_and_travel_report(tmp_path, capsys):
    import xml.etree.ElementTree as ET

    import imageio.v3 as iio

    from lbganim.cli import main

    yy, xx = np.mgrid[0:60, 0:90]
    src = tmp_path / "in.png"
    iio.imwrite(src, np.round((0.2 + 0.8 * xx / 89) * 255).astype(np.uint8))
    out = tmp_path / "p.svg"
    assert main(["image", str(src), "-o", str(out), "--plotter", "--page", "A5", "--pen-width", "0.4",
                 "--size", "3", "--plot-speed", "50", "--no-config-file"]) == 0
    said = capsys.readouterr().out
    assert "pen down" in said and "pen up" in said and "to plot" in said
    root = ET.parse(out).getroot()
    assert root.get("width") == "210mm" and root.get("height") == "148mm"
    layers = [g for g in root.iter("{http://www.w3.org/2000/svg}g")
              if g.get("{http://www.inkscape.org/namespaces/inkscape}groupmode") == "layer"]
    assert len(layers) == 1 and layers[0].get("stroke-width") == "0.4"
    assert len(list(layers[0])) > 100
