"""Plotter and colour benchmark: pen order against vpype's ``linesort``, colour stippling.

Pen order: for 20k and 200k LBG dots (a stipple of a smooth test density; the 200k set
is ten shifted copies of the 20k one), pen-up travel and time of lbganim's order
(nearest neighbour + 2-opt / Or-opt + kicks) and of vpype's greedy ``linesort`` on the
same strokes in creation order (skipped if vpype is not installed: ``pip install
'.[plotter]'``). Colour: CMYK stippling of a 512 x 512 photograph (scikit-image's
astronaut if installed, else a procedural colour picture) at 2.5 px dots, with its
quality (tone error per ink, mean CIEDE2000 of the blurred pictures), and a short CMYK
video through the frame loop (frames/s).

Hook: ``from lbganim.bench.plotter import run; run(quick)``.
"""
from __future__ import annotations

import time

import numpy as np


def _timed(f, *a, **k):
    c0, t0 = time.process_time(), time.perf_counter()
    out = f(*a, **k)
    return out, time.perf_counter() - t0, time.process_time() - c0


def stipple_points(n: int, seed: int = 0) -> np.ndarray:
    """About ``n`` LBG dots of a smooth photograph-like density (creation order)."""
    import cv2

    from ..params import StippleParams
    from ..stipple import Stippler

    rng = np.random.default_rng(seed)
    h, w = 600, 800
    a = cv2.GaussianBlur(rng.random((h, w)).astype(np.float32), (0, 0), 20)
    a = (a - a.min()) / np.ptp(a)
    rho = np.ascontiguousarray(np.clip(0.1 + 0.8 * a, 0.02, 1.0), dtype=np.float32)
    st = Stippler(rho, StippleParams(points=n, seed=seed))
    return st.run().xy


def vpype_linesort(xy):
    """(pen-up travel, seconds) of vpype's linesort on point strokes in the given order."""
    import vpype as vp
    import vpype_cli

    lc = vp.LineCollection([np.array([complex(x, y)] * 2) for x, y in xy])
    doc = vp.Document()
    doc.add(lc, 1)
    out, wall, cpu = _timed(vpype_cli.execute, "linesort", document=doc)
    return out.layers[1].pen_up_length()[0], wall, cpu


def bench_order(sizes=(20_000, 200_000), quick=False):
    from ..plotter import tour
    from ..plotter.svg import pen_order

    base = stipple_points(20_000 if not quick else 5_000)
    tour.order(base[:200])  # compile
    rows = []
    for n in sizes if not quick else (5_000,):
        reps = max(1, n // len(base))
        xy = np.concatenate([base + (1000.0 * (i % 5), 700.0 * (i // 5)) for i in range(reps)])[:n]
        row = dict(dots=len(xy), creation=tour.travel(xy))
        for how in ("nearest", "tour"):
            o, wall, cpu = _timed(pen_order, xy, how)
            assert len(np.unique(o)) == len(xy)
            row[how] = (tour.travel(xy, o), wall, cpu)
        try:
            row["vpype"] = vpype_linesort(xy)
        except ImportError:
            row["vpype"] = None
        rows.append(row)
    return rows


def bench_colour(size: int = 512, dot: float = 2.5):
    import cv2

    from .. import colour as C
    from ..params import StippleParams

    try:
        import skimage.data

        img, name = skimage.data.astronaut(), "astronaut (scikit-image)"
    except ImportError:
        y, x = np.mgrid[0:size, 0:size] / size
        img = np.stack([0.5 + 0.5 * np.sin(6 * x), 0.5 + 0.5 * np.cos(5 * y), x * y], -1)
        img, name = (img * 255).astype(np.uint8), "procedural"
    img = cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA)
    res, wall, cpu = _timed(C.stipple_colour, img, C.ColourParams(colors="cmyk"), StippleParams(size=dot))
    q = C.quality(img, res)
    q["photo_linear"] = C.photo_error(img, res)
    q["photo_code"] = C.photo_error(img, res, code_values=True)
    return dict(name=name, wall=wall, cpu=cpu, **q)


def bench_colour_video(w: int = 320, h: int = 180, frames: int = 12, dot: float = 2.5):
    """CMYK video through :func:`lbganim.video.pipeline.render_animation` (an MP4 in a temporary
    folder): a procedural colour picture panning 2 px a frame; the whole loop, frame 0 included."""
    import tempfile
    from pathlib import Path

    from .. import colour as C
    from ..flow import make_flow
    from ..params import AnimateParams, DensityParams, StippleParams
    from ..video.pipeline import Output, render_animation

    y, x = np.mgrid[0:h, 0:w] / h

    def frame(i):
        xs = x - 2.0 * i / h
        img = np.stack([0.5 + 0.5 * np.sin(6 * xs), 0.5 + 0.5 * np.cos(5 * y + 3 * xs), 0.3 + 0.6 * xs * y], -1)
        return (np.clip(img, 0, 1) * 255).astype(np.uint8)

    ap = AnimateParams()
    anim = C.ColourAnimator(C.ColourParams(colors="cmyk"), StippleParams(size=dot), DensityParams(), ap,
                            make_flow(ap.flow, scale=ap.flow_scale))
    with tempfile.TemporaryDirectory() as d:
        (stats, wall, cpu) = _timed(render_animation, ((i, frame(i)) for i in range(frames)), anim,
                                    [Output("video", str(Path(d) / "c.mp4"))], fps=25, size=(w, h))
    return dict(frames=frames, wall=wall, cpu=cpu, dots=int(np.mean(stats.points)), size=(w, h))


def run(quick: bool = False) -> None:
    import os

    print("\nlbganim plotter benchmark: pen-up travel (input px) and time (wall / cpu s)")
    print(f"load average {os.getloadavg()[0]:.2f}")
    for r in bench_order(quick=quick):
        nn, tt, vp = r["nearest"], r["tour"], r["vpype"]
        line = (f"{r['dots']:>7} dots: creation {r['creation']:.0f}, nearest {nn[0]:.0f} ({nn[1]:.2f}/{nn[2]:.2f} s), "
                f"tour {tt[0]:.0f} ({tt[1]:.2f}/{tt[2]:.2f} s)")
        if vp is not None:
            line += f", vpype linesort {vp[0]:.0f} ({vp[1]:.2f}/{vp[2]:.2f} s): tour / linesort = {tt[0] / vp[0]:.3f}"
        else:
            line += " (vpype not installed: no baseline)"
        print(line)
    c = bench_colour(256 if quick else 512)
    print(f"colour CMYK stipple of {c['name']}: {c['wall']:.1f} s wall / {c['cpu']:.1f} s cpu, dots per ink "
          f"{c['dots']}, tone error per ink {[round(t, 4) for t in c['tone_error']]}, "
          f"mean CIEDE2000 {c['ciede2000']:.2f} (blur sigma {c['sigma']:.2f} px); blurred by 1 % of the "
          f"side: {c['photo_linear']:.2f} in linear light (the metric), {c['photo_code']:.2f} on sRGB code "
          f"values (not the metric)")
    v = bench_colour_video(frames=6 if quick else 12)
    print(f"colour CMYK video {v['size'][0]}x{v['size'][1]}, {v['frames']} frames (frame 0 included), "
          f"{v['dots']} dots per frame: {v['frames'] / v['wall']:.2f} frames/s wall, "
          f"{v['cpu'] / v['frames']:.2f} s cpu per frame")


if __name__ == "__main__":
    run()
