"""PNG drawing of styled dots: every dot a polygon of exact area (:mod:`lbganim.kernels.shapes`)."""
from __future__ import annotations

import numpy as np

from ..kernels import render as KR
from ..kernels import shapes as K


def place(shape, xy, size, angle):
    """Vertices of ``shape`` at every dot: (verts (V, 2), cstart (C + 1,), dstart (N + 1,)).

    ``size`` (N,): the scale of each copy (its diameter); ``angle`` (N,) radians.
    """
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    n = len(xy)
    unit = np.vstack(shape.contours)  # (M, 2)
    lens = np.array([len(c) for c in shape.contours], np.int64)
    m = len(unit)
    co, si = np.cos(angle), np.sin(angle)
    ux, uy = unit[:, 0][None, :], unit[:, 1][None, :]
    s = np.asarray(size, np.float64)[:, None]
    vx = xy[:, 0:1] + s * (co[:, None] * ux - si[:, None] * uy)
    vy = xy[:, 1:2] + s * (si[:, None] * ux + co[:, None] * uy)
    verts = np.ascontiguousarray(np.stack([vx, vy], axis=-1).reshape(n * m, 2))
    per = np.concatenate([[0], np.cumsum(lens)])
    cstart = (np.arange(n, dtype=np.int64)[:, None] * m + per[None, :-1]).reshape(-1)
    cstart = np.ascontiguousarray(np.append(cstart, n * m).astype(np.int64))
    dstart = np.ascontiguousarray(np.arange(n + 1, dtype=np.int64) * len(lens))
    return verts, cstart, dstart


def place_family(shapes, index, xy, size, angle):
    """:func:`place` with dot i drawn as ``shapes[index[i]]`` (the dots grouped by shape;
    the raster adds ink, so their order does not matter)."""
    index = np.asarray(index, np.int64)
    parts = [place(shapes[k], xy[sel], size[sel], angle[sel])
             for k in np.unique(index).tolist() for sel in [index == k]]
    verts = np.concatenate([p[0] for p in parts])
    vo = np.cumsum([0] + [len(p[0]) for p in parts])
    co = np.cumsum([0] + [len(p[1]) - 1 for p in parts])
    cstart = np.concatenate([p[1][:-1] + vo[j] for j, p in enumerate(parts)] + [[vo[-1]]])
    dstart = np.concatenate([p[2][:-1] + co[j] for j, p in enumerate(parts)] + [[co[-1]]])
    return (np.ascontiguousarray(verts), np.ascontiguousarray(cstart, np.int64),
            np.ascontiguousarray(dstart, np.int64))


def draw_polygons(verts, cstart, dstart, width, height) -> np.ndarray:
    """uint8 (height, width): the dots' polygons (output pixels) black on white."""
    h, w = int(height), int(width)
    n = len(dstart) - 1
    if n <= 0:
        return np.full((h, w), 255, np.uint8)
    # a circle around each dot holding its vertices, for the band index
    lo = np.minimum.reduceat(verts, cstart[dstart[:-1]], axis=0) if len(verts) else np.zeros((n, 2))
    hi = np.maximum.reduceat(verts, cstart[dstart[:-1]], axis=0) if len(verts) else np.zeros((n, 2))
    empty = cstart[dstart[1:]] <= cstart[dstart[:-1]]
    centre = np.ascontiguousarray(0.5 * (lo + hi))
    radius = np.ascontiguousarray(0.5 * np.hypot(*(hi - lo).T) + 1.0)
    radius[empty] = 0.0
    start = np.empty((h + KR.BAND - 1) // KR.BAND + 1, np.int64)
    order = KR.band_index(centre, radius, start)
    out = np.empty((h, w), np.uint8)
    K.draw(verts, cstart, dstart, start, order, out)
    return out
