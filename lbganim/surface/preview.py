"""A PNG preview: the sampled points on the shaded input, beside the shaded remesh.

Orthographic view from an azimuth and elevation, painter's algorithm (faces drawn far to
near with OpenCV), Lambert shading from a light over the viewer's shoulder. A face-id
buffer drawn the same way tells which points are visible.
"""
from __future__ import annotations

import math

import numpy as np


def _camera(azimuth: float, elevation: float, up: str = "z"):
    """Rows: right, up, towards the viewer, for a world whose ``up`` axis is y or z."""
    a, e = math.radians(azimuth), math.radians(elevation)
    back = np.array([math.cos(e) * math.sin(a), -math.cos(e) * math.cos(a), math.sin(e)])
    right = np.array([math.cos(a), math.sin(a), 0.0])
    R = np.stack([right, np.cross(back, right), back])
    if up == "y":  # scanned models (the Stanford bunny) stand on y: world (x, -z, y) as z-up
        R = R @ np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    return R


def _fit(P, size, margin=0.05):
    lo, hi = P[:, :2].min(0), P[:, :2].max(0)
    s = (1 - 2 * margin) * size / max(float((hi - lo).max()), 1e-300)
    off = 0.5 * size - s * 0.5 * (lo + hi)
    return s, off


def _draw(V, F, R, s, off, size, color, edges=None, ids=False, aa=True):
    import cv2

    P = V @ R.T
    xy = P[:, :2] * s + off
    xy[:, 1] = size - xy[:, 1]  # image rows go down
    depth = P[F, 2].mean(1)
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]) @ R.T
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    light = np.array([-0.4, 0.5, 0.77])
    shade = 0.25 + 0.75 * np.abs(n @ light)  # two-sided: open meshes show their inside
    img = np.full((size, size, 3), 255, np.uint8)
    buf = np.full((size, size), -1, np.int32)
    pts = np.round(xy * 16).astype(np.int32)
    for t in np.argsort(depth, kind="stable"):  # far to near
        poly = pts[F[t]][None]
        c = tuple(int(v) for v in np.clip(np.asarray(color) * shade[t], 0, 255))
        cv2.fillPoly(img, poly, c, lineType=cv2.LINE_AA if aa else cv2.LINE_8, shift=4)
        if edges is not None:
            cv2.polylines(img, poly, True, edges, 1, cv2.LINE_AA, shift=4)
        if ids:
            cv2.fillPoly(buf, poly, int(t), shift=4)
    return img, buf, xy, P


def render(V, F, *, points=None, point_faces=None, remesh=None, view=(30.0, 20.0), up="z",
           size=640):
    """uint8 (size, 2 * size, 3) RGB: left the input with the points, right the remesh
    (``remesh`` = (V, F)); without a remesh, the left panel only."""
    import cv2

    R = _camera(*view, up=up)
    s, off = _fit(V @ R.T, size)
    # input faces are small: no anti-aliasing (a third of the time)
    left, buf, _, _ = _draw(V, F, R, s, off, size, (200, 200, 205), ids=points is not None,
                            aa=len(F) < 20_000)
    if points is not None:
        P = points @ R.T
        xy = P[:, :2] * s + off
        xy[:, 1] = size - xy[:, 1]
        ij = np.clip(np.round(xy).astype(int), 0, size - 1)
        seen = buf[ij[:, 1], ij[:, 0]]
        # visible: the face drawn at the point's pixel is its own face or lies no deeper
        fd = np.where(seen >= 0, (V[F[np.maximum(seen, 0)]] @ R.T)[:, :, 2].min(1), -np.inf)
        vis = (seen == point_faces) | (P[:, 2] >= fd - 2.0 / s)
        r = max(1, int(round(size / 400)))
        for x, y in np.round(xy[vis] * 16).astype(np.int32):
            cv2.circle(left, (int(x), int(y)), r * 16, (20, 20, 140), -1, cv2.LINE_AA, shift=4)
    if remesh is None:
        return left
    right, _, _, _ = _draw(remesh[0], remesh[1], R, s, off, size, (215, 205, 180), edges=(60, 60, 60))
    return np.concatenate([left, right], axis=1)
