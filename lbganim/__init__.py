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

__all__ = ["LbganimError", "DensityParams", "RenderParams", "StippleParams", "Result", "Stippler",
           "stipple_image", "__version__"]

#: where the lazy names of the package live. Imported on first use: importing the stippler
#: imports numba (0.4 s), which ``lbganim --help`` does not need, and a parallel render starts
#: its workers' forkserver before it (both import at once on two cores)
_LAZY = {"DensityParams": "params", "RenderParams": "params", "StippleParams": "params",
         "Result": "stipple", "Stippler": "stipple", "stipple_image": "stipple"}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
