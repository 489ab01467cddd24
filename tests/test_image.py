"""The one reader (lbganim.io.image): orientation, CMYK, depth, palette, alpha, and the same
picture for ``lbganim image`` and ``lbganim video``."""
import numpy as np
import pytest
from PIL import Image

from lbganim import density as D
from lbganim.cli import main
from lbganim.errors import LbganimError
from lbganim.io.image import LUMA, grey_u8, read_header, read_image, to_grey, to_rgb_u8
from lbganim.io.frames import open_source
from lbganim.io.points import load_points


def picture(h=20, w=40):
    """Not symmetric under any flip or rotation: a ramp in x, a dark corner block."""
    yy, xx = np.mgrid[0:h, 0:w]
    g = 40 + 200 * xx / (w - 1)
    g[: h // 3, : w // 4] = 10
    rgb = np.stack([g, 0.8 * g, 0.6 * g + 30], axis=-1)
    return np.clip(np.round(rgb), 0, 255).astype(np.uint8)


@pytest.mark.parametrize("orientation", [3, 6, 8])
def test_exif_orientation_applied_by_both_commands(tmp_path, orientation):
    rgb = picture()
    ex = Image.Exif()
    ex[0x0112] = orientation
    path = tmp_path / "phone.jpg"
    Image.fromarray(rgb).save(path, exif=ex, quality=100, subsampling=0)
    shown = np.asarray(Image.open(path).transpose(
        {3: Image.Transpose.ROTATE_180, 6: Image.Transpose.ROTATE_270,
         8: Image.Transpose.ROTATE_90}[orientation]))
    img = read_image(path)
    assert img.shape == shown.shape
    assert np.abs(img.astype(int) - shown).max() <= 2
    assert (read_header(path).width, read_header(path).height) == (img.shape[1], img.shape[0])
    (_, frame), = list(open_source(path))  # the `video` reader: the same picture
    np.testing.assert_array_equal(frame, img)


def test_cmyk_jpeg_is_not_read_as_alpha(tmp_path):
    rgb = picture()
    Image.fromarray(rgb).save(tmp_path / "rgb.jpg", quality=95)
    Image.fromarray(rgb).convert("CMYK").save(tmp_path / "cmyk.jpg", quality=95)
    a, b = read_image(tmp_path / "rgb.jpg"), read_image(tmp_path / "cmyk.jpg")
    assert b.shape == a.shape == rgb.shape
    assert abs(float(to_grey(a).mean()) - float(to_grey(b).mean())) < 0.03
    outs = []
    for name in ("rgb", "cmyk"):
        out = tmp_path / f"{name}.npz"
        assert main(["image", str(tmp_path / f"{name}.jpg"), "-o", str(out), "--size", "2", "-q",
                     "--no-config-file"]) == 0
        outs.append(len(load_points(out)["id"]))
    assert abs(outs[0] - outs[1]) <= 0.05 * outs[0]


def test_depths_palette_alpha(tmp_path):
    import cv2

    rgb16 = (picture().astype(np.uint16) * 257)
    rgb16[0, 0] = (65535, 0, 12850)
    cv2.imwrite(str(tmp_path / "c16.png"), rgb16[..., ::-1])
    img = read_image(tmp_path / "c16.png")
    assert img.dtype == np.uint16 and tuple(img[0, 0]) == (65535, 0, 12850)
    Image.fromarray(picture()).convert("P").save(tmp_path / "pal.png")
    pal = read_image(tmp_path / "pal.png")
    assert pal.shape[:2] == (20, 40) and pal.shape[2] in (3, 4)
    assert abs(float(to_grey(pal).mean()) - float(to_grey(picture()).mean())) < 0.02
    rgba = np.dstack([picture(), np.zeros((20, 40), np.uint8)])  # transparent: white
    Image.fromarray(rgba).save(tmp_path / "clear.png")
    assert float(to_grey(read_image(tmp_path / "clear.png")).min()) == 1.0
    f = np.linspace(0, 1, 40, dtype=np.float32)[None].repeat(20, 0)
    cv2.imwrite(str(tmp_path / "f.tiff"), f)
    np.testing.assert_allclose(to_grey(read_image(tmp_path / "f.tiff")), f)


def test_one_grey_conversion():
    rgb = np.random.default_rng(0).integers(0, 256, (30, 30, 3), dtype=np.uint8)
    ref = (rgb.astype(np.float64) @ np.array(LUMA)) / 255.0
    np.testing.assert_allclose(to_grey(rgb), ref, atol=1e-6)
    # the 8-bit grey the flow and the darkness table use: the same weights, rounded
    assert np.abs(grey_u8(rgb).astype(int) - np.round(ref * 255)).max() <= 1
    np.testing.assert_array_equal(grey_u8(to_rgb_u8(rgb[..., 0])), rgb[..., 0])
    rho, g = D.frame_density(rgb)
    np.testing.assert_array_equal(g, grey_u8(rgb))
    np.testing.assert_allclose(rho, D.darkness(g / np.float32(255.0)), atol=1e-6)
    for dp in (D.DensityParams(gamma=1.7), D.DensityParams(invert=True)):  # the table, exactly
        rho, g = D.frame_density(rgb, dp)
        assert rho.dtype == np.float32 and np.array_equal(rho, D.darkness_table(dp)[g])


def test_nan_frames_refused_by_video_as_by_image(tmp_path, capsys):
    import cv2

    f = np.full((24, 24), np.nan, np.float32)
    cv2.imwrite(str(tmp_path / "nan.tiff"), f)
    for cmd in (["image", str(tmp_path / "nan.tiff"), "-o", str(tmp_path / "a.png")],
                ["video", str(tmp_path / "nan.tiff"), "-o", str(tmp_path / "a.gif")]):
        assert main(cmd + ["-q"]) == 2
        err = capsys.readouterr().err
        assert "NaN or infinite" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "a.gif").exists() and not (tmp_path / "a.png").exists()


def test_to_rgb_u8_rejects_non_finite():
    with pytest.raises(LbganimError):
        to_rgb_u8(np.array([[np.inf, 0.0]]))


def test_sample_ships_inside_the_package():
    import tomllib
    from pathlib import Path

    import lbganim
    from lbganim.io.image import sample

    p = sample()
    assert p.parent == Path(lbganim.__file__).parent / "samples" and read_image(p).shape == (600, 512, 3)
    meta = tomllib.loads((Path(lbganim.__file__).parents[1] / "pyproject.toml").read_text())
    assert "samples/*.jpg" in meta["tool"]["setuptools"]["package-data"]["lbganim"]
    with pytest.raises(LbganimError, match="missing"):
        sample("no-such.jpg")


def test_paper_lbg_leaves_the_callers_params():
    from lbganim.evaluation.common import paper_lbg
    from lbganim.params import StippleParams
    from lbganim.stipple import Stippler

    p = StippleParams(size=6.0, tolerance=0.01)
    st = Stippler(np.full((24, 24), 0.5, np.float32), p)
    paper_lbg(st, tolerance=0.0)
    assert st.params is p
