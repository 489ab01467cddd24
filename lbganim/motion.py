"""Where the picture moved: the estimated flow, kept only where the frames changed.

A fast dense optical flow (DIS) is noisy where the picture gives it nothing to hold on
to, and it spreads a moving object's motion into the still background around it: on a
static-camera clip (people walking on a light floor) its median magnitude over the
still floor is 0.2-0.6 px, with halos of 1-2 px up to an object's size around each
walker. Dots that follow that flow shake and are then pulled back by the next LBG
iterations, which is flicker the input does not have (measured: advecting the dots
exactly by that flow scores 1.7x the input's flow-compensated tone flicker; leaving
them where they are 1.2x).

Motion is only real where the frames differ: a place whose grey did not change by more
than the noise, and that is not next to one that did, did not move (or is so uniform
that moving its dots would change nothing). :func:`supported_flow` zeroes the flow
there; it keeps it where the grey changed, grown by a fraction of a dot spacing so the
uniform inside of a moving object travels with its edges.
"""
from __future__ import annotations

import math

import numpy as np


def changed(prev_u8: np.ndarray, next_u8: np.ndarray, *, noise: float) -> np.ndarray:
    """Bool (H, W): where the grey changed by more than ``noise`` (0..1) between two
    uint8 frames, after a blur of 1.5 px (single-pixel sensor and coding noise)."""
    import cv2

    d = cv2.absdiff(prev_u8, next_u8).astype(np.float32)
    d = cv2.GaussianBlur(d, (0, 0), 1.5)
    return d > noise * 255.0


def supported_flow(prev_u8: np.ndarray, next_u8: np.ndarray, flow: np.ndarray, *, noise: float,
                   grow: float) -> np.ndarray:
    """float32 (H, W, 2): ``flow`` where the frames changed (see :func:`changed`), grown
    by ``grow`` pixels; 0 elsewhere. ``flow`` (H, W, 2) is not modified.

    With ``noise`` 0 the flow is returned as it is.
    """
    import cv2

    if noise <= 0:
        return flow
    m = changed(prev_u8, next_u8, noise=noise).astype(np.uint8)
    if grow >= 0.5:
        k = int(math.ceil(grow))
        yy, xx = np.mgrid[-k:k + 1, -k:k + 1]
        disc = ((xx * xx + yy * yy) <= grow * grow + 1e-9).astype(np.uint8)
        m = cv2.dilate(m, disc)
    out = np.zeros_like(flow)
    keep = m.astype(bool)
    out[keep] = flow[keep]
    return out
