"""Frame-to-frame coherence and tone of a stippled animation.

Per pair of frames (t, t+1), given both frames' points and the forward flow F from t to
t+1 (estimated from the source, or analytic):

* ``survival`` - share of frame t's dots, still inside the picture once moved by the flow,
  whose id lives on in frame t+1;
* ``births`` / ``deaths`` - new ids in t+1 as a share of t+1's dots / vanished ids of t as a
  share of t's dots;
* ``residual`` - mean distance between a surviving dot in t+1 and where the flow put it,
  in units of the median nearest-neighbour distance (the dot spacing);
* ``flicker_dot`` / ``flicker_tone`` - the flow-compensated temporal difference of the
  rendered frames after a blur at dot scale / tone scale, divided by the same measure of
  the input darkness (1: as steady as the input; needs the input frames); the
  ``*_abs`` values are the numerators alone, since a nearly static input makes the
  ratio's denominator tiny (``*_input`` the denominators: over a clip, sum the two);
* ``tone_error`` - mean |blurred ink - blurred darkness| of frame t+1 (needs the input).
"""
from __future__ import annotations

import numpy as np

from ..flow import inside, sample_flow
from .pointset import nn_distances


def spacing(xy) -> float:
    """Median nearest-neighbour distance (the dot spacing)."""
    d = nn_distances(xy, periodic=False) if len(xy) > 1 else np.zeros(0)
    d = d[np.isfinite(d)]
    return float(np.median(d)) if len(d) else float("nan")


def pair(prev: dict, nxt: dict, flow=None, *, moved=None) -> dict:
    """Coherence of one frame pair.

    Parameters
    ----------
    prev, nxt : dicts with ``xy`` float (N, 2) and ``id`` int (N,) (points files).
    flow : float32 (H, W, 2) forward flow from prev to nxt, or None with ``moved``.
    moved : float (N, 2), optional
        prev's points already moved by the flow (analytic flows).
    """
    pxy = np.asarray(prev["xy"], np.float64)
    nxy = np.asarray(nxt["xy"], np.float64)
    if moved is None:
        moved = pxy + sample_flow(pxy, flow) if len(pxy) else pxy
    w, h = int(nxt["width"]), int(nxt["height"])
    stay = inside(moved, w, h)
    pid = np.asarray(prev["id"])
    nid = np.asarray(nxt["id"])
    alive = np.isin(pid, nid)
    n_stay = int(stay.sum())
    survival = float(alive[stay].mean()) if n_stay else float("nan")
    births = float(np.mean(~np.isin(nid, pid))) if len(nid) else 0.0
    deaths = float(np.mean(~alive)) if len(pid) else 0.0
    # residual motion of the survivors, in dot spacings
    order = np.argsort(nid)
    pos = np.searchsorted(nid[order], pid[alive])
    matched = nxy[order][pos]
    dev = np.hypot(*(matched - moved[alive]).T) if alive.any() else np.zeros(0)
    sp = spacing(nxy)
    return dict(survival=survival, births=births, deaths=deaths,
                residual=float(dev.mean() / sp) if len(dev) else float("nan"),
                residual_median=float(np.median(dev) / sp) if len(dev) else float("nan"),
                spacing=sp, dots=int(len(nid)))


def _blur(img, sigma):
    import cv2

    return cv2.GaussianBlur(img, (0, 0), sigma, borderType=cv2.BORDER_REFLECT)


def _compensated(a, b, flow):
    """Mean |b(p + F(p)) - a(p)| with OpenCV's integer pixel centres."""
    import cv2

    h, w = a.shape
    gx, gy = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    warped = cv2.remap(b, gx + flow[..., 0], gy + flow[..., 1], cv2.INTER_LINEAR,
                       borderMode=cv2.BORDER_REPLICATE)
    m = 8  # the border where warped content is replicated is left out
    return float(np.mean(np.abs(warped - a)[m:-m, m:-m])) if h > 2 * m and w > 2 * m else \
        float(np.mean(np.abs(warped - a)))


def ink_image(points: dict) -> np.ndarray:
    """float32 (H, W) ink coverage in [0, 1] of a points file (rendered dots)."""
    from ..render import raster

    img = raster(points["xy"], points["diameter"], int(points["width"]), int(points["height"]))
    return 1.0 - img.astype(np.float32) / 255.0


def flicker(prev: dict, nxt: dict, rho_prev, rho_next, flow) -> dict:
    """Flicker at dot and tone scale relative to the input, and tone error of ``nxt``."""
    a, b = ink_image(prev), ink_image(nxt)
    sp = spacing(nxt["xy"])
    d = float(np.median(nxt["diameter"])) if len(nxt["diameter"]) else 1.0
    out = {}
    for name, sigma in (("flicker_dot", max(d, 0.5)), ("flicker_tone", max(2.0 * sp, 1.0))):
        num = _compensated(_blur(a, sigma), _blur(b, sigma), flow)
        den = _compensated(_blur(rho_prev, sigma), _blur(rho_next, sigma), flow)
        out[name] = num / max(den, 1e-4)
        out[name + "_abs"] = num
        out[name + "_input"] = den
    out["tone_error"] = tone_error(nxt, rho_next, sigma=max(2.0 * sp, 1.0), ink=b)
    return out


def tone_error(points: dict, rho, *, sigma: float | None = None, ink=None) -> float:
    """Mean |blur(ink) - blur(rho)| at ``sigma`` (default: twice the dot spacing).

    Comparing a video frame with a still of the same frame needs one ``sigma`` for
    both (the still's spacing), so it can be given; ``ink`` is ``ink_image(points)``
    when the caller has it already.
    """
    a = ink_image(points) if ink is None else ink
    if sigma is None:
        sigma = max(2.0 * spacing(points["xy"]), 1.0)
    rho = np.asarray(rho, np.float32)
    return float(np.mean(np.abs(_blur(a, sigma) - _blur(rho, sigma))))


def summarize(rows: list[dict]) -> dict:
    """Mean (ignoring NaN) of each metric over the frame pairs, plus the worst survival."""
    if not rows:
        return {}
    keys = [k for k in rows[0] if isinstance(rows[0][k], (int, float))]

    def finite(k):
        v = np.asarray([r[k] for r in rows], np.float64)
        return v[np.isfinite(v)]

    out = {k: float(finite(k).mean()) if len(finite(k)) else float("nan") for k in keys}
    s = finite("survival")
    out["survival_min"] = float(s.min()) if len(s) else float("nan")
    out["pairs"] = len(rows)
    return out
