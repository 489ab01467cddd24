"""The density floor of colour stipples is shared by the inks: white paper gets the floor
dots of one black stipple, not one floor per ink (a speckle of every colour)."""
import numpy as np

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


def test_the_floor_of_each_ink_is_its_share_of_epsilon():
    cov = np.zeros((8, 8), np.float32)
    for colors, k in (("cmyk", 4), ("black", 1)):
        rho = C.ink_darkness(cov, C.ColourParams(colors=colors), DensityParams(epsilon=0.01))
        assert np.allclose(rho, 0.01 / k)
    rho = C.ink_darkness(cov, C.ColourParams(palette="#ff0000,#000000"), DensityParams(epsilon=0.01))
    assert np.allclose(rho, 0.005)
