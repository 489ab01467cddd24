"""``lbganim image`` end to end: outputs that parse back, the saved config, precedence,
and one-line errors with exit status 2 for every kind of bad input."""
import subprocess
import sys
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from lbganim.cli import main

W, H = 96, 80
SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture
def image(tmp_path):
    """A 96x80 8-bit grey test image: a horizontal ramp with a dark disc."""
    import imageio.v3 as iio

    yy, xx = np.mgrid[0:H, 0:W]
    g = 0.3 + 0.7 * xx / (W - 1)
    g[(xx - 30) ** 2 + (yy - 40) ** 2 < 15 ** 2] = 0.1
    path = tmp_path / "in.png"
    iio.imwrite(path, np.round(g * 255).astype(np.uint8))
    return path


def run(*args):
    """main() as the shell would see it: (exit status); a raised exception is a failure."""
    try:
        return main(["image", *map(str, args)])
    except SystemExit as e:  # argparse
        return e.code
    except Exception as e:  # would be a traceback on the command line
        pytest.fail(f"lbganim {' '.join(map(str, args))} raised {type(e).__name__}: {e}")


def no_part_files(folder):
    left = [p for p in Path(folder).rglob("*") if ".part" in p.name]
    assert not left, f"temporary files left behind: {left}"


def load_npz(path):
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


# -- outputs ---------------------------------------------------------------------------------
def test_png_svg_npz_parse_back(tmp_path, image, capsys):
    out = tmp_path / "out"
    rc = run(image, "-o", out / "a.png", "-o", out / "a.svg", "-o", out / "a.npz",
             "--size", "5", "--scale", "2.5")
    assert rc == 0
    assert "dots" in capsys.readouterr().out

    z = load_npz(out / "a.npz")
    n = len(z["id"])
    assert n > 50
    assert z["xy"].dtype == np.float64 and z["xy"].shape == (n, 2)
    assert z["diameter"].dtype == np.float64 and z["diameter"].shape == (n,)
    assert z["id"].dtype == np.int64 and len(np.unique(z["id"])) == n
    for k, v in (("width", W), ("height", H)):
        assert z[k].shape == () and np.issubdtype(z[k].dtype, np.integer) and int(z[k]) == v
    assert np.all(z["xy"] >= 0) and np.all(z["xy"] <= (W, H))
    assert np.all(z["diameter"] == 5.0)

    root = ET.parse(out / "a.svg").getroot()
    assert root.tag == SVG + "svg"
    assert root.get("viewBox") == f"0 0 {W} {H}"
    circles = list(root.iter(SVG + "circle"))
    assert len(circles) == n
    cxy = np.array([[float(c.get("cx")), float(c.get("cy"))] for c in circles])
    r = np.array([float(c.get("r")) for c in circles])
    np.testing.assert_allclose(cxy, z["xy"], atol=1e-3)
    np.testing.assert_allclose(r, z["diameter"] / 2, atol=1e-3)

    import imageio.v3 as iio

    png = iio.imread(out / "a.png")
    assert png.shape[:2] == (round(H * 2.5), round(W * 2.5))
    assert png.dtype == np.uint8 and png.min() < 50 and png.max() == 255
    # the drawing's tone follows the dots' ink (dots barely overlap at convergence)
    ink_fraction = (np.pi / 4 * z["diameter"] ** 2).sum() / (W * H)
    drawn = 1.0 - png.astype(np.float64).mean() / 255.0
    assert drawn == pytest.approx(ink_fraction, rel=0.15)
    no_part_files(tmp_path)


def test_config_file_written_and_reproduces_points(tmp_path, image):
    a = tmp_path / "a.npz"
    assert run(image, "-o", a, "--size", "4.5", "--seed", "7", "--size-model", "greyscale",
               "--size-min", "3", "--size-max", "6", "-q") == 0
    cfg = tmp_path / "a.config.toml"
    assert cfg.exists()
    data = tomllib.loads(cfg.read_text())
    assert data["stipple"]["seed"] == 7 and data["stipple"]["size_model"] == "greyscale"
    assert data["stipple"]["size_max"] == 6.0
    b = tmp_path / "b.npz"
    assert run(image, "-o", b, "--config", cfg, "-q") == 0
    za, zb = load_npz(a), load_npz(b)
    for k in ("xy", "diameter", "id"):
        assert np.array_equal(za[k], zb[k]), k
    assert tomllib.loads((tmp_path / "b.config.toml").read_text()) == data
    no_part_files(tmp_path)


def test_no_config_file_flag(tmp_path, image):
    assert run(image, "-o", tmp_path / "a.svg", "--size", "6", "--no-config-file", "-q") == 0
    assert not (tmp_path / "a.config.toml").exists()


