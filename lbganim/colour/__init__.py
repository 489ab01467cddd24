"""Colour stippling: one darkness layer per ink, each stippled by LBG, drawn subtractively.

* :mod:`.separation` - the ink model (transparent filters on white paper), CMYK and palette
  separations, CIE Lab and CIEDE2000, the gamut check;
* :mod:`.still` - a colour still: every ink stippled and relaxed together, drawn and saved;
* :mod:`.video` - a colour video: one coherent animator per ink on one optical flow.
"""
from .separation import (  # noqa: F401
    CMYK, ColourParams, parse_palette, srgb_to_linear, linear_to_srgb, lab, ciede2000,
    separate_cmyk, separate, PaletteTable, coverages, ink_darkness, ink_floors, floor_ink, compensate, reflectance,
    GAMUT_WARN, gamut_error, gamut_warning, _rgb)
from .still import (  # noqa: F401
    dot_coverage, render, ColourResult, ink_params, stipple_colour, relax_classes, quality, blur_sigma, photo_error,
    svg, save_points, split_points)
from .video import (  # noqa: F401
    _Layer, InkDots, ColourAnimator)
