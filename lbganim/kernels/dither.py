"""Error diffusion of a dot-count density: the sites of a stippler's starting set.

One serial pass (the result does not depend on the thread count): serpentine
Floyd-Steinberg over the expected dots per pixel, no error lost at the borders but the
last pixel's, with the threshold and each site's place in its pixel drawn from a
counter-based hash of the seed, so a flat area gives no lattice.
"""
import numpy as np

from ._jit import jit
from .lbg import _hash01


@jit
def diffuse(q, seed, jitter, out):
    """Sites of the error diffusion of ``q``; returns how many were written.

    Parameters
    ----------
    q : float32 (H, W)
        Expected dots per pixel (>= 0, finite; C-contiguous); the error is carried in
        float64.
    seed : int >= 0
        Seeds the threshold noise and the sites' places in their pixels.
    jitter : float in [0, 0.5)
        Half-width of the uniform noise on the threshold 1/2.
    out : float64 (M, 2)
        Written with the sites (x, y) in pixel coordinates (pixel (r, c) covers
        [c, c + 1) x [r, r + 1)), in scan order; at most M (the rest are not written).
    """
    h, w = q.shape
    err = np.zeros((2, w + 2))
    n = 0
    cap = out.shape[0]
    for y in range(h):
        cur = err[y & 1]
        nxt = err[(y + 1) & 1]
        nxt[:] = 0.0
        if y & 1 == 0:
            x, stop, dx = 0, w, 1
        else:
            x, stop, dx = w - 1, -1, -1
        while x != stop:
            k = y * w + x
            v = q[y, x] + cur[x + 1]
            if v >= 0.5 + jitter * (2.0 * _hash01(seed, k, 0) - 1.0):
                v -= 1.0
                if n < cap:
                    out[n, 0] = x + _hash01(seed, k, 1)
                    out[n, 1] = y + _hash01(seed, k, 2)
                n += 1
            # Floyd-Steinberg's weights; a neighbour outside the picture passes its share to
            # the pixel below (on the last row: all of it ahead), so no ink leaves at a border
            ahead = 0 <= x + dx < w
            behind = 0 <= x - dx < w
            if y + 1 < h:
                down = 5.0 / 16.0
                if ahead:
                    cur[x + 1 + dx] += v * (7.0 / 16.0)
                    nxt[x + 1 + dx] += v * (1.0 / 16.0)
                else:
                    down += 8.0 / 16.0
                if behind:
                    nxt[x + 1 - dx] += v * (3.0 / 16.0)
                else:
                    down += 3.0 / 16.0
                nxt[x + 1] += v * down
            elif ahead:
                cur[x + 1 + dx] += v
            x += dx
    return n
