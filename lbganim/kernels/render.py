"""Anti-aliased disk splatting (one ``cv2.circle`` call per dot from Python is too slow for video frames)."""
import numba
import numpy as np

from ._jit import jit, pjit

BAND = 16  # output rows per work item


@jit
def band_index(xy, radius, start):
    """Counting sort of dot-band pairs: the dots touching output rows [b*BAND, (b+1)*BAND).

    ``start`` int64 (n_bands + 1,) is written; returns the int64 dot list (dots of band
    b are ``order[start[b]:start[b+1]]``), in dot order so the result is deterministic.
    """
    n_bands = start.shape[0] - 1
    count = np.zeros(n_bands, np.int64)
    for i in range(xy.shape[0]):
        b0 = max(int((xy[i, 1] - radius[i] - 1.0) // BAND), 0)
        b1 = min(int((xy[i, 1] + radius[i] + 1.0) // BAND), n_bands - 1)
        for b in range(b0, b1 + 1):
            count[b] += 1
    start[0] = 0
    for b in range(n_bands):
        start[b + 1] = start[b] + count[b]
        count[b] = start[b]
    order = np.empty(start[n_bands], np.int64)
    for i in range(xy.shape[0]):
        b0 = max(int((xy[i, 1] - radius[i] - 1.0) // BAND), 0)
        b1 = min(int((xy[i, 1] + radius[i] + 1.0) // BAND), n_bands - 1)
        for b in range(b0, b1 + 1):
            order[count[b]] = i
            count[b] += 1
    return order


@numba.njit(cache=True, nogil=True, inline="always")
def _to_u8(v):
    """float32 [0, 1] -> uint8 as ``(v * 255.0 + 0.5).astype(np.uint8)`` does in NumPy
    (float32 arithmetic, truncation); no fastmath, so no fused multiply-add either."""
    return np.uint8(v * np.float32(255.0) + np.float32(0.5))


def _draw(xy, radius, start, order, out):
    """Black disks on white, converted to 8 bits, in one pass per band.

    ``out`` uint8 (H, W) is written. Coverage of a pixel is its centre's signed distance
    to the disk edge, clamped to [0, 1] (a one-pixel linear ramp); overlapping dots
    multiply transmittance (float32), so the result hardly depends on the drawing order;
    then ``v * 255 + 0.5`` truncated. ``xy`` and ``radius`` are in output pixels, pixel
    centres at (c + 0.5, r + 0.5). Each row of a dot visits only the columns its disk
    reaches, and pixels well inside the disk (coverage 1) are set to black without a
    square root.
    """
    h, w = out.shape
    n_bands = start.shape[0] - 1
    for b in numba.prange(n_bands):
        r0 = b * BAND
        r1 = min(r0 + BAND, h)
        band = np.ones((r1 - r0, w), np.float32)
        for s in range(start[b], start[b + 1]):
            i = order[s]
            x = xy[i, 0]
            y = xy[i, 1]
            rad = radius[i]
            ya = max(int(np.floor(y - rad - 0.5)), r0)
            yb = min(int(np.ceil(y + rad + 0.5)), r1)
            xa = max(int(np.floor(x - rad - 0.5)), 0)
            xb = min(int(np.ceil(x + rad + 0.5)), w)
            ro2 = (rad + 0.5) * (rad + 0.5)
            ri = rad - 0.5
            for r in range(ya, yb):
                dy = r + 0.5 - y
                q = ro2 - dy * dy
                if q <= 0.0:
                    continue
                # coverage > 0 needs |dx| < sqrt(ro2 - dy^2): a margin keeps every such pixel
                half = np.sqrt(q) + 1e-6
                ca = max(int(np.floor(x - 0.5 - half)), xa)
                cb = min(int(np.ceil(x - 0.5 + half)) + 1, xb)
                # |dx| below `inner` puts the pixel centre more than 1e-6 px inside
                # radius - 0.5: coverage >= 1, the pixel is black whatever it was
                inner = -1.0
                if ri > 0.0 and ri * ri - dy * dy > 0.0:
                    inner = np.sqrt(ri * ri - dy * dy) - 1e-6
                row = r - r0
                for c in range(ca, cb):
                    dx = c + 0.5 - x
                    if abs(dx) < inner:
                        band[row, c] = 0.0
                        continue
                    cov = rad + 0.5 - np.sqrt(dx * dx + dy * dy)
                    if cov > 0.0:
                        if cov > 1.0:
                            cov = 1.0
                        band[row, c] *= 1.0 - cov
        for row in range(r1 - r0):
            for c in range(w):
                out[r0 + row, c] = _to_u8(band[row, c])


draw = pjit(_draw)
#: the same on the calling thread alone, for a thread beside the stippler's kernels (a
#: video's encoder thread: no parallel launch from two threads at once)
draw_serial = jit(_draw)
