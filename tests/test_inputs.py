"""Hostile inputs, second round: malformed meshes of each kind, inputs whose headers
disagree with what they hold, requests whose work is unbounded, messages a user can act
on, and what a newcomer meets first (presets by name, shipped samples, compiled kernels).

Each error is one line (exit 2, no traceback) that names the cause."""
from __future__ import annotations

import os
import struct
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from helpers import one_line, write_mp4, write_png
from helpers import ramp as grey
from helpers import run_cli as run
from lbganim.cli import main

import lbganim  # noqa: E402

ROOT = Path(lbganim.__file__).resolve().parent.parent  # the checkout under test
FAST = ["--size", "3", "-q"]


def colour(h=40, w=56):
    g = grey(h, w)
    return np.dstack([g, g[:, ::-1], np.roll(g, 9, axis=0)])


@pytest.fixture
def png(tmp_path):
    p = tmp_path / "in.png"
    write_png(p, grey())
    return p


@pytest.fixture
def rgb_png(tmp_path):
    p = tmp_path / "rgb.png"
    write_png(p, colour())
    return p


# -- meshes ----------------------------------------------------------------------------
surface = pytest.mark.skipif(not all(__import__("importlib").util.find_spec(m) for m in ("scipy", "trimesh")),
                             reason="needs the 'surface' extra")

TETRA_V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
TETRA_F = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])  # outward, consistent


def off_text(V, F, header=None):
    head = header or f"{len(V)} {len(F)} 0"
    return "\n".join(["OFF", head] + [" ".join(f"{x:.9g}" for x in v) for v in V]
                     + [f"{len(f)} " + " ".join(str(i) for i in f) for f in F]) + "\n"


def meshq(capsys, path):
    return run(capsys, "meshq", path)


def consistent(F):
    """Every interior edge crossed in opposite directions by its two faces (naive)."""
    seen = {}
    for f in np.asarray(F).tolist():
        for k in range(3):
            e = (f[k], f[(k + 1) % 3])
            if e in seen:
                return False
            seen[e] = True
    return True


@surface
def test_inconsistent_winding_is_repaired_without_networkx(tmp_path, capsys):
    F = TETRA_F.copy()
    F[2] = F[2][[0, 2, 1]]  # one face turned over
    p = tmp_path / "wind.off"
    p.write_text(off_text(TETRA_V, F))
    rc, err = meshq(capsys, p)
    assert rc == 0, err
    assert "Traceback" not in err and "networkx" not in err
    from lbganim.surface import mesh as M

    m = M.build(TETRA_V, F)
    assert consistent(m.F) and m.euler() == 2
    # a larger mesh with a random third of its faces turned over
    s = M.icosphere(2)
    rng = np.random.default_rng(5)
    G = s.F.copy()
    flip = rng.random(len(G)) < 0.33
    G[flip] = G[flip][:, [0, 2, 1]]
    fixed = M.build(s.V, G).F
    assert consistent(fixed)
    # each part keeps the winding of its first face: here the outward one of the sphere
    same = np.all(np.sort(fixed, 1) == np.sort(s.F, 1), axis=1)
    assert same.all()
    assert consistent(np.vstack([fixed, s.F[:0]]))
    if not flip[0]:
        np.testing.assert_array_equal(fixed[~flip], s.F[~flip])


@surface
def test_moebius_strip_is_refused_in_one_line(tmp_path, capsys):
    n = 8  # a band of 2n triangles whose ends join turned over
    t = np.arange(n) * np.pi / n
    V = np.concatenate([np.column_stack([(1 + s * np.cos(t)) * np.cos(2 * t), (1 + s * np.cos(t)) * np.sin(2 * t),
                                         s * np.sin(t)]) for s in (-0.3, 0.3)])
    F = []
    for i in range(n):
        a, b = i, i + n
        c, d = (i + 1, i + 1 + n) if i + 1 < n else (n, 0)  # the last quad joins crosswise
        F += [[a, c, b], [b, c, d]]
    p = tmp_path / "moebius.off"
    p.write_text(off_text(V, F))
    rc, err = meshq(capsys, p)
    assert rc == 2
    one_line(err, "cannot be oriented")


