"""Drawing a point set: raster (anti-aliased black dots on white) and SVG."""
from __future__ import annotations

import numpy as np

from .kernels import render as K


def xml_text(text) -> str:
    """Text safe inside an XML element: markup escaped, characters XML 1.0 forbids
    (control characters, lone surrogates) replaced by U+FFFD."""
    from xml.sax.saxutils import escape

    clean = "".join(c if (c in "\t\n\r" or 0x20 <= ord(c) < 0xD800 or 0xE000 <= ord(c) < 0xFFFE
                          or ord(c) >= 0x10000) else "\ufffd" for c in str(text))
    return escape(clean)


def raster(xy, diameter, width, height, *, scale=1.0, dot_scale=1.0, style=None, ids=None,
           layer=0, serial: bool = False) -> np.ndarray:
    """uint8 (round(H*scale), round(W*scale)) image of black dots on white.

    Parameters
    ----------
    xy : float (N, 2) in input pixels; diameter : float (N,) in input pixels.
    scale : output pixels per input pixel. dot_scale : drawn / ink diameter.
    style : a :class:`lbganim.styles.Style` (dashes, glyphs, line), None for round dots;
    ids (the dots' ids) and layer (an ink's number) let it keep its strokes between frames.
    serial: round dots drawn on the calling thread alone (a thread beside the stippler's).
    """
    if style is not None:
        return style.raster(xy, diameter, width, height, ids=ids, scale=scale, dot_scale=dot_scale,
                            layer=layer)
    w = max(int(round(width * scale)), 1)
    h = max(int(round(height * scale)), 1)
    xy = np.ascontiguousarray(np.asarray(xy, np.float64) * scale)
    radius = np.ascontiguousarray(np.asarray(diameter, np.float64) * (0.5 * scale * dot_scale))
    if not len(xy):
        return np.full((h, w), 255, np.uint8)
    start = np.empty((h + K.BAND - 1) // K.BAND + 1, np.int64)
    order = K.band_index(xy, radius, start)
    out = np.empty((h, w), np.uint8)
    (K.draw_serial if serial else K.draw)(xy, radius, start, order, out)  # 8 bits per band
    return out


def svg(xy, diameter, width, height, *, dot_scale=1.0, title="lbganim stipple", style=None,
        ids=None) -> str:
    """SVG text: one circle per dot, viewBox = the input size in pixels (with a ``style``,
    its shapes: :meth:`lbganim.styles.Style.svg`)."""
    if style is not None:
        return style.svg(xy, diameter, width, height, ids=ids, dot_scale=dot_scale, title=title)
    xy = np.asarray(xy, np.float64)
    r = np.asarray(diameter, np.float64) * 0.5 * dot_scale
    head = (f'<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<svg xmlns="http://www.w3.org/2000/svg" version="1.1" '
            f'width="{width}" height="{height}" viewBox="0 0 {width} {height}">\n'
            f"<title>{xml_text(title)}</title>\n"
            f'<rect width="{width}" height="{height}" fill="white"/>\n<g fill="black">\n')
    body = "".join(f'<circle cx="{x:.3f}" cy="{y:.3f}" r="{q:.3f}"/>\n'
                   for (x, y), q in zip(xy.tolist(), r.tolist()))
    return head + body + "</g>\n</svg>\n"
