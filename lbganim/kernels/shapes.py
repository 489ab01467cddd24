"""Anti-aliased polygons with exact area coverage (the styles' raster).

Each dot is a few closed contours; a pixel's coverage is the exact area of the pixel
square inside the shape (signed-area accumulation along each row, as font rasterisers
do: every edge adds its signed trapezoid areas to the cells it crosses, a running sum
along the row gives the coverage). So the coverage of a dot sums to its polygon's area
exactly. Overlapping shapes add their ink up to full black (not transmittance as the
round dots do): a long dash or a ring reaches into its neighbours' room, and adding
keeps the tone until the paper is covered. Then 8 bits.
"""
import numba
import numpy as np

from ._jit import pjit, jit
from .render import BAND, _to_u8


@jit
def _edge(acc, ox, oy, ncols, nrows, x0, y0, x1, y1):
    """Add edge (x0, y0) -> (x1, y1) (output pixels) to ``acc`` (rows x ncols + 2 cells,
    local origin (ox, oy)): the signed area it sweeps in each cell, rows clipped."""
    if y0 == y1:
        return
    d = 1.0
    if y0 > y1:
        d = -1.0
        x0, y0, x1, y1 = x1, y1, x0, y0
    x0 -= ox
    x1 -= ox
    y0 -= oy
    y1 -= oy
    dxdy = (x1 - x0) / (y1 - y0)
    ra = max(int(np.floor(y0)), 0)
    rb = min(int(np.ceil(y1)), nrows)
    for r in range(ra, rb):
        ya = max(float(r), y0)
        yb = min(float(r + 1), y1)
        dy = yb - ya
        if dy <= 0.0:
            continue
        xa = x0 + (ya - y0) * dxdy
        xb = x0 + (yb - y0) * dxdy
        dd = dy * d
        lo = min(xa, xb)
        hi = max(xa, xb)
        lof = np.floor(lo)
        i0 = int(lof)
        hic = np.ceil(hi)
        i1 = int(hic)
        if i1 <= i0 + 1:
            xm = 0.5 * (xa + xb) - lof
            acc[r, i0] += dd * (1.0 - xm)
            acc[r, i0 + 1] += dd * xm
        else:
            s = 1.0 / (hi - lo)
            f0 = lo - lof
            a0 = 0.5 * s * (1.0 - f0) * (1.0 - f0)
            f1 = hi - hic + 1.0
            am = 0.5 * s * f1 * f1
            acc[r, i0] += dd * a0
            if i1 == i0 + 2:
                acc[r, i0 + 1] += dd * (1.0 - a0 - am)
            else:
                a1 = s * (1.5 - f0)
                acc[r, i0 + 1] += dd * (a1 - a0)
                for c in range(i0 + 2, i1 - 1):
                    acc[r, c] += dd * s
                a2 = a1 + (i1 - i0 - 3) * s
                acc[r, i1 - 1] += dd * (1.0 - a2 - am)
            acc[r, i1] += dd * am


@pjit
def draw(verts, cstart, dstart, start, order, out):
    """Black polygons on white (ink added, clamped at black), 8 bits, one pass per band.

    ``verts`` float64 (V, 2) output-pixel vertices; contour c is
    ``verts[cstart[c]:cstart[c + 1]]`` (closed implicitly); dot i owns contours
    ``dstart[i]:dstart[i + 1]``. ``start``/``order``: the dots of each band
    (:func:`lbganim.kernels.render.band_index` of a circle around each dot that holds
    its vertices). ``out`` uint8 (H, W) is written.
    """
    h, w = out.shape
    n_bands = start.shape[0] - 1
    for b in numba.prange(n_bands):
        r0 = b * BAND
        r1 = min(r0 + BAND, h)
        band = np.zeros((r1 - r0, w), np.float32)  # ink laid down
        for s in range(start[b], start[b + 1]):
            i = order[s]
            v0 = cstart[dstart[i]]
            v1 = cstart[dstart[i + 1]]
            if v1 <= v0:
                continue
            xmin = verts[v0, 0]
            xmax = xmin
            ymin = verts[v0, 1]
            ymax = ymin
            for v in range(v0, v1):
                xmin = min(xmin, verts[v, 0])
                xmax = max(xmax, verts[v, 0])
                ymin = min(ymin, verts[v, 1])
                ymax = max(ymax, verts[v, 1])
            ya = max(int(np.floor(ymin)), r0)
            yb = min(int(np.ceil(ymax)), r1)
            if yb <= ya:
                continue
            ox = np.floor(xmin) - 1.0
            ncols = int(np.ceil(xmax) - ox) + 2
            nrows = yb - ya
            acc = np.zeros((nrows, ncols + 2))
            for c in range(dstart[i], dstart[i + 1]):
                a = cstart[c]
                e = cstart[c + 1]
                for v in range(a, e):
                    u = v + 1 if v + 1 < e else a
                    _edge(acc, ox, float(ya), ncols, nrows, verts[v, 0], verts[v, 1],
                          verts[u, 0], verts[u, 1])
            c0 = int(ox)
            for r in range(nrows):
                run = 0.0
                for k in range(ncols + 2):
                    run += acc[r, k]
                    col = c0 + k
                    if col < 0 or col >= w:
                        continue
                    cov = abs(run)
                    if cov > 1e-9:
                        if cov > 1.0:
                            cov = 1.0
                        band[ya - r0 + r, col] += np.float32(cov)
        for row in range(r1 - r0):
            for c in range(w):
                v = band[row, c]
                out[r0 + row, c] = _to_u8(np.float32(1.0) - (v if v < 1.0 else np.float32(1.0)))


@jit
def coverage(verts, cstart, c0, c1, h, w, out):
    """Exact coverage (float64 (h, w), added to ``out``) of contours c0:c1: a test aid."""
    acc = np.zeros((h, w + 3))
    for c in range(c0, c1):
        a = cstart[c]
        e = cstart[c + 1]
        for v in range(a, e):
            u = v + 1 if v + 1 < e else a
            _edge(acc, -1.0, 0.0, w + 1, h, verts[v, 0], verts[v, 1], verts[u, 0], verts[u, 1])
    for r in range(h):
        run = 0.0
        for k in range(w + 3):
            run += acc[r, k]
            col = k - 1
            if 0 <= col < w:
                out[r, col] += abs(run)
