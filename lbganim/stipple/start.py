"""The dither start: a starting set with about the expected dot count, placed by error
diffusion of the density, for the LBG iterations to correct (an input to Algorithm 1, as
the paper's single random point is).

From one point the count doubles every iteration: cheap, but the last doublings overshoot
the tone count (on a 190k-dot photograph by 9%) and leave every cell where it entered the
hysteresis band from above, which the refine iterations then work off at the full count.
Error diffusion puts about the right number of dots in every neighbourhood at once; LBG
then only moves them and splits or removes the few that are off.
"""
from __future__ import annotations

import math

import numpy as np

from ..kernels import dither as D
from ..params import StippleParams
from .sizes import focus_radius, ink

#: noise on the diffusion threshold (half-width): breaks the regular patterns error
#: diffusion draws in flat areas
THRESHOLD_JITTER = 0.25


def dither_start(st, seed: int) -> None:
    """Give the stippler ``st`` the dither start: the error diffusion of its density into
    about the expected dot count (``params.points`` if set), ids from ``st.next_id``, the
    hysteresis at iteration ``params.dither_ramp_start``. Reproducible from ``seed`` and
    the step counter. Less than half a dot's ink in the whole picture: one random point."""
    p = st.params
    key = int(np.random.default_rng([seed, st.step_counter, 1]).integers(2 ** 62))
    q = expected_dots(st.rho, p, size_scale=st.size_scale, size_map=st.size_map, count=p.points)
    xy = dither_points(q, key)
    if len(xy) == 0:
        st.init_random(1, seed)
        return
    st.set_points(xy, np.arange(st.next_id, st.next_id + len(xy), dtype=np.int64))
    st.schedule_iteration = p.dither_ramp_start
    st.dithered = True


def expected_dots(rho: np.ndarray, params: StippleParams, *, size_scale: float = 1.0,
                  size_map: np.ndarray | None = None, count: int = 0) -> np.ndarray:
    """float32 (H, W): the dots each pixel's darkness asks for (its darkness over the ink
    of the dot its size model gives it there); ``count`` > 0: proportional to the
    darkness, ``count`` in all."""
    r = np.asarray(rho, np.float32)
    if count:
        return r * np.float32(count / max(float(r.sum(dtype=np.float64)), 1e-300))
    p = params
    lo, hi = p.size_min * size_scale, p.size_max * size_scale
    if p.size_model == "constant":
        return r * np.float32(1.0 / float(ink(np.float64(p.size * size_scale))))
    if p.size_model == "greyscale":
        d = lo + np.sqrt(np.clip(r, 0.0, 1.0)) * (hi - lo)
    elif p.size_model == "radial":
        h, w = r.shape
        fx, fy, radius = focus_radius(p, w, h)
        yy, xx = np.ogrid[:h, :w]
        d = lo + np.clip(np.hypot(xx + 0.5 - fx, yy + 0.5 - fy) / radius, 0.0, 1.0) * (hi - lo)
    elif p.size_model == "map" and size_map is not None and np.shape(size_map) == r.shape:
        d = lo + np.clip(np.asarray(size_map, np.float64), 0.0, 1.0) * (hi - lo)
    else:  # variance: a cell's size depends on its extent; the middle size
        d = np.float64(0.5 * (lo + hi))
    return (r / ink(d)).astype(np.float32)


def dither_points(q: np.ndarray, seed: int) -> np.ndarray:
    """float64 (N, 2): the error diffusion of ``q`` (float32 (H, W), expected dots per
    pixel), reproducible from ``seed`` (>= 0) whatever the thread count."""
    q = np.ascontiguousarray(q, np.float32)
    h, w = q.shape
    cap = int(math.ceil(float(q.sum(dtype=np.float64)))) + h + w + 16
    out = np.empty((cap, 2))
    n = D.diffuse(q, int(seed), THRESHOLD_JITTER, out)
    if n > cap:  # not seen: the diffusion loses error at the borders, never gains
        out = np.empty((n, 2))
        D.diffuse(q, int(seed), THRESHOLD_JITTER, out)
    return out[:n]
