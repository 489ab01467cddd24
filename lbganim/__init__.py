"""lbganim: Weighted Linde-Buzo-Gray stippling, coherent from frame to frame.

>>> import lbganim
>>> res = lbganim.stipple_image("samples/hopper.jpg", size=3.0)   # doctest: +SKIP
>>> res.xy, res.diameter, res.id, res.history                    # doctest: +SKIP
"""
__version__ = "0.1.0"

import os as _os

# numba's parallel kernels run on OpenMP (libgomp), whose idle threads spin for a while
# after each parallel loop. On a small machine that spinning takes the cores from the
# threads working beside them (frame decoding and optical flow, the encoder): measured on
# a 2-core render of 30 frames of 1280x720, 25 % less CPU time with passive waiting.
# Read when libgomp starts (the first parallel kernel), so set before; a user's own
# setting wins.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from .errors import LbganimError
from .params import DensityParams, RenderParams, StippleParams
from .stipple import Result, Stippler, stipple_image

__all__ = ["LbganimError", "DensityParams", "RenderParams", "StippleParams", "Result", "Stippler",
           "stipple_image", "__version__"]
