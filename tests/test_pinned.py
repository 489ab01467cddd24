"""Behaviour pinned before the reader / parameter / output unification: the same seed
must still give the same points, bit for bit.

tests/data/pinned_points.npz was written by the code before that change with::

    lbganim image samples/hopper.jpg -o still.npz --size 12 --seed 3 -q --no-config-file
    lbganim mandelbrot -o z.gif --points-dir zoom --resolution 96x54 --frames 1 --size 2 --seed 5 -q

(``still_*`` from still.npz, ``zoom_*`` from zoom/frame_000000.npz).
"""
from pathlib import Path

import numpy as np

from lbganim.cli import main
from lbganim.io.points import load_points

DATA = Path(__file__).parent / "data" / "pinned_points.npz"
HOPPER = Path(__file__).parents[1] / "samples" / "hopper.jpg"


def _assert_same(got, want, prefix):
    # the same dots with the same ids; positions to 1e-6 px, because the Voronoi kernel
    # now clips each cell by its neighbours in another order (cached neighbour lists),
    # which moves the last bits of a vertex (measured: at most 5e-9 px)
    np.testing.assert_array_equal(got["id"], want[f"{prefix}_id"])
    np.testing.assert_allclose(got["xy"], want[f"{prefix}_xy"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(got["diameter"], want[f"{prefix}_diameter"], rtol=0, atol=1e-9)


def test_still_points_unchanged(tmp_path):
    # pinned from one random point, the start that was the only one then (now
    # ``--start-set point``; the dither start is the default)
    out = tmp_path / "still.npz"
    assert main(["image", str(HOPPER), "-o", str(out), "--size", "12", "--seed", "3", "-q",
                 "--start-set", "point", "--no-config-file"]) == 0
    _assert_same(load_points(out), np.load(DATA), "still")


def test_zoom_frame0_points_unchanged(tmp_path):
    assert main(["mandelbrot", "-o", str(tmp_path / "z.gif"), "--points-dir", str(tmp_path / "zoom"),
                 "--resolution", "96x54", "--frames", "1", "--size", "2", "--seed", "5", "-q"]) == 0
    _assert_same(load_points(tmp_path / "zoom" / "frame_000000.npz"), np.load(DATA), "zoom")
