"""Drawing styles benchmark: per style, the drawing time over round dots for a ~20k-dot
still, the SVG size, the tone error against the darkness (relative to the dots'), and
the line's edge keep rate over a few frames of a still picture with jittered dots.

The still: the sample photograph (lbganim/samples/hopper.jpg) stippled to about 20k
dots. Tone error: mean |blur(rendering darkness) - blur(darkness)|, Gaussian sigma of
1 % of the shorter side (at least 2 px), margins of 3 sigma left out.

Hook: ``from lbganim.bench.styles import run; run(quick)``.
"""
from __future__ import annotations

import time

import numpy as np

STYLES = ("dots", "dashes", "square", "triangle", "star", "cross", "hexagon", "ring", "line")


def _median_time(f, repeat):
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def tone_error(img, rho) -> float:
    import cv2

    h, w = rho.shape
    s = max(0.01 * min(h, w), 2.0)
    m = int(3 * s)
    dark = 1.0 - img.astype(np.float64) / 255.0
    a = cv2.GaussianBlur(dark, (0, 0), s)
    b = cv2.GaussianBlur(rho.astype(np.float64), (0, 0), s)
    return float(np.abs(a - b)[m:-m, m:-m].mean())


def run(quick: bool = False, points: int = 20_000) -> dict:
    from importlib.resources import files

    from .. import density as D
    from ..params import DensityParams, StippleParams
    from ..render import raster, svg
    from ..stipple import Stippler
    from ..styles import Style
    from ..styles.line import LineState

    grey = D.to_grey(D.read_image(str(files("lbganim") / "samples" / "hopper.jpg")))
    rho = D.darkness(grey, DensityParams())
    t0 = time.perf_counter()
    res = Stippler(rho, StippleParams(points=points)).run()
    t_stipple = time.perf_counter() - t0
    h, w = rho.shape
    repeat = 2 if quick else 5
    print(f"styles: {len(res)} dots on {w}x{h} (stippled in {t_stipple:.2f} s)")
    print(f"{'style':<10}{'draw s':>9}{'extra s':>9}{'extra %':>9}{'SVG kB':>9}{'tone':>8}{'ratio':>7}")
    out = {}
    base_t = base_e = None
    for name in STYLES:
        style = None if name == "dots" else Style(name)
        raster(res.xy, res.diameter, w, h, style=style, ids=res.id)  # compile

        def draw():
            if style is not None and style.kind == "line":
                style._lines.clear()  # the tour from nothing, as for a still
            raster(res.xy, res.diameter, w, h, style=style, ids=res.id)

        t = _median_time(draw, repeat)
        img = raster(res.xy, res.diameter, w, h, style=style, ids=res.id)
        e = tone_error(img, rho)
        size = len(svg(res.xy, res.diameter, w, h, style=style, ids=res.id).encode()) / 1000
        if name == "dots":
            base_t, base_e = t, e
        extra = t - base_t
        out[name] = dict(draw=t, extra=extra, extra_pct=100 * extra / (t_stipple + base_t), svg_kb=size,
                         tone=e, ratio=e / base_e)
        print(f"{name:<10}{t:9.3f}{extra:9.3f}{out[name]['extra_pct']:9.1f}{size:9.0f}{e:8.4f}"
              f"{e / base_e:7.2f}")
    # the line's repair on a still picture: dots jittered by 0.05 px, 0.5 % die and are born
    rng = np.random.default_rng(0)
    ls = LineState()
    xy, ids = res.xy.copy(), res.id.copy()
    ls.update(xy, ids)
    keeps, times = [], []
    for _ in range(3 if quick else 8):
        xy = xy + rng.normal(0, 0.05, xy.shape)
        keep = rng.random(len(xy)) > 0.005
        xy, ids = xy[keep], ids[keep]
        nb = int((~keep).sum())
        xy = np.vstack([xy, rng.uniform(0, [w, h], (nb, 2))])
        ids = np.concatenate([ids, ids.max() + 1 + np.arange(nb)])
        t0 = time.perf_counter()
        ls.update(xy, ids)
        times.append(time.perf_counter() - t0)
        keeps.append(ls.kept)
    out["line_keep"] = float(np.min(keeps))
    print(f"line repair per frame: {np.median(times):.3f} s, edge keep rate min {np.min(keeps):.3f} "
          f"mean {np.mean(keeps):.3f}")
    return out


def pictures(outdir="docs", *, size: float = 2.5, box=(190, 130, 310, 250), scale: float = 2.0) -> list:
    """docs/styles-NAME.png: each style on a crop of the sample photograph (``box`` x0 y0
    x1 y1 in input pixels, drawn at ``scale``), and dashes in CMYK inks."""
    from importlib.resources import files
    from pathlib import Path

    from .. import density as D
    from ..colour import ColourParams, render, stipple_colour
    from ..io.image import to_rgb
    from ..io.sinks import write_png
    from ..params import DensityParams, StippleParams
    from ..render import raster
    from ..stipple import Stippler
    from ..styles import Style

    src = str(files("lbganim") / "samples" / "hopper.jpg")
    img = D.read_image(src)
    rho = D.darkness(D.to_grey(img), DensityParams())
    res = Stippler(rho, StippleParams(size=size)).run()
    h, w = rho.shape
    x0, y0, x1, y1 = (int(round(v * scale)) for v in box)
    out = []
    Path(outdir).mkdir(parents=True, exist_ok=True)
    for name in STYLES:
        style = None if name == "dots" else Style(name)
        pic = raster(res.xy, res.diameter, w, h, scale=scale, style=style, ids=res.id)[y0:y1, x0:x1]
        path = Path(outdir) / f"styles-{name}.png"
        write_png(str(path), pic)
        out.append(path)
    cres = stipple_colour(to_rgb(img), ColourParams(colors="cmyk"), StippleParams(size=size), DensityParams())
    pic = render(cres.layers, cres.inks, scale=scale, style=Style("dashes"))[y0:y1, x0:x1]
    path = Path(outdir) / "styles-dashes-cmyk.png"
    write_png(str(path), pic)
    out.append(path)
    return out


if __name__ == "__main__":  # python -m lbganim.bench.styles [DIR]: the docs pictures
    import sys

    for p in pictures(sys.argv[1] if len(sys.argv) > 1 else "docs"):
        print(p)
