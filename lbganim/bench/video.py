"""Video benchmark: coherent stippling of H.264 clips, end to end (``lbganim bench``).

Three clips are generated first and not timed, over a large synthetic "photograph"
(multi-octave smoothed noise with some dark shapes): 1280x720 panned and zoomed (camera
motion), 1280x720 with a fixed camera and a few dark discs walking across, and 1920x1080
panned and zoomed. Each is stippled twice:

* in this process through :func:`lbganim.video.pipeline.render_animation`, as ``lbganim video``
  does it (decode, density, DIS fast flow, advection, LBG iterations, rendering, H.264),
  with the time of every stage per frame (frame 0, a full convergence from one point, is
  reported apart) and the share of cells recomputed per frame (``FrameResult.recomputed``:
  cell statistics computed over cells iterated, 1 without an active set);
* as a user runs it: ``lbganim video clip.mp4 -o out.mp4`` in a fresh process, timed from
  start-up to the closed file (imports, warm-up, frame 0 and encoding included).

The dot sizes are the targets' (``--size 5.5``: about 21k dots at 720p and 47k at
1080p; ``--size 4`` on the static camera); each clip has 120 frames (12 with ``--quick``).
Targets (whole process, 2 cores): >= 12 frames/s at 1280x720 with camera motion (>= 10
with ``--points-dir``), >= 6 at 1920x1080, >= 30 with a static camera at 768x576.

Timings on a shared 2-core machine are noisy: per-stage figures are medians over the
frames (the mean is printed beside them).
"""
from __future__ import annotations

import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

DOTS = 20_000
#: "decode" is the main loop's wait for the next prepared frame; "density", "flow" and
#: "motion" (the flow kept where the frames show motion, the active grid's coarse maps:
#: lbganim.video.animate.Motion) run on the prefetch thread, beside the stippler
STAGES = ("decode", "density", "flow", "motion", "advect", "stipple", "render+encode")


