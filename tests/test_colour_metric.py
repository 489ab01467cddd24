"""How colour is measured (docs/plotters-colour.md): the picture and its colour stipple,
both blurred in linear light (sigma 1 % of the shorter side, at least 2 px), compared by
mean CIEDE2000. A code-value blur is shown for comparison only: it cannot score a stipple
that is right in light."""
import numpy as np
import pytest

from lbganim import colour as C
from lbganim.params import DensityParams, StippleParams
from lbganim.stipple import ink


def _picture(h=120, w=160):
    """Smooth saturated colours on the left, a light neutral grey (sRGB 0.88) on the right."""
    y, x = np.mgrid[0:h, 0:w] / h
    img = np.stack([0.5 + 0.45 * np.sin(6 * x + 1), 0.5 + 0.45 * np.cos(5 * y + 3 * x), 0.3 + 0.6 * x * y], -1)
    img[:, w // 2:] = 0.88
    return (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)


def test_blur_sigma():
    assert C.blur_sigma(600, 512) == pytest.approx(5.12)
    assert C.blur_sigma(120, 160) == 2.0  # at least 2 px


@pytest.fixture(scope="module")
def stipple():
    img = _picture()
    dp = DensityParams()
    return img, dp, C.stipple_colour(img, C.ColourParams(colors="cmyk"), StippleParams(size=2.5), dp)


def test_colour_picture_within_5_in_linear_light(stipple):
    img, _, res = stipple
    lin = C.photo_error(img, res)
    assert lin <= 5.0, lin
    assert C.photo_error(img, res, code_values=True) > lin  # the dots are right in light, not in code


def test_light_neutral_background_is_black_ink_alone(stipple):
    """The grey half is printed in black: the colour inks put no more there than the
    density floor (without grey replacement each would cover 0.2 of it: a speckle)."""
    img, dp, res = stipple
    h, w = img.shape[:2]
    m = 10
    area = (h - 2 * m) * (w // 2 - 2 * m)
    for r, (name, _) in zip(res.layers, C.CMYK):
        x, y = r.xy.T
        grey = (x > w // 2 + m) & (x < w - m) & (y > m) & (y < h - m)
        got = ink(r.diameter[grey]).sum() / area
        if name == "black":
            assert got > 0.1  # 1 - lin(0.88) = 0.25 of black
        else:
            assert got <= dp.epsilon, (name, got)


def test_flat_grey_code_value_blur_cannot_score_a_right_stipple():
    """A flat grey v: the dots cover 1 - lin(v) (right in light, the linear blur agrees);
    a code-value blur sees 1 - coverage = lin(v) as the code value, far darker."""
    img = np.full((64, 64, 3), 128, np.uint8)
    res = C.stipple_colour(img, C.ColourParams(colors="black"), StippleParams(size=2.5), DensityParams())
    cov = C.dot_coverage(res.layers[0])[8:-8, 8:-8].mean()
    assert cov == pytest.approx(1 - C.srgb_to_linear(np.array(128 / 255)), abs=0.04)
    assert C.photo_error(img, res) < 3.0
    assert C.photo_error(img, res, code_values=True) > 8.0  # anti-aliased edges: not all 0 or 1