@surface
@pytest.mark.parametrize("name,data,words", [
    ("garbage.off", b"\xff\xfe\x00\x01garbage", ["not a text OFF file"]),
    ("garbage.stl", b"solid x\n facet normal 0 0 1\n outer lo\xff\xfe", ["not a text STL file"]),
    ("short.stl", b"\x00" * 40, ["not an STL file", "40 bytes"]),
    # a binary STL whose header promises 12 triangles and holds 2
    ("cut.stl", b"\x00" * 80 + struct.pack("<I", 12) + b"\x00" * 100, ["12 triangles", "684", "184"]),
    ("cut_ascii.stl", b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n",
     ["endsolid"]),
    ("garbage.obj", b"\xff\xfe\x00\x01\x80\x81garbage", ["not a readable OBJ file"]),
])
def test_garbage_and_truncated_files_say_what_is_wrong(tmp_path, capsys, name, data, words):
    p = tmp_path / name
    p.write_bytes(data)
    for cmd in (["meshq", p], ["surface", p, "-o", tmp_path / "o.ply", "-q"]):
        rc, err = run(capsys, *cmd)
        assert rc == 2
        one_line(err, "cannot read mesh", *words)
        assert "module" not in err.lower()
    assert not (tmp_path / "o.ply").exists()


@surface
@pytest.mark.parametrize("header,words", [
    ("999999999 4 0", ["999,999,999 vertices", "holds 8 lines"]),
    ("6 4 0", ["6 vertices", "holds 8 lines"]),  # the face lines would be read as vertices
    ("5 3 0", ["vertex 4 has 4 numbers", "do not match"]),  # one face line read as a vertex
    ("4 3 0", ["4 vertices and 3 faces", "holds 8 lines"]),  # a face left over
    ("4 -1 0", ["vertex and face counts"]),
    ("4 x 0", ["whole numbers"]),
])
def test_off_header_is_checked_against_the_file(tmp_path, capsys, header, words):
    p = tmp_path / "h.off"
    p.write_text(off_text(TETRA_V, TETRA_F, header))
    rc, err = meshq(capsys, p)
    assert rc == 2, err
    one_line(err, *words)
    assert "reshape" not in err


@surface
def test_off_variants_that_are_valid_are_read(tmp_path, capsys):
    from lbganim.surface.formats import read_off

    text = "# a comment\nOFF\n# counts next\n4 2 0\n0 0 0\n1 0 0 # x\n1 1 0\n0 1 0\n4 0 1 2 3 255 0 0\n\n3 0 2 1\n"
    V, F = read_off(text.encode())
    assert V.shape == (4, 3) and F.tolist() == [[0, 1, 2], [0, 2, 3], [0, 2, 1]]
    V, F = read_off(b"OFF 3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")  # counts on the keyword's line
    assert F.tolist() == [[0, 1, 2]]
    # a binary STL and its ASCII twin give the same triangles
    from lbganim.surface.formats import read_stl

    tri = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 0], [0, 1, 0], [0, 0, 1]]], np.float32)
    rec = np.zeros(2, [("n", "<f4", (3,)), ("c", "<f4", (3, 3)), ("a", "<u2")])
    rec["c"] = tri
    Vb, Fb = read_stl(b"solid pretend\x00" + b"\x00" * 66 + struct.pack("<I", 2) + rec.tobytes())
    ascii_ = "solid t\n" + "".join("facet normal 0 0 0\nouter loop\n" + "".join(
        f"vertex {x} {y} {z}\n" for x, y, z in t) + "endloop\nendfacet\n" for t in tri.tolist()) + "endsolid t\n"
    Va, Fa = read_stl(ascii_.encode())
    np.testing.assert_array_equal(Vb, Va)
    np.testing.assert_array_equal(Fb, Fa)


@surface
def test_nan_vertex_is_named_not_called_degenerate(tmp_path, capsys):
    V = TETRA_V.copy()
    V[2, 0] = np.nan
    p = tmp_path / "nan.off"
    p.write_text(off_text(V, TETRA_F))
    for cmd in (["meshq", p], ["surface", p, "--points", "10", "-o", tmp_path / "o.ply", "-q"]):
        rc, err = run(capsys, *cmd)
        assert rc == 2
        one_line(err, "NaN or infinite", "vertex 2")
        assert "degenerate" not in err


@surface
def test_huge_coordinates_are_refused_without_numpy_warnings(tmp_path, capsys):
    V = TETRA_V * 1e300
    p = tmp_path / "huge.off"
    p.write_text(off_text(V, TETRA_F))
    rc, err = meshq(capsys, p)
    assert rc == 2
    one_line(err, "too large", "rescale")


