"""Tone of a stippled animation against stills of the same frames (``python -m lbganim.bench.tone``).

For a clip (a video file, or the Mandelbrot zoom) every frame is stippled by the
:class:`~lbganim.video.animate.Animator` as ``lbganim video`` / ``lbganim mandelbrot`` does, and
every ``--every``-th frame is also stippled as a still image (:func:`lbganim.stipple_image`
on that frame's darkness, same parameters and seed, from one point as the animation's
first frame starts: ``start_set = "point"``). Printed per sampled frame:

* ``ratio`` - the frame's tone error over the still's, both measured by
  :func:`lbganim.metrics.coherence.tone_error` at one blur (twice the still's dot spacing);
* ``survival`` - share of the previous frame's dots (still inside) whose id lives on;
* ``flicker`` - flow-compensated tone-scale flicker of the dots over that of the input,
  summed over the frames since the last sample;
* ``recomputed`` - share of the cells whose statistics the frame recomputed.

The still reference is the expensive part (a full run per sampled frame).
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np


def _points(res):
    return dict(xy=res.xy, diameter=res.diameter, id=res.id, width=res.width, height=res.height)


def _still(rho, sp, cache, index):
    """The still of one frame, from ``cache`` (a folder) when it holds it."""
    from pathlib import Path

    from .. import stipple_image
    from ..io.points import load_points, save_points

    sp = sp.replace(start_set="point")  # the reference the video's tone figures were measured against
    path = None
    if cache is not None:
        import hashlib

        digest = hashlib.sha1(repr(sp).encode() + np.ascontiguousarray(rho).tobytes()).hexdigest()[:16]
        key = f"{index:06d}_{digest}.npz"
        path = Path(cache) / key
        if path.exists():
            return load_points(path)
    res = stipple_image(None, sp, density=rho)
    pts = _points(res)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        save_points(path, res.xy, res.diameter, res.id, res.width, res.height)
    return pts


def measure(frames, animator, *, every=5, stills=True, out=sys.stdout, png_dir=None, moved=None,
            cache=None):
    """Run ``frames`` ((index, frame) pairs as for :func:`lbganim.video.animate.prepare_frames`)
    through ``animator``; print a row every ``every`` frames; return the rows (dicts).

    ``moved(xy, index)`` moves frame index-1's dots to frame index for analytic flows
    (survival); otherwise the estimated flow is used.
    """
    from ..video.animate import prepare_frames
    from ..metrics import coherence as M

    rows, prev, prev_rho = [], None, None
    acc = dict(num=0.0, den=0.0, surv=[], share=[], n=0)
    print(f"{'frame':>5} {'dots':>6} {'ratio':>6} {'video':>7} {'still':>7} {'survival':>8} "
          f"{'flicker':>7} {'recomp':>6} {'ms':>6}", file=out, flush=True)
    for index, prep in prepare_frames(frames, animator):
        t0 = time.perf_counter()
        fr = animator.frame(index, prepared=prep)
        ms = 1e3 * (time.perf_counter() - t0)
        pts = _points(fr.result)
        rho = prep.rho
        h, w = rho.shape
        if prev is not None and not fr.cut:
            if moved is not None:
                mv = moved(prev["xy"], index)
                r = M.pair(prev, pts, moved=mv)
                flow = animator.flow.dense(w, h, index - 1)
            else:
                from ..flow import field_on_frames

                flow = field_on_frames(prep.flow, w, h)
                r = M.pair(prev, pts, flow)
            f = M.flicker(prev, pts, prev_rho, rho, flow)
            acc["num"] += f["flicker_tone_abs"]
            acc["den"] += f["flicker_tone_input"]
            acc["surv"].append(r["survival"])
        acc["share"].append(fr.recomputed)
        row = dict(frame=index, dots=len(pts["xy"]), ms=ms)
        if index % every == 0:
            row["survival"] = float(np.nanmin(acc["surv"])) if acc["surv"] else float("nan")
            row["flicker"] = acc["num"] / acc["den"] if acc["den"] > 0 else float("nan")
            row["recomputed"] = float(np.mean(acc["share"]))
            if stills:
                sp = _still(rho, animator.sp, cache, index)
                sigma = max(2.0 * M.spacing(sp["xy"]), 1.0)
                row["video"] = M.tone_error(pts, rho, sigma=sigma)
                row["still"] = M.tone_error(sp, rho, sigma=sigma)
                row["ratio"] = row["video"] / row["still"]
                if png_dir is not None:
                    _pngs(png_dir, index, pts, sp, rho)
            else:
                row["video"] = M.tone_error(pts, rho)
                row["still"] = row["ratio"] = float("nan")
            print(f"{index:5d} {row['dots']:6d} {row['ratio']:6.2f} {row['video']:7.4f} "
                  f"{row['still']:7.4f} {row['survival']:8.3f} {row['flicker']:7.2f} "
                  f"{row['recomputed']:6.2f} {ms:6.0f}", file=out, flush=True)
            acc = dict(num=0.0, den=0.0, surv=[], share=[], n=0)
        rows.append(row)
        prev, prev_rho = pts, rho
    return rows


def measure_colour(frames, animator, *, every=10, out=sys.stdout, png_dir=None):
    """The colour form of :func:`measure`: ``animator`` a
    :class:`~lbganim.colour.ColourAnimator`; every ``every``-th frame is also stippled as
    a colour still (:func:`lbganim.colour.stipple_colour`, same parameters and seeds), and
    both are measured by :func:`lbganim.colour.quality`: per ink the tone error of the
    rendered dots (blurred at twice that ink's dot spacing), its ratio video / still, and
    the mean CIEDE2000 of the blurred pictures. Returns the rows (dicts)."""
    from .. import colour as C

    rows = []
    names = animator.names
    print(f"{'frame':>5} {'dots':>6} " + " ".join(f"{n[:7]:>7}" for n in names) + "  ratio per ink"
          + f"{'':>{max(0, 8 * len(names) - 13)}} {'dE00':>5} {'still':>5} {'ms':>6}", file=out, flush=True)
    for index, frame in frames:
        t0 = time.perf_counter()
        fr = animator.frame(index, frame)
        ms = 1e3 * (time.perf_counter() - t0)
        if index % every:
            continue
        cov = C.coverages(C.to_rgb(frame), animator.cp, animator.table)
        video = C.ColourResult(fr.result.layers, names, animator.colours, cov)
        qv = C.quality(frame, video)
        still = C.stipple_colour(frame, animator.cp, animator.sp, animator.dp)
        qs = C.quality(frame, still)
        ratio = [a / b if b > 0 else float("nan") for a, b in zip(qv["tone_error"], qs["tone_error"])]
        rows.append(dict(frame=index, dots=len(fr.result.xy), tone=qv["tone_error"], still_tone=qs["tone_error"],
                         ratio=ratio, ciede2000=qv["ciede2000"], still_ciede2000=qs["ciede2000"], ms=ms))
        print(f"{index:5d} {len(fr.result.xy):6d} " + " ".join(f"{t:7.4f}" for t in qv["tone_error"]) + "  "
              + " ".join(f"{r:7.2f}" for r in ratio) + f" {qv['ciede2000']:5.2f} {qs['ciede2000']:5.2f} {ms:6.0f}",
              file=out, flush=True)
        if png_dir is not None:
            from pathlib import Path

            import imageio.v3 as iio

            Path(png_dir).mkdir(parents=True, exist_ok=True)
            from ..io.image import to_rgb_u8

            pics = [to_rgb_u8(frame), C.render(video.layers, video.inks), C.render(still.layers, still.inks)]
            iio.imwrite(Path(png_dir) / f"{index:06d}.png", np.concatenate(pics, axis=1))
    r = np.array([row["ratio"] for row in rows])
    t = np.array([row["tone"] for row in rows])
    print("per ink (" + ", ".join(names) + f"): tone error max {np.round(t.max(0), 4).tolist()}, ratio to "
          f"still max {np.round(r.max(0), 2).tolist()} mean {np.round(r.mean(0), 2).tolist()}; CIEDE2000 "
          f"{min(x['ciede2000'] for x in rows):.2f}-{max(x['ciede2000'] for x in rows):.2f} (stills "
          f"{min(x['still_ciede2000'] for x in rows):.2f}-{max(x['still_ciede2000'] for x in rows):.2f})",
          file=out)
    return rows


def _pngs(folder, index, video, still, rho):
    from pathlib import Path

    import imageio.v3 as iio

    from ..render import raster

    Path(folder).mkdir(parents=True, exist_ok=True)
    w, h = int(video["width"]), int(video["height"])
    a = raster(video["xy"], video["diameter"], w, h)
    b = raster(still["xy"], still["diameter"], w, h)
    c = ((1.0 - rho) * 255.0 + 0.5).astype(np.uint8)
    iio.imwrite(Path(folder) / f"{index:06d}.png", np.concatenate([c, a, b], axis=1))


def summary(rows, out=sys.stdout):
    s = [r for r in rows if "ratio" in r]
    ratio = np.array([r["ratio"] for r in s])
    surv = np.array([r["survival"] for r in s[1:]])
    flick = np.array([r["flicker"] for r in s[1:]])
    share = np.array([r["recomputed"] for r in s[1:]])
    print(f"ratio to still: max {np.nanmax(ratio):.2f}, mean {np.nanmean(ratio):.2f}, "
          f"last {ratio[-1]:.2f}; survival min {np.nanmin(surv) if len(surv) else np.nan:.3f}; "
          f"flicker {np.nanmean(flick) if len(flick) else np.nan:.2f}; "
          f"recomputed {np.nanmean(share) if len(share) else np.nan:.2f}", file=out)


def main(argv=None):
    from .. import params as P
    from ..video.animate import AnimateParams, Animator

    ap_ = argparse.ArgumentParser(prog="python -m lbganim.bench.tone", description=__doc__,
                                  formatter_class=argparse.RawDescriptionHelpFormatter)
    ap_.add_argument("clip", help="a video file, or 'mandelbrot' for the zoom of make demo")
    ap_.add_argument("--frames", type=int, default=60)
    ap_.add_argument("--start", type=int, default=0)
    ap_.add_argument("--every", type=int, default=5, help="still reference every N frames")
    ap_.add_argument("--resize", default=None, help="factor or WxH for the clip")
    ap_.add_argument("--size", type=float, default=3.0, help="dot size")
    ap_.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="an AnimateParams field, e.g. --set active_set=false")
    ap_.add_argument("--no-stills", action="store_true")
    ap_.add_argument("--png", help="folder for side-by-side PNGs (input | video | still)")
    ap_.add_argument("--cache", help="folder keeping the stills between runs")
    ap_.add_argument("--colors", choices=("cmyk",), help="colour inks (per-ink tone and CIEDE2000)")
    ap_.add_argument("--palette", help="colour pens as hex, comma-separated")
    a = ap_.parse_args(argv)
    over = {}
    for kv in a.set:
        k, v = kv.split("=", 1)
        over[k] = {"true": True, "false": False}.get(v.lower(), v)
        for typ in (int, float):
            try:
                over[k] = typ(v)
                break
            except ValueError:
                pass
    ap = AnimateParams(**over)
    sp = P.StippleParams(size=a.size)
    moved = None
    if a.clip == "mandelbrot":
        from ..mandelbrot.source import zoom_animator, zoom_frames
        from ..params import MandelbrotParams

        mp = MandelbrotParams(frames=a.frames)
        src = zoom_frames(mp)
        anim = zoom_animator(mp, sp, ap)
        moved = lambda xy, index: anim.flow.move(xy)  # noqa: E731
        rows = measure(src, anim, every=a.every, stills=not a.no_stills, png_dir=a.png, moved=moved, cache=a.cache)
    elif a.colors or a.palette:
        from ..colour import ColourAnimator, ColourParams
        from ..flow import make_flow
        from ..io.frames import open_source, parse_resize

        cp = ColourParams(colors=a.colors or "black", palette=a.palette)
        anim = ColourAnimator(cp, sp, P.DensityParams(), ap, make_flow(ap.flow, scale=ap.flow_scale))
        with open_source(a.clip, start=a.start, frames=a.frames, resize=parse_resize(a.resize)) as src:
            measure_colour(src, anim, every=a.every, png_dir=a.png)
        return
    else:
        from ..flow import make_flow
        from ..io.frames import open_source, parse_resize

        anim = Animator(sp, P.DensityParams(), ap, make_flow(ap.flow, scale=ap.flow_scale))
        with open_source(a.clip, start=a.start, frames=a.frames, resize=parse_resize(a.resize)) as src:
            rows = measure(src, anim, every=a.every, stills=not a.no_stills, png_dir=a.png, cache=a.cache)
    summary(rows)


if __name__ == "__main__":
    main()
