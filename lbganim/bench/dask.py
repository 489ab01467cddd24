"""Shot-parallel benchmark: ``lbganim video`` sequential vs on a local Dask cluster.

A clip of :data:`SHOTS` hard-cut shots at 640x360 is synthesised from ``samples/hopper.jpg``
(each shot a different crop of the photograph, panning and zooming slowly) and encoded to
H.264 in a temporary folder, not timed. It is then rendered three ways through the CLI
(``-o out.mp4 --points-dir``):

* sequentially, one process, numba's default threads;
* on a LocalCluster of 2 single-threaded worker processes (``--workers 2``);
* on a LocalCluster with one worker per core of this machine.

The clusters are started apart from the renders (the render then goes through
``--scheduler``), so the table shows the render time and the cluster start-up separately;
``--workers N`` costs their sum. "CPU s" is the CPU time of the whole process tree (this
process, ffmpeg, the cluster's processes, start-up included): the work a render costs
whatever else runs on the machine, so its ratio to the sequential one is the overhead of
going parallel, measurable on a loaded machine where wall times are not. Every parallel render's points files are compared with the
sequential ones (they must be equal bit for bit). Kernels are compiled / loaded from the
numba cache by a warm-up render before anything is timed; each worker process loads them on
its first shot, which the render time includes.

Target: the 2-worker render at most 0.75 x the sequential time on a 2-core machine. A shared
machine makes absolute times noisy: the load average is printed with the ratios.
"""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

SHOTS = (22, 16, 20, 18, 24, 20)  # frames per shot (hard cuts between)
SHOTS_QUICK = (8, 6, 8, 6, 8, 6)
WIDTH, HEIGHT, FPS = 640, 360, 24.0
DOT = 2.5  # about 7k dots per frame on these crops
TARGET = 0.75


def make_clip(path: Path, shots=SHOTS, width=WIDTH, height=HEIGHT) -> None:
    """Hard-cut shots of hopper.jpg: shot s views its own window, panning and zooming."""
    import cv2
    import imageio_ffmpeg

    from ..io.frames import read_image

    here = Path(__file__).resolve().parent.parent / "samples" / "hopper.jpg"
    photo = cv2.cvtColor(read_image(str(here)), cv2.COLOR_RGB2GRAY).astype(np.float32) / 255.0
    ph, pw = photo.shape
    rng = np.random.default_rng(10)
    gen = imageio_ffmpeg.write_frames(str(path), (width, height), fps=FPS, codec="libx264",
                                      quality=None, macro_block_size=1, pix_fmt_out="yuv420p",
                                      output_params=["-crf", "16", "-preset", "veryfast"],
                                      ffmpeg_log_level="error")
    gen.send(None)
    for n in shots:
        # a window 0.35-0.8 of the photo's width, somewhere else each shot
        z0 = width / (pw * rng.uniform(0.35, 0.8))
        cx, cy = rng.uniform(0.3, 0.7) * pw, rng.uniform(0.3, 0.7) * ph
        vx, vy = rng.uniform(-1.5, 1.5, 2)
        for t in range(n):
            z = z0 * 1.003 ** t
            m = np.array([[z, 0.0, width / 2 - z * (cx + vx * t)],
                          [0.0, z, height / 2 - z * (cy + vy * t)]], np.float32)
            f = cv2.warpAffine(photo, m, (width, height), flags=cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_REFLECT)
            u8 = (np.clip(f, 0, 1) * 255.0 + 0.5).astype(np.uint8)
            gen.send(np.ascontiguousarray(np.repeat(u8[:, :, None], 3, axis=2)))
    gen.close()


def _render(clip: Path, out: Path, extra=()) -> float:
    """Wall time of a fresh ``lbganim video`` process, as a user would run it."""
    import subprocess
    import sys

    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "lbganim", "video", str(clip), "-o", str(out / "out.mp4"),
                           "--points-dir", str(out / "pts"), "--size", str(DOT), "-q", *extra],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"render failed ({proc.returncode}): {proc.stderr.strip()[-300:]}")
    return time.perf_counter() - t0


def _cpu() -> float:
    """CPU seconds of this process and of every child it has waited for (ffmpeg, clusters)."""
    import resource

    a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime


def _same_points(a: Path, b: Path) -> bool:
    names = sorted(p.name for p in a.glob("frame_*.npz"))
    if names != sorted(p.name for p in b.glob("frame_*.npz")):
        return False
    for name in names:
        with np.load(a / name) as x, np.load(b / name) as y:
            if any(not np.array_equal(x[k], y[k]) for k in ("xy", "diameter", "id")):
                return False
    return True


def _load() -> str:
    try:
        return "load average " + " / ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "load average unknown"


def run(quick: bool = False, out=print) -> dict:
    """Time the three renders; print a table with ``out``; returns the figures."""
    import logging

    from distributed import LocalCluster

    from ..warmup import warmup

    shots = SHOTS_QUICK if quick else SHOTS
    cores = os.cpu_count() or 1
    out(f"shot-parallel video: {len(shots)} shots, {sum(shots)} frames at {WIDTH}x{HEIGHT}, dot {DOT} px, "
        f"{cores} cores; {_load()}")
    figures = {}
    with tempfile.TemporaryDirectory(prefix="lbganim-bench-dask-") as tmp:
        tmp = Path(tmp)
        clip = tmp / "clip.mp4"
        make_clip(clip, shots)
        warmup()
        make_clip(tmp / "warm.mp4", (3, 2), 160, 90)
        _render(tmp / "warm.mp4", tmp / "warm")  # OpenCV, ffmpeg and numba ready
        c0 = _cpu()
        seq = _render(clip, tmp / "seq")
        seq_cpu = _cpu() - c0
        figures["sequential"] = dict(render=seq, cpu=seq_cpu)
        out(f"  {'run':<24}{'start-up s':>11}{'render s':>10}{'x seq':>8}{'x seq incl. start':>19}"
            f"{'CPU s':>8}{'x seq':>7}")
        out(f"  {'sequential':<24}{'':>11}{seq:>10.1f}{1.0:>8.2f}{'':>19}{seq_cpu:>8.1f}{1.0:>7.2f}")
        for workers in sorted({2, cores}):
            c0 = _cpu()
            t0 = time.perf_counter()
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   host="127.0.0.1", dashboard_address=None, silence_logs=logging.ERROR)
            start = time.perf_counter() - t0
            try:
                dest = tmp / f"w{workers}"
                t = _render(clip, dest, ["--scheduler", cluster.scheduler_address])
            finally:
                cluster.close()
            cpu = _cpu() - c0
            equal = _same_points(tmp / "seq" / "pts", dest / "pts")
            figures[f"workers{workers}"] = dict(startup=start, render=t, ratio=t / seq,
                                                ratio_with_startup=(t + start) / seq, cpu=cpu,
                                                cpu_ratio=cpu / seq_cpu, equal=equal)
            label = f"--workers {workers}" + ("" if equal else "  POINTS DIFFER")
            out(f"  {label:<24}{start:>11.1f}{t:>10.1f}{t / seq:>8.2f}{(t + start) / seq:>19.2f}"
                f"{cpu:>8.1f}{cpu / seq_cpu:>7.2f}")
    ratio = figures["workers2"]["ratio"]
    out(f"  target: --workers 2 render <= {TARGET} x sequential: {'met' if ratio <= TARGET else 'missed'} "
        f"({ratio:.2f}); {_load()}")
    return figures


if __name__ == "__main__":
    run()