@surface
def test_closed_input_gives_a_closed_remesh_or_a_reason(tmp_path, capsys):
    from lbganim.surface import mesh as M
    from lbganim.surface.params import SurfaceParams
    from lbganim.surface.pipeline import remesh

    t = M.torus(32, 16)
    p = tmp_path / "torus.ply"
    M.write_mesh(p, t.V, t.F)
    # 15 points are too few for a torus: the dual has holes and another Euler characteristic
    out = remesh(t, SurfaceParams(points=15, seed=1), check_closed=False)
    assert out.report["boundary_edges"] > 0  # the defect the check is for, still there
    rc, err = run(capsys, "surface", p, "--points", "15", "--seed", "1", "-o", tmp_path / "o.ply", "-q")
    assert rc == 2
    one_line(err, "not closed", "boundary edges", "Euler characteristic", "more points")
    assert not (tmp_path / "o.ply").exists()
    # enough points: closed, with the input's Euler characteristic
    ok = remesh(t, SurfaceParams(points=300, seed=1))
    assert ok.report["boundary_edges"] == 0 and ok.report["euler"] == 0


def test_closed_check_reads_every_count():
    pytest.importorskip("scipy")
    from lbganim.errors import LbganimError
    from lbganim.surface import mesh as M
    from lbganim.surface.topology import check_closed

    s = M.icosphere(1)
    good = {"boundary_edges": 0, "nonmanifold_edges": 0, "euler": 2, "unused_points": 0}
    check_closed(s, good, 12)
    for key, v, word in (("boundary_edges", 3, "3 boundary edges"), ("nonmanifold_edges", 1, "more than two"),
                         ("unused_points", 2, "2 points in no triangle"), ("euler", 0, "Euler characteristic 0")):
        with pytest.raises(LbganimError, match=word):
            check_closed(s, {**good, key: v}, 12)
    # an open input is not checked
    from lbganim.surface.mesh import height_field

    check_closed(height_field(np.zeros((4, 4)), 1.0), {**good, "boundary_edges": 9}, 12)


# -- colour stills ----------------------------------------------------------------------
def test_colour_still_takes_a_size_map(tmp_path, capsys, rgb_png):
    m = tmp_path / "m.png"
    write_png(m, np.repeat(np.linspace(0, 255, 56)[None, :], 40, axis=0).astype(np.uint8))
    out = tmp_path / "o.npz"
    rc, err = run(capsys, "image", rgb_png, "-o", out, "--colors", "cmyk", "--size-model", "map",
                  "--size-map", m, "--size-min", "2", "--size-max", "5", "-q")
    assert rc == 0, err
    d = np.load(out)
    x, dia = d["xy"][:, 0], d["diameter"]
    assert dia.min() >= 2 - 1e-6 and dia.max() <= 5 + 1e-6
    # the map grows the dots from left to right, in every ink
    for k in range(4):
        sel = d["ink"] == k
        left, right = dia[sel & (x < 18)], dia[sel & (x > 38)]
        if len(left) and len(right):
            assert right.mean() > left.mean() + 1.0


def test_colour_points_are_the_total_over_the_inks(tmp_path, capsys, rgb_png):
    out = tmp_path / "o.npz"
    rc, err = run(capsys, "image", rgb_png, "-o", out, "--colors", "cmyk", "--points", "150", "-q")
    assert rc == 0, err
    d = np.load(out)
    assert len(d["xy"]) == 150
    from lbganim.colour.still import ink_points

    # one dot an ink, the other 6 by share (0.6, 1.8, 0, 3.6), then largest remainders
    assert ink_points(10, [1.0, 3.0, 0.0, 6.0]) == [2, 3, 1, 4]
    assert sum(ink_points(1001, [0.2, 0.5, 0.1, 0.3])) == 1001
    rc, err = run(capsys, "image", rgb_png, "-o", out, "--colors", "cmyk", "--points", "3", "-q")
    assert rc == 2
    one_line(err, "fewer than the 4 inks")


def test_colour_video_refuses_points(tmp_path, capsys):
    clip = tmp_path / "v.mp4"
    write_mp4(clip, [np.roll(colour(), 2 * k, axis=1) for k in range(3)])
    rc, err = run(capsys, "video", clip, "-o", tmp_path / "o.mp4", "--colors", "cmyk", "--points", "100", "-q")
    assert rc == 2
    one_line(err, "--points 100", "colour video", "--size")