def test_precedence_cli_over_config_over_defaults(tmp_path, image):
    cfg = tmp_path / "preset.toml"
    cfg.write_text("[stipple]\nsize = 6.0\nseed = 3\n\n[render]\nscale = 0.5\n")
    # config over defaults (default size 4, scale 1)
    assert run(image, "-o", tmp_path / "c.npz", "-o", tmp_path / "c.png", "--config", cfg, "-q") == 0
    assert np.all(load_npz(tmp_path / "c.npz")["diameter"] == 6.0)
    import imageio.v3 as iio

    assert iio.imread(tmp_path / "c.png").shape[:2] == (H // 2, W // 2)
    used = tomllib.loads((tmp_path / "c.config.toml").read_text())
    assert used["stipple"]["seed"] == 3 and used["stipple"]["lower"] == 0.7  # default kept
    # CLI over config
    assert run(image, "-o", tmp_path / "d.npz", "--config", cfg, "--size", "8", "-q") == 0
    assert np.all(load_npz(tmp_path / "d.npz")["diameter"] == 8.0)
    used = tomllib.loads((tmp_path / "d.config.toml").read_text())
    assert used["stipple"]["size"] == 8.0 and used["stipple"]["seed"] == 3
    assert used["render"]["scale"] == 0.5


def test_target_points_flag(tmp_path, image):
    assert run(image, "-o", tmp_path / "p.npz", "--points", "300", "-q") == 0
    assert abs(len(load_npz(tmp_path / "p.npz")["id"]) - 300) <= 3


def test_blank_image_warns_but_works(tmp_path, capsys):
    import imageio.v3 as iio

    path = tmp_path / "white.png"
    iio.imwrite(path, np.full((64, 64), 255, np.uint8))
    assert run(path, "-o", tmp_path / "w.npz", "--size", "3", "-q") == 0
    err = capsys.readouterr().err
    assert "blank" in err and "Traceback" not in err
    assert len(load_npz(tmp_path / "w.npz")["id"]) >= 1


def test_blank_image_with_big_dots_works(tmp_path, capsys):
    """Valid input: all white with dots bigger than the whole image's ink. The stippler
    removes its only point and then fails with 'no points left to stipple with'."""
    import imageio.v3 as iio

    path = tmp_path / "white.png"
    iio.imwrite(path, np.full((32, 32), 255, np.uint8))
    rc = run(path, "-o", tmp_path / "w.npz", "-o", tmp_path / "w.png", "--size", "8", "-q")
    err = capsys.readouterr().err
    assert rc == 0, err
    assert (tmp_path / "w.npz").exists() and (tmp_path / "w.png").exists()


def test_python_dash_m_entry_point(tmp_path, image):
    out = tmp_path / "s.npz"
    p = subprocess.run([sys.executable, "-m", "lbganim", "image", str(image), "-o", str(out),
                        "--size", "6", "-q"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert len(load_npz(out)["id"]) > 20
    p = subprocess.run([sys.executable, "-m", "lbganim", "image", str(tmp_path / "missing.png"),
                        "-o", str(out)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr
    assert "missing.png" in p.stderr


# -- bad input -------------------------------------------------------------------------------
def make_bad(tmp_path, image, kind):
    """Arguments for one bad invocation and a regex its message must match."""
    out = tmp_path / "out" / "x.png"
    if kind == "missing file":
        return [tmp_path / "nope.png", "-o", out], r"not found.*nope\.png"
    if kind == "empty file":
        (tmp_path / "empty.png").write_bytes(b"")
        return [tmp_path / "empty.png", "-o", out], r"empty.*empty\.png"
    if kind == "directory":
        (tmp_path / "adir.png").mkdir()
        return [tmp_path / "adir.png", "-o", out], r"directory.*adir\.png"
    if kind == "text named .png":
        (tmp_path / "text.png").write_text("this is not an image\n")
        return [tmp_path / "text.png", "-o", out], r"cannot read image.*text\.png"
    if kind == "zero size":
        return [image, "-o", out, "--size", "0"], r"size"
    if kind == "negative size":
        return [image, "-o", out, "--size", "-3"], r"size"
    if kind == "lower >= upper":
        return [image, "-o", out, "--lower", "1.2", "--upper", "1.1"], r"lower.*upper"
    if kind == "lower == upper":
        return [image, "-o", out, "--lower", "1.0", "--upper", "1.0"], r"lower.*upper"
    if kind == "unknown config key":
        cfg = tmp_path / "k.toml"
        cfg.write_text("[stipple]\nsizes = 3.0\n")
        return [image, "-o", out, "--config", cfg], r"unknown config key stipple\.sizes"
    if kind == "unknown config section":
        cfg = tmp_path / "s.toml"
        cfg.write_text("[stippel]\nsize = 3.0\n")
        return [image, "-o", out, "--config", cfg], r"unknown config section.*stippel"
    if kind == "bad toml":
        cfg = tmp_path / "b.toml"
        cfg.write_text("[stipple\nsize = = 3\n")
        return [image, "-o", out, "--config", cfg], r"not valid TOML"
    if kind == "config wrong type":
        cfg = tmp_path / "t.toml"
        cfg.write_text('[stipple]\nsize = "big"\n')
        return [image, "-o", out, "--config", cfg], r"stipple\.size"
    if kind == "config out of range":
        cfg = tmp_path / "r.toml"
        cfg.write_text("[stipple]\nsize = -2.0\n")
        return [image, "-o", out, "--config", cfg], r"stipple\.size"
    if kind == "missing config":
        return [image, "-o", out, "--config", tmp_path / "none.toml"], r"config file not found"
    if kind == "unknown output extension":
        return [image, "-o", tmp_path / "out" / "x.jpg"], r"\.jpg"
    if kind == "no output extension":
        return [image, "-o", tmp_path / "out" / "x"], r"unknown output type"
    if kind == "unwritable output folder":
        (tmp_path / "afile").write_text("a file, not a folder")
        return [image, "-o", tmp_path / "afile" / "x.png", "--size", "8"], r"afile"
    if kind == "map model without map":
        return [image, "-o", out, "--size-model", "map"], r"size_map"
    raise AssertionError(kind)


BAD = ["missing file", "empty file", "directory", "text named .png", "zero size", "negative size",
       "lower >= upper", "lower == upper", "unknown config key", "unknown config section",
       "bad toml", "config wrong type", "config out of range", "missing config",
       "unknown output extension", "no output extension", "unwritable output folder",
       "map model without map"]


@pytest.mark.parametrize("kind", BAD)
def test_bad_input_exit_2_one_line(tmp_path, image, capsys, kind):
    import re

    args, pattern = make_bad(tmp_path, image, kind)
    capsys.readouterr()
    rc = run(*args)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("lbganim image: error:")
    assert re.search(pattern, lines[0]), lines[0]
    # nothing was written: no outputs, no config file, no temporary files
    out = tmp_path / "out"
    assert not out.exists() or not any(out.iterdir())
    no_part_files(tmp_path)


@pytest.mark.parametrize("args,word", [
    (["--size-model", "wobbly"], "invalid choice"),
    (["--size", "abc"], "invalid float"),
    (["--points", "1.5"], "invalid int"),
])
def test_argparse_errors_exit_2(tmp_path, image, capsys, args, word):
    rc = run(image, "-o", tmp_path / "x.png", *args)
    err = capsys.readouterr().err
    assert rc == 2 and word in err and "Traceback" not in err
    assert not (tmp_path / "x.png").exists()


def test_missing_output_flag_exits_2(image, capsys):
    assert run(image) == 2
    assert "-o" in capsys.readouterr().err


def test_failed_write_leaves_no_partial_file(tmp_path, image, monkeypatch, capsys):
    """A disk that fills half-way through the PNG: one line, exit 2, the target never
    appears and the temp file is gone."""
    import errno

    from lbganim.io import sinks
    from lbganim.io.atomic import atomic_path

    def full(path, data):
        with atomic_path(path) as tmp:
            tmp.write_bytes(data[: len(data) // 2])
            raise OSError(errno.ENOSPC, "No space left on device", str(tmp))

    monkeypatch.setattr(sinks, "write_bytes", full)
    out = tmp_path / "o"
    rc = run(image, "-o", out / "a.npz", "-o", out / "a.png", "--size", "8", "-q")
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "No space left on device" in err
    assert not (out / "a.png").exists()
    no_part_files(tmp_path)


def test_existing_output_replaced_atomically(tmp_path, image):
    target = tmp_path / "a.svg"
    target.write_text("old")
    assert run(image, "-o", target, "--size", "6", "-q") == 0
    assert ET.parse(target).getroot().tag == SVG + "svg"
    no_part_files(tmp_path)


def test_absurdly_small_dots_are_refused_before_any_work(tmp_path, capsys):
    from lbganim.cli import main

    img = tmp_path / "in.png"
    import imageio.v3 as iio
    import numpy as np

    iio.imwrite(img, np.zeros((400, 400), np.uint8))
    assert main(["image", str(img), "-o", str(tmp_path / "out.png"), "--size", "0.01", "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "larger size" in err
    assert not (tmp_path / "out.png").exists()


def test_the_program_entry_returns_mains_status_with_its_objects_frozen(image, tmp_path, monkeypatch):
    """``lbganim`` (console script, ``python -m``) is :func:`command`: main's exit status,
    the output complete, and the objects left out of the exit's collections."""
    import gc

    from lbganim.cli import command

    entry = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())["project"]["scripts"]
    assert entry["lbganim"] == "lbganim.cli:command"
    out = tmp_path / "o.png"
    monkeypatch.setattr(sys, "argv", ["lbganim", "image", str(image), "-o", str(out), "-q"])
    try:
        assert command() == 0
        assert gc.get_freeze_count() > 0
    finally:
        gc.unfreeze()
    assert out.stat().st_size > 0
    monkeypatch.setattr(sys, "argv", ["lbganim", "image", str(tmp_path / "missing.png"), "-o", str(out)])
    try:
        assert command() == 2
    finally:
        gc.unfreeze()
