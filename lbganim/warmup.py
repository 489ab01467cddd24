"""Compile (or load from the cache) every kernel on a tiny input before a progress bar starts."""
import functools

import numpy as np


@functools.cache
def warmup():
    from .params import StippleParams
    from .render import raster
    from .stipple import Stippler, density_tables

    rho = np.full((8, 8), 0.5, np.float32)
    st = Stippler(rho, StippleParams(size=2.0, max_iterations=3, relax_iterations=1))
    res = st.run()
    raster(res.xy, res.diameter, 8, 8)
    density_tables(rho, st.params, parallel=False)  # an animation's, made on its prefetch thread