def test_points_help_says_what_colour_does(capsys):
    with pytest.raises(SystemExit):
        main(["image", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "the total over the inks" in out


# -- plotter SVG ------------------------------------------------------------------------
def test_plotter_svg_title_is_escaped(tmp_path, capsys):
    p = tmp_path / "a&b<c>.png"
    write_png(p, grey())
    out = tmp_path / "o.svg"
    rc, err = run(capsys, "image", p, "-o", out, "--plotter", *FAST)
    assert rc == 0, err
    root = ET.parse(out).getroot()
    assert root.find("{http://www.w3.org/2000/svg}title").text == "lbganim stipple of a&b<c>.png"


# -- unbounded work ---------------------------------------------------------------------
def test_tiny_pen_width_is_refused_before_any_work(tmp_path, capsys, png, monkeypatch):
    import lbganim.stipple as S

    def boom(*a, **k):
        raise AssertionError("stippled before the refusal")

    monkeypatch.setattr(S.Stippler, "run", boom)
    rc, err = run(capsys, "image", png, "-o", tmp_path / "o.svg", "--plotter", "--pen-width", "0.0001", *FAST)
    assert rc == 2
    one_line(err, "pen width 0.0001", "stroke points", "--pen-width")
    assert not (tmp_path / "o.svg").exists()


def test_plot_refuses_too_many_stroke_points():
    from lbganim.errors import LbganimError
    from lbganim.plotter.svg import PenLayer, PlotterParams, dot_stroke, plot, stroke_vertices

    # the count is the one dot_stroke gives
    for d, pen in ((0.1, 0.3), (1.0, 0.3), (5.0, 0.05), (12.0, 0.3)):
        assert stroke_vertices([d], pen)[0] == len(dot_stroke(0.0, 0.0, d, pen))
    layer = PenLayer(np.array([[5.0, 5.0], [20.0, 20.0]]), np.array([9.0, 9.0]))
    with pytest.raises(LbganimError, match="stroke points"):
        plot([layer], 30, 30, PlotterParams(plotter=True, pen_width=1e-5))
    assert plot([layer], 30, 30, PlotterParams(plotter=True)).strokes == 2


def test_colour_dot_count_is_checked_before_any_work(tmp_path, capsys, rgb_png):
    rc, err = run(capsys, "image", rgb_png, "-o", tmp_path / "o.png", "--colors", "cmyk", "--size", "0.01", "-q")
    assert rc == 2
    one_line(err, "--size 0.01", "ink", "dots")


def test_huge_palette_is_refused(tmp_path, capsys, rgb_png):
    pal = ",".join(f"#{k:06x}" for k in range(1, 2000))
    rc, err = run(capsys, "image", rgb_png, "-o", tmp_path / "o.png", "--palette", pal, *FAST)
    assert rc == 2
    one_line(err, "1,999 colours", "more than")


def test_workers_far_beyond_the_cores_are_refused(tmp_path, capsys):
    from lbganim.limits import WORKERS_PER_CORE, cores

    n = WORKERS_PER_CORE * cores() + 1
    if n > 1024:
        pytest.skip("more cores than the --workers range")
    clip = tmp_path / "v.mp4"
    write_mp4(clip, [np.repeat(grey()[:, :, None], 3, axis=2)] * 3)
    rc, err = run(capsys, "video", clip, "-o", tmp_path / "o.mp4", "--workers", n, *FAST)
    assert rc == 2
    one_line(err, f"--workers {n}", "cores")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no named pipes")
def test_config_that_is_a_device_or_pipe_is_refused(tmp_path, capsys, png):
    fifo = tmp_path / "cfg.toml"
    os.mkfifo(fifo)
    for cfg in (fifo, "/dev/zero"):
        if not os.path.exists(cfg):
            continue
        rc, err = run(capsys, "image", png, "-o", tmp_path / "o.png", "--config", cfg, *FAST)
        assert rc == 2
        one_line(err, "not a regular file")
    big = tmp_path / "big.toml"
    big.write_text("#" * (2 << 20))
    rc, err = run(capsys, "image", png, "-o", tmp_path / "o.png", "--config", big, *FAST)
    assert rc == 2
    one_line(err, "too large")


# -- messages ---------------------------------------------------------------------------
@pytest.mark.parametrize("cmd", ["image", "meshq", "video"])
def test_bad_option_points_to_the_subcommands_help(tmp_path, capsys, png, cmd):
    rc, err = run(capsys, cmd, png, "-o", tmp_path / "o.png", "--bogus")
    assert rc == 2
    one_line(err, "--bogus", f"see 'lbganim {cmd} --help'")


def test_numpy_warnings_are_one_line(tmp_path, capsys, png, monkeypatch):
    import warnings

    import lbganim.cli.image as I

    def noisy(args):
        with np.errstate(all="warn"):
            np.array([1e300]) * np.array([1e300])
            np.array([0.0]) / np.array([0.0])
        return 0

    monkeypatch.setattr(I, "run", noisy)
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        rc, err = run(capsys, "image", png, "-o", tmp_path / "o.png")
    assert rc == 0
    lines = err.strip().splitlines()
    assert len(lines) == 2 and all(ln.startswith("lbganim image: warning: RuntimeWarning") for ln in lines), err


# -- newcomers --------------------------------------------------------------------------
def test_presets_are_in_the_package_and_taken_by_name(tmp_path, capsys, png, monkeypatch):
    from lbganim.params import PRESETS

    assert sorted(p.name for p in PRESETS.glob("*.toml")) == sorted(p.name for p in (ROOT / "configs").glob("*.toml"))
    monkeypatch.chdir(tmp_path)  # outside the checkout
    for name in ("coarse", "coarse.toml", "configs/coarse.toml"):
        rc, err = run(capsys, "image", png, "-o", tmp_path / "o.npz", "--config", name, "-q")
        assert rc == 0, err
    rc, err = run(capsys, "image", png, "-o", tmp_path / "o.npz", "--config", "nonesuch", "-q")
    assert rc == 2
    one_line(err, "not found", "fine", "coarse")


def test_shipped_samples_are_found_from_any_folder(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name in ("hopper.jpg", "samples/hopper.jpg"):
        rc, err = run(capsys, "image", name, "-o", tmp_path / "h.npz", "--size", "12", "-q")
        assert rc == 0, err
    assert not (tmp_path / "samples").exists()
    for name in ("bump.png", "blob.ply"):
        assert (ROOT / "samples" / name).is_file() and (ROOT / "lbganim" / "samples" / name).is_file()


@surface
def test_mesh_samples_work_as_the_docs_use_them(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc, err = run(capsys, "surface", "blob.ply", "--points", "300", "-o", tmp_path / "b.ply", "-q")
    assert rc == 0, err
    rc, err = run(capsys, "surface", "--height-field", "bump.png", "--height", "40", "--edge-length", "12",
                  "-o", tmp_path / "bump.obj", "-q")
    assert rc == 0, err
    rc, err = run(capsys, "meshq", tmp_path / "b.ply", "--reference", "blob.ply", "--samples", "2000")
    assert rc == 0, err


def test_first_compile_is_announced(tmp_path, monkeypatch):
    """A kernel that numba's cache does not hold yet is announced on a terminal, once it
    is cached it is not."""
    import importlib
    import io

    from lbganim.warmup import announce_compile, uncached_kernels

    (tmp_path / "tiny_kernels.py").write_text(
        "import numba\n\n@numba.njit(cache=True)\ndef twice(x):\n    return 2 * x\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    mod = importlib.import_module("tiny_kernels")
    try:
        assert uncached_kernels(("tiny_kernels",)) == ["tiny_kernels.twice"]

        class Tty(io.StringIO):
            def isatty(self):
                return True

        s = Tty()
        assert announce_compile(("tiny_kernels",), stream=s)
        assert "compiling kernels, first run only" in s.getvalue()
        assert mod.twice(3) == 6
        s = Tty()
        assert not announce_compile(("tiny_kernels",), stream=s) and s.getvalue() == ""
        # not a terminal: nothing said
        quiet = io.StringIO()
        announce_compile(("tiny_kernels",), stream=quiet)
        assert quiet.getvalue() == ""
    finally:
        sys.modules.pop("tiny_kernels", None)


def test_make_setup_compiles_the_kernels():
    text = (ROOT / "Makefile").read_text()
    assert "\nsetup: $(STAMP) warm\n" in text  # make setup (and so make test) warms
    recipe = text[text.index("\nwarm:"):]
    recipe = recipe[:recipe.index("\n\n")]
    assert "-m lbganim.warmup" in recipe
    from lbganim.warmup import KERNEL_MODULES

    shipped = {f"lbganim.kernels.{p.stem}" for p in (ROOT / "lbganim" / "kernels").glob("*.py")
               if not p.stem.startswith("_")}
    assert shipped == set(KERNEL_MODULES)
