"""The splatting kernel against a numpy reference, and the drawn ink against the dots'."""
import numpy as np
import pytest

from lbganim.render import raster, svg

from naive import splat_reference


def test_splat_matches_reference(rng):
    h, w = 70, 90
    xy = rng.random((60, 2)) * (w, h)
    d = rng.uniform(1.0, 9.0, 60)
    got = raster(xy, d, w, h).astype(np.float64) / 255.0
    want = splat_reference(xy, d / 2, h, w)
    assert np.abs(got - want).max() <= 1.0 / 255.0 + 1e-6


def test_dots_across_band_edges_and_borders():
    # dots straddling the kernel's 16-row bands and the picture's edges
    xy = np.array([[0.0, 15.9], [50.0, 16.0], [99.5, 32.2], [20.0, 0.1]])
    d = np.full(4, 6.0)
    got = raster(xy, d, 100, 40).astype(np.float64) / 255.0
    assert np.abs(got - splat_reference(xy, d / 2, 40, 100)).max() <= 1.0 / 255.0 + 1e-6


@pytest.mark.parametrize("diameter", [2.0, 4.0, 10.0])
def test_drawn_ink_is_the_dot_area(diameter):
    img = raster(np.array([[20.3, 20.7]]), np.array([diameter]), 40, 40, scale=4)
    drawn = (1.0 - img / 255.0).sum() / 16.0  # back in input pixels^2
    assert drawn == pytest.approx(np.pi * diameter ** 2 / 4, rel=0.03)


def test_scale_and_dot_scale():
    img = raster(np.array([[5.0, 5.0]]), np.array([4.0]), 10, 8, scale=3, dot_scale=0.5)
    assert img.shape == (24, 30)
    drawn = (1.0 - img / 255.0).sum() / 9.0
    assert drawn == pytest.approx(np.pi * 2.0 ** 2 / 4, rel=0.05)


def test_svg_circles_carry_the_points():
    import xml.etree.ElementTree as ET

    text = svg(np.array([[1.25, 2.5], [3.0, 4.0]]), np.array([2.0, 1.0]), 10, 8)
    root = ET.fromstring(text.encode())
    ns = {"s": "http://www.w3.org/2000/svg"}
    circles = root.findall(".//s:circle", ns)
    assert root.get("viewBox") == "0 0 10 8"
    assert [(float(c.get("cx")), float(c.get("cy")), float(c.get("r"))) for c in circles] == \
        [(1.25, 2.5, 1.0), (3.0, 4.0, 0.5)]


def test_serial_kernel_draws_the_same_bytes(rng):
    # a video's frames are drawn by the serial kernel on its encoder thread; its PNG
    # sequences and stills by the parallel one: the same pictures
    xy = rng.random((3000, 2)) * (301, 170)
    d = rng.uniform(0.5, 7.0, 3000)
    for kw in ({}, {"scale": 1.7, "dot_scale": 0.8}):
        assert np.array_equal(raster(xy, d, 301, 170, serial=True, **kw), raster(xy, d, 301, 170, **kw))