# -- the clip ------------------------------------------------------------------------------------
def _big_picture(width: int, height: int, seed: int = 0) -> np.ndarray:
    """float32 (height, width) grey in [0, 1]: octaves of smoothed noise plus dark shapes."""
    import cv2

    rng = np.random.default_rng(seed)
    g = np.zeros((height, width), np.float32)
    for octave, weight in ((8, 1.0), (24, 0.6), (72, 0.35), (216, 0.2)):
        small = rng.random((max(2, height * octave // width), octave)).astype(np.float32)
        g += weight * cv2.resize(small, (width, height), interpolation=cv2.INTER_CUBIC)
    g = (g - g.min()) / (np.ptp(g) + 1e-9)
    for _ in range(40):  # shapes: edges the flow can lock on to, and dense ink
        c = (int(rng.integers(0, width)), int(rng.integers(0, height)))
        r = int(rng.integers(width // 80, width // 20))
        cv2.circle(g, c, r, float(rng.uniform(0.0, 0.3)), thickness=int(rng.choice([-1, 3, 8])),
                   lineType=cv2.LINE_AA)
    g = cv2.GaussianBlur(g, (0, 0), 1.0)
    return np.clip(g, 0.0, 1.0)


def make_clip(path: Path, width: int, height: int, frames: int, fps: float = 24.0, *,
              static: bool = False) -> None:
    """Write ``frames`` frames of a pan + zoom over the big picture as H.264 (not timed).

    ``static``: a fixed camera instead, with a few dark discs walking across the picture
    (most of the frame does not change, as in a surveillance or a tripod shot).
    """
    import cv2
    import imageio_ffmpeg

    big = _big_picture(2 * width, 2 * height)
    bh, bw = big.shape
    gen = imageio_ffmpeg.write_frames(str(path), (width, height), fps=fps, codec="libx264",
                                      quality=None, macro_block_size=1, pix_fmt_out="yuv420p",
                                      output_params=["-crf", "16", "-preset", "veryfast"],
                                      ffmpeg_log_level="error")
    gen.send(None)
    for t in range(frames):
        # the view: z output pixels per big-picture pixel, zooming in 0.4 % per frame, its
        # centre panning 3 px right and 1.2 px down (big-picture pixels) per frame
        z = 0.75 * (1.0 if static else 1.004 ** t)
        cx, cy = (0.42 * bw, 0.45 * bh) if static else (0.42 * bw + 3.0 * t, 0.45 * bh + 1.2 * t)
        m = np.array([[z, 0.0, width / 2 - z * cx],
                      [0.0, z, height / 2 - z * cy]], np.float32)
        f = cv2.warpAffine(big, m, (width, height), flags=cv2.INTER_LINEAR,
                           borderMode=cv2.BORDER_REFLECT)
        if static:
            for k in range(4):  # walkers: 2-3 px per frame, each its own lane
                x = int((0.1 + 0.2 * k) * width + (2.0 + 0.3 * k) * t) % width
                y = int((0.2 + 0.2 * k) * height)
                cv2.circle(f, (x, y), max(height // 40, 2), 0.1, thickness=-1, lineType=cv2.LINE_AA)
        u8 = (f * 255.0 + 0.5).astype(np.uint8)
        gen.send(np.ascontiguousarray(np.repeat(u8[:, :, None], 3, axis=2)))
    gen.close()


# -- instrumentation -----------------------------------------------------------------------------
def _timed_source(source, log: list):
    """Yield the source's frames, logging (request time, decode seconds, process CPU time)."""
    it = iter(source)
    while True:
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            item = next(it)
        except StopIteration:
            log.append((t0, 0.0, c0))  # the loop's end: closes the last frame's interval
            return
        log.append((t0, time.perf_counter() - t0, c0))
        yield item


def _recording_animator(*args):
    from ..video.animate import Animator

    class Recording(Animator):
        def __init__(self, *a):
            super().__init__(*a)
            self.log = []

        def frame(self, *a, **k):
            fr = super().frame(*a, **k)
            self.log.append(dict(fr.timings, cut=fr.cut, dots=len(fr.result.xy), recomputed=fr.recomputed))
            return fr

    return Recording(*args)


def stipple_clip(clip: Path, out: Path, dot: float, frames: int | None = None) -> dict:
    """Render ``clip`` to ``out`` (H.264) through render_animation; per-frame timings."""
    from ..video.animate import AnimateParams
    from ..flow import make_flow
    from ..io.frames import open_source
    from ..params import DensityParams, RenderParams, StippleParams
    from ..video.pipeline import parse_outputs, render_animation

    ap = AnimateParams(flow="dis-fast", frame_iterations=4)
    sp, dp, rp = StippleParams(size=dot), DensityParams(), RenderParams()
    anim = _recording_animator(sp, dp, ap, make_flow(ap.flow, scale=ap.flow_scale))
    src_log: list = []
    with open_source(clip, frames=frames) as source:
        t0 = time.perf_counter()
        stats = render_animation(_timed_source(source, src_log), anim, parse_outputs([str(out)]),
                                 fps=source.fps, size=source.size, render=rp)
        wall = time.perf_counter() - t0
    return dict(size=source.size, stats=stats, wall=wall, src=src_log, frames=anim.log, ap=ap)


def whole_process(clip: Path, out: Path, dot: float, points_dir: Path | None = None) -> float:
    """Seconds of ``lbganim video clip --size dot -o out.mp4`` (``--points-dir`` too where
    given) in a fresh process, from start-up to the closed file (imports, warm-up, frame 0
    and encoding included)."""
    import subprocess
    import sys

    extra = ["--points-dir", str(points_dir), "--replace"] if points_dir is not None else []
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "lbganim", "video", str(clip), "--size", f"{dot:.4f}",
                        "-o", str(out), "-q", *extra], capture_output=True, text=True, timeout=3600)
    if p.returncode != 0:
        raise RuntimeError(f"lbganim video failed: {(p.stderr.strip().splitlines() or ['?'])[-1]}")
    return time.perf_counter() - t0


def warm_up() -> None:
    """Compile / load every kernel and start OpenCV and ffmpeg once, on a tiny animation."""
    from ..warmup import warmup

    warmup()
    with tempfile.TemporaryDirectory(prefix="lbganim-bench-warm-") as tmp:
        clip = Path(tmp) / "warm.mp4"
        make_clip(clip, 160, 96, 4)
        stipple_clip(clip, Path(tmp) / "out.mp4", dot=3.0)


# -- report ----------------------------------------------------------------------------------------
def _ms(values) -> tuple[float, float]:
    v = [1000.0 * x for x in values]
    return (statistics.median(v), statistics.fmean(v)) if v else (math.nan, math.nan)


def report(run: dict, label: str, target: float | None = None) -> dict:
    """Print the per-stage table of one render; returns the medians (ms) and fps.
    ``target``: frames/s, whose CPU budget per frame on this machine's cores is printed."""
    w, h = run["size"]
    log, src = run["frames"], run["src"]
    n = len(log)
    # per-frame loop time: from one frame's request to the next (the last one ends at close)
    starts = [t for t, _, _ in src]
    loop = [b - a for a, b in zip(starts, starts[1:])]
    cpu = [b[2] - a[2] for a, b in zip(src, src[1:])]
    steady = range(1, n)  # frame 0 is a full convergence from one point
    per_stage = {
        "decode": [src[i][1] for i in steady],
        "density": [log[i].get("density", 0.0) for i in steady],
        "flow": [log[i].get("flow", 0.0) for i in steady],
        "motion": [log[i].get("motion", 0.0) for i in steady],
        "advect": [log[i].get("advect", 0.0) for i in steady],
        "stipple": [log[i].get("stipple", 0.0) for i in steady],
    }
    # the frame loop's own time drawing frames and handing them to the encoder (a video
    # alone is drawn on its encoder thread, beside the next frame), a frame on average
    # over the render (the loop keeps its total; decoding, density and flow run ahead
    # on the prefetch thread)
    stats = run["stats"]
    per_stage["render+encode"] = [stats.timings.get("render+encode", 0.0) / max(n, 1)] * len(steady)
    frame_times = [loop[i] for i in steady if i < len(loop)]
    dots = [log[i]["dots"] for i in range(n)]
    # share of the cells recomputed per frame, where the animator reports it (an active
    # set: "recomputed" cells of a frame); every cell otherwise
    rec = [log[i]["recomputed"] for i in steady if "recomputed" in log[i]]
    cuts = sum(1 for i in steady if log[i]["cut"])
    ap = run["ap"]
    print(f"\n{label}: {w}x{h}, {n} frames, {int(statistics.median(dots))} dots per frame (median), "
          f"{ap.frame_iterations} LBG iterations ({ap.camera_iterations} over-relaxed by {ap.camera_overrelax:g} "
          f"where the camera moves) + {ap.frame_relax} relaxation per frame, {ap.flow} flow, H.264 out")
    print(f"  frame 0 (converged from one point, not in the rates): "
          f"{1000 * (log[0].get('stipple', 0.0) + log[0].get('density', 0.0)):.0f} ms, {dots[0]} dots")
    if cuts:
        print(f"  warning: {cuts} frame(s) taken for scene cuts (re-converged); they raise the means")
    print(f"  {'stage':<15}{'median ms':>10}{'mean ms':>10}")
    med = {}
    for k in STAGES:
        m, a = _ms(per_stage[k])
        med[k] = m
        print(f"  {k:<15}{m:>10.1f}{a:>10.1f}")
    m, a = _ms(frame_times)
    c, _ = _ms([cpu[i] for i in steady if i < len(cpu)])
    print(f"  {'frame (all)':<15}{m:>10.1f}{a:>10.1f}   (CPU time of all threads: {c:.0f} ms median)")
    if target:
        import os

        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
        print(f"  CPU budget at {target:g} frames/s on {cores} cores: {1000.0 * cores / target:.0f} ms a frame "
              f"(this render: {c:.0f})")
    if rec:
        print(f"  cells recomputed per frame: {100 * statistics.median(rec):.1f} % (median)")
    fps_median = 1000.0 / m if m > 0 else math.nan
    total = run["wall"]
    fps_all = n / total if total > 0 else math.nan
    enc_tail = stats.timings.get("render+encode", 0.0)
    print(f"  end to end: {fps_median:.1f} frames/s (1 / median frame time), "
          f"{fps_all:.1f} frames/s over the whole render incl. frame 0 and closing the video "
          f"({total:.1f} s; render+encode total {enc_tail:.2f} s)")
    return dict(median_ms=med, frame_ms=m, fps=fps_median, dots=int(statistics.median(dots)),
                recomputed=statistics.median(rec) if rec else 1.0)


#: (label, width, height, dot size, static camera, whole-process target frames/s, also with
#: --points-dir and its target): the rows of the engine's speed targets
CLIPS = (("1280x720, camera motion", 1280, 720, 5.5, False, 12.0, 10.0),
         ("1920x1080, camera motion", 1920, 1080, 5.5, False, 6.0, None),
         ("768x576, static camera", 768, 576, 4.0, True, 30.0, None))


def run(quick: bool = False) -> None:
    """Print the video benchmark: per-stage times in this process, then the whole process
    (``lbganim video`` from start-up to the closed file) on the same clip."""
    import numba

    # 120 frames: the engine's targets are whole-process rates over 120-frame clips
    n = 12 if quick else 120
    print("lbganim video benchmark (render_animation: decode -> density -> DIS flow -> advect -> "
          "LBG -> render -> H.264)")
    print(f"numba threads: {numba.get_num_threads()}; timings on a shared machine are noisy: "
          f"per-stage medians over the frames, mean beside")
    t0 = time.perf_counter()
    warm_up()
    print(f"warm-up (kernels, OpenCV, ffmpeg on a tiny clip): {time.perf_counter() - t0:.1f} s")

    rows = []
    with tempfile.TemporaryDirectory(prefix="lbganim-bench-video-") as tmp:
        tmp = Path(tmp)
        for label, w, h, dot, static, target, points_target in CLIPS:
            clip = tmp / f"clip{w}{'s' if static else ''}.mp4"
            make_clip(clip, w, h, n, static=static)
            r = report(stipple_clip(clip, tmp / "out.mp4", dot), f"{label} (--size {dot:g})", target)
            wall = whole_process(clip, tmp / "whole.mp4", dot)
            print(f"  whole process (lbganim video, fresh process, {n} frames): {wall:.1f} s, "
                  f"{n / wall:.1f} frames/s (target >= {target:g})")
            rows.append((label, dot, r["dots"], n / wall, target, r["recomputed"]))
            if points_target is not None:
                wall = whole_process(clip, tmp / "whole.mp4", dot, points_dir=tmp / "points")
                print(f"  the same with --points-dir (a points file a frame): {wall:.1f} s, "
                      f"{n / wall:.1f} frames/s (target >= {points_target:g})")
                rows.append((label + ", --points-dir", dot, r["dots"], n / wall, points_target,
                             r["recomputed"]))
    print(f"\n{'clip':<40}{'size':>5}{'dots':>7}{'whole fps':>11}{'target':>8}{'recomputed':>12}")
    for label, dot, dots, fps, target, rec in rows:
        print(f"{label:<40}{dot:>5g}{dots:>7}{fps:>11.1f}{target:>8g}{100 * rec:>11.0f}%")


if __name__ == "__main__":  # pragma: no cover
    run()
