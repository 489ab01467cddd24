"""The density floor of colour stipples: white paper gets the floor dots of one black
stipple, not one floor per ink (a speckle of every colour), and nearly all of them in the
darkest ink (black in CMYK); the other inks keep a token floor."""
import numpy as np
import pytest

from lbganim import colour as C
from lbganim.params import DensityParams, StippleParams
from lbganim.stipple import Stippler, ink


def test_white_paper_gets_one_floor_of_dots_across_all_inks():
    white = np.ones((96, 128, 3))
    dp = DensityParams(epsilon=0.02)
    sp = StippleParams(size=2.0)
    res = C.stipple_colour(white, C.ColourParams(colors="cmyk"), sp, dp)
    colour_ink = sum(ink(r.diameter).sum() for r in res.layers)
    black = Stippler(np.full((96, 128), 0.02, np.float32), sp)
    black.run()
    black_ink = ink(black.result().diameter).sum()
    # the whole floor is 0.02 x 96 x 128 = 246 px^2 of ink: the same for both, within a dot
    assert abs(colour_ink - black_ink) <= 2 * ink(np.array([2.0]))[0] + 0.05 * black_ink, (colour_ink, black_ink)


def test_the_floor_goes_to_the_darkest_ink_the_others_keep_a_token():
    cov = np.zeros((8, 8), np.float32)
    dp = DensityParams(epsilon=0.01)
    for cp, dark in ((C.ColourParams(colors="cmyk"), 3), (C.ColourParams(palette="#ff0000,#000000"), 1),
                     # no black pen: the lowest luminance, the red (Y 0.159 < blue 0.168 < yellow 0.93)
                     (C.ColourParams(palette="#ffff00,#1f77b4,#d62728"), 2)):
        k = len(cp.inks())
        assert C.floor_ink(cp) == dark
        floors = [float(C.ink_darkness(cov, cp, dp, j)[0, 0]) for j in range(k)]
        assert sum(floors) == pytest.approx(0.01, rel=1e-6)  # one epsilon over all the inks
        assert floors[dark] == pytest.approx(0.01 * (1 - C.separation.TOKEN_FLOOR * (k - 1)), rel=1e-6)
        for j in range(k):
            if j != dark:  # a token, but a floor: every cell stays bounded
                assert 0 < floors[j] <= 0.01 * C.separation.TOKEN_FLOOR * (1 + 1e-6), (cp, floors)
    # a 32-pen palette keeps at most a tenth of epsilon in its tokens
    pens = ",".join(f"#{8 * j:02x}{255 - 4 * j:02x}40" for j in range(32))
    floors = C.ink_floors(C.ColourParams(palette=pens), dp)
    assert floors.sum() == pytest.approx(0.01) and floors.max() >= 0.009 and floors.min() > 0


def test_single_ink_keeps_the_whole_floor():
    cov = np.linspace(0, 1, 64, dtype=np.float32).reshape(8, 8) ** 3
    dp = DensityParams(epsilon=0.01, gamma=1.3)
    rho = C.ink_darkness(cov, C.ColourParams(colors="black"), dp, 0)
    assert np.array_equal(rho, np.maximum(C.compensate(np.power(cov, np.float32(1.3))), np.float32(0.01)))


@pytest.mark.parametrize("cp, dark", [(C.ColourParams(colors="cmyk"), 3),
                                      (C.ColourParams(palette="#d62728,#1f77b4,#202020"), 2)])
def test_white_papers_floor_dots_are_nearly_all_the_darkest_inks(cp, dark):
    """The issue: on white paper three quarters of a CMYK floor were cyan, magenta and
    yellow dots. Now the colour inks' floor dots are a small bounded share, at least one each."""
    white = np.ones((128, 160, 3))
    sp = StippleParams(size=2.0)
    res = C.stipple_colour(white, cp, sp, DensityParams(epsilon=0.02))
    dots = [len(r) for r in res.layers]
    assert all(n >= 1 for n in dots), dots
    others = sum(dots) - dots[dark]
    assert others <= 0.05 * sum(dots), dots  # the tokens: 1 % of the floor an ink, plus a dot
    for r in res.layers:  # no degenerate cell: every dot inside the paper, carrying its size
        assert np.all((r.xy >= 0) & (r.xy <= [160, 128])) and np.all(r.diameter > 0)
