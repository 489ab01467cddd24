"""Where the picture moved: the estimated flow, kept only where the frames changed.

A fast dense optical flow (DIS) is noisy where the picture gives it nothing to hold on
to, and it spreads a moving object's motion into the still background around it: on a
static-camera clip (people walking on a light floor) its median magnitude over the
still floor is 0.2-0.6 px, with halos of 1-2 px up to an object's size around each
walker. Dots that follow that flow shake and are then pulled back by the next LBG
iterations, which is flicker the input does not have (measured: advecting the dots
exactly by that flow scores 1.7x the input's flow-compensated tone flicker; leaving
them where they are 1.2x).

Motion is only real where the frames show it: a place whose grey did not change by
more than the noise, or changed in a way the flow does not explain, and that is not
next to one that did, did not move (or is so uniform that moving its dots would change
nothing). :func:`supported_flow` zeroes the flow there; it keeps it where the motion
is seen, with the holes of that region closed up to about a dot spacing across so the
uniform inside of a moving object travels with its edges. Where most of the picture is
still, the region is closed, not grown: a rim grown around a walker is where the fast
flow's halo lies over the still floor, and the dots there drifted and were pulled back
(flow-compensated tone flicker on a static-camera clip with two walkers 1.73x the
input's with a rim of one dot spacing, 1.34x closed). Where most of it moves (a moving
camera) it is grown, as the places the test misses (flat patches) move too.
"""
from __future__ import annotations

import math

import numpy as np

#: share of the picture showing motion above which the camera is taken to move: the kept
#: region is grown then (else closed)
MOVING_PICTURE = 0.5


def supported(prev_u8: np.ndarray, next_u8: np.ndarray, flow: np.ndarray, *, noise: float,
              explain_sigma: float = 6.0) -> np.ndarray:
    """Bool (H, W): where the frames show the motion of ``flow`` (H, W, 2), pixel units of
    the frames: the grey changed by more than ``noise`` (0..1) after a blur of 1.5 px, or
    the flow explains the change (the frames after compensation differ by less than half
    as much as without it, over a Gaussian window of ``explain_sigma`` px: a smooth
    picture panning by a fraction of a pixel changes by less than the noise, but exactly
    as the flow says). Where neither holds the change is sensor and coding noise, which no
    flow explains. Explained changes are judged over a window: pixel by pixel the test is
    patchy on textured footage in motion, and dots whose neighbours move while they stay
    collide (id survival on a forward-driving clip fell from 0.98 to 0.95)."""
    import cv2

    prev_u8, next_u8 = np.ascontiguousarray(prev_u8), np.ascontiguousarray(next_u8)
    h, w = prev_u8.shape
    gx, gy = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    flow = np.asarray(flow, np.float32)
    warped = cv2.remap(next_u8, gx + flow[..., 0], gy + flow[..., 1], cv2.INTER_LINEAR,
                       borderMode=cv2.BORDER_REPLICATE)
    # |differences| of 8-bit pictures are exact in 8 bits; blurred as float32
    d0 = cv2.absdiff(next_u8, prev_u8).astype(np.float32)
    e0 = cv2.GaussianBlur(d0, (0, 0), 1.5)
    w0 = cv2.GaussianBlur(d0, (0, 0), explain_sigma)
    wf = cv2.GaussianBlur(cv2.absdiff(warped, prev_u8).astype(np.float32), (0, 0), explain_sigma)
    return (e0 > noise * 255.0) | ((wf < 0.5 * w0) & (w0 > 0.25))


def supported_flow(prev_u8: np.ndarray, next_u8: np.ndarray, flow: np.ndarray, *, noise: float,
                   grow: float) -> np.ndarray:
    """float32 (h, w, 2): ``flow`` where the frames show motion (see :func:`supported`),
    that region grown by ``grow`` pixels where it covers more than ``MOVING_PICTURE`` of
    the picture, else closed by a disc of that radius (its holes and gaps up to about
    2 ``grow`` across filled, nothing added around it); 0 elsewhere. ``flow`` is on the
    frames' grid or a coarser one (:meth:`lbganim.flow.FlowProvider.field`, vectors in
    the frames' pixels) and the result is on the same grid; it is not modified.

    The test runs at half the resolution (a quarter of the work: at 1280x720 it cost
    100 ms a frame at full resolution), or on a coarser flow's own grid; with ``noise``
    0 the flow is returned as it is.
    """
    import cv2

    if noise <= 0:
        return flow
    h, w = prev_u8.shape
    fh, fw = flow.shape[:2]
    if (fw, fh) != (w, h):
        # the flow's own grid: the frames resized to it, the vectors to its pixels (per
        # channel by OpenCV: numpy's broadcast over a last axis of 2 took 3 ms at 640x360)
        size, s = (fw, fh), w / fw
        f = cv2.multiply(np.ascontiguousarray(flow, np.float32), (fw / w, fh / h, 0.0, 0.0))
    else:
        s = 2 if min(h, w) >= 32 else 1
        size = ((w + 1) // 2, (h + 1) // 2) if s > 1 else (w, h)
        f = cv2.resize(flow, size, interpolation=cv2.INTER_AREA) * np.float32(1.0 / s) if s > 1 else flow
    if size != (w, h):
        a = cv2.resize(prev_u8, size, interpolation=cv2.INTER_AREA)
        b = cv2.resize(next_u8, size, interpolation=cv2.INTER_AREA)
    else:
        a, b = prev_u8, next_u8
    m = supported(a, b, f, noise=noise, explain_sigma=max(grow, 1.5) / s).astype(np.uint8)
    r = grow / s
    if r >= 0.5:
        k = int(math.ceil(r))
        yy, xx = np.mgrid[-k:k + 1, -k:k + 1]
        disc = ((xx * xx + yy * yy) <= r * r + 1e-9).astype(np.uint8)
        if m.mean() > MOVING_PICTURE:
            m = cv2.dilate(m, disc)  # a moving camera: its holes and their borders move too
        else:
            # a still picture with movers: closed, not grown, so their holes fill but no rim
            # grows around them, where the flow's halo lies over the still floor
            m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, disc)
    if size != (fw, fh):
        m = cv2.resize(m, (fw, fh), interpolation=cv2.INTER_NEAREST)
    # the flow where m is set, 0 elsewhere (a third of the time of flow * m)
    out = np.zeros((fh, fw, 2), np.float32)
    cv2.copyTo(np.ascontiguousarray(flow, np.float32), m, out)
    return out
