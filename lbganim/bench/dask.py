"""Shot-parallel benchmark: ``lbganim video`` sequential vs on a local Dask cluster.

A clip of :data:`SHOTS` hard-cut shots at 640x360 is synthesised from ``samples/hopper.jpg``
(each shot a different crop of the photograph, panning and zooming slowly) and encoded to
H.264 in a temporary folder, not timed. It is then rendered through the CLI
(``-o out.mp4 --points-dir``):

* sequentially, one process, numba's default threads;
* on a LocalCluster of 2 single-threaded worker processes (``--workers 2``);
* on a LocalCluster with one worker per core of this machine (if not 2).

Each parallel render is ``--workers N`` as a user runs it: the wall time includes starting the
cluster (a forkserver imports Dask and lbganim once, the workers forked from it load the
numba cache on their first shot), the cut scan and the join of the segments. The start-up
alone (a fresh process that starts the cluster as ``--workers`` does, from importing lbganim
to the workers ready) is shown beside it. "CPU s" is the CPU time of the whole process tree
(the command, ffmpeg, the forkserver and the workers): the work a render costs whatever else runs
on the machine, so its ratio to the sequential one is the overhead of going parallel,
measurable on a loaded machine where wall times are not. "bound" is that CPU time spread
over the cores a run can use, over the sequential wall time: the ratio the run would reach
with every core busy from its start to its end (its fixed start-up included). The rounds
are interleaved (sequential, then each worker count, ``repeat`` times) so that each ratio
compares runs made in the same minute; the summary gives the medians. Every parallel render's points files are
compared with the sequential ones (they must be equal bit for bit). Kernels are compiled /
loaded from the numba cache by a warm-up render before anything is timed.

Target: ``--workers 2`` at most 0.75 x the sequential time on a 2-core machine. A shared
machine makes absolute times noisy: the load average is printed with every row.
"""
from __future__ import annotations

import contextlib
import itertools
import os
import tempfile
import time
from pathlib import Path

import numpy as np

SHOTS = (22, 16, 20, 18, 24, 20)  # frames per shot (hard cuts between)
SHOTS_QUICK = (8, 6, 8, 6, 8, 6)
WIDTH, HEIGHT, FPS = 640, 360, 24.0
DOT = 2.5  # about 29k dots per frame on these crops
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


def _render(clip: Path, out: Path, extra=()) -> tuple[float, float]:
    """Wall time of a fresh ``lbganim video`` process, as a user would run it, and the CPU
    seconds of the processes that :func:`_cpu` cannot see: a local cluster's workers are
    forked from a forkserver, which reaps them, and which nobody waits for (it ends when
    the command does). Its times, with its children's, are read until it ends."""
    import subprocess
    import sys

    import psutil

    log = tempfile.TemporaryFile("w+")  # not a pipe: nobody reads it while the command runs
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "lbganim", "video", str(clip), "-o", str(out / "out.mp4"),
                             "--points-dir", str(out / "pts"), "--size", str(DOT), "-q", "--replace",
                             *extra],  # each round replaces the last round's frames
                            stdout=subprocess.DEVNULL, stderr=log, text=True)
    me, servers, cpu = psutil.Process(proc.pid), {}, {}
    for k in itertools.count():
        if k % 10 == 0 and not servers:  # a scan of every process: not too often
            with contextlib.suppress(psutil.Error):
                for c in me.children():
                    if "forkserver" in " ".join(c.cmdline()):
                        servers[c.pid] = c
        for pid, c in list(servers.items()):
            try:
                t = c.cpu_times()
                cpu[pid] = t.user + t.system + t.children_user + t.children_system
            except psutil.Error:
                del servers[pid]
        if proc.poll() is not None and not servers:
            break
        time.sleep(0.05)
    wall = time.perf_counter() - t0
    log.seek(0)
    err = log.read()
    log.close()
    if proc.returncode != 0:
        raise RuntimeError(f"render failed ({proc.returncode}): {err.strip()[-300:]}")
    return wall, sum(cpu.values())


def _cpu() -> float:
    """CPU seconds of every child this process has waited for (the commands, and whatever
    they waited for: ffmpeg) - not its own, which is the polling of :func:`_render`."""
    import resource

    b = resource.getrusage(resource.RUSAGE_CHILDREN)
    return b.ru_utime + b.ru_stime


def _same_points(a: Path, b: Path) -> bool:
    names = sorted(p.name for p in a.glob("frame_*.npz"))
    if names != sorted(p.name for p in b.glob("frame_*.npz")):
        return False
    for name in names:
        with np.load(a / name) as x, np.load(b / name) as y:
            if any(not np.array_equal(x[k], y[k]) for k in ("xy", "diameter", "id")):
                return False
    return True


def _load(short: bool = False) -> str:
    try:
        avg = os.getloadavg()
    except OSError:
        return "" if short else "load average unknown"
    return f"{avg[0]:.1f}" if short else "load average " + " / ".join(f"{v:.2f}" for v in avg)


def _cluster_start(workers: int) -> float:
    """Seconds a fresh process takes to start (as ``--workers`` does) and close the local
    cluster, from importing lbganim on (no render)."""
    import subprocess
    import sys

    code = ("import time; t0 = time.perf_counter()\n"
            "from lbganim.video.distributed import connect, prestart_local_workers\n"
            "prestart_local_workers()\n"
            f"with connect(workers={workers}) as client:\n"
            f"    client.wait_for_workers({workers})\n"
            "print(time.perf_counter() - t0)\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"cluster start failed: {p.stderr.strip()[-300:]}")
    return float(p.stdout.split()[-1])


def run(quick: bool = False, out=print, repeat: int = 3) -> dict:
    """Time the renders, ``repeat`` rounds interleaved (sequential, then each worker count,
    so every ratio compares runs made under the same load); print a table with ``out``;
    returns the figures (the medians of the rounds' ratios)."""
    from ..warmup import warmup

    shots = SHOTS_QUICK if quick else SHOTS
    cores = os.cpu_count() or 1
    counts = sorted({2, cores})
    out(f"shot-parallel video: {len(shots)} shots, {sum(shots)} frames at {WIDTH}x{HEIGHT}, dot {DOT} px, "
        f"{cores} cores; {_load()}")
    rows = {"sequential": []} | {f"workers{w}": [] for w in counts}
    with tempfile.TemporaryDirectory(prefix="lbganim-bench-dask-") as tmp:
        tmp = Path(tmp)
        clip = tmp / "clip.mp4"
        make_clip(clip, shots)
        warmup()
        make_clip(tmp / "warm.mp4", (3, 2), 160, 90)
        _render(tmp / "warm.mp4", tmp / "warm")  # OpenCV, ffmpeg and numba ready
        out(f"  {'run':<16}{'wall s':>8}{'x seq':>7}{'CPU s':>8}{'x seq':>7}{'of which start-up s':>21}"
            f"{'bound':>7}   load")
        for r in range(repeat):
            c0 = _cpu()
            seq, unseen = _render(clip, tmp / "seq")
            seq_cpu = _cpu() - c0 + unseen
            rows["sequential"].append(dict(wall=seq, cpu=seq_cpu, ratio=1.0, cpu_ratio=1.0))
            out(f"  {'sequential':<16}{seq:>8.1f}{1.0:>7.2f}{seq_cpu:>8.1f}{1.0:>7.2f}{'':>21}{'':>7}   "
                f"{_load(short=True)}")
            for workers in counts:
                start = _cluster_start(workers)
                dest = tmp / f"w{workers}"
                c0 = _cpu()
                t, unseen = _render(clip, dest, ["--workers", str(workers)])
                cpu = _cpu() - c0 + unseen
                equal = _same_points(tmp / "seq" / "pts", dest / "pts")
                # the wall ratio if every core were busy from start to end: the run's CPU
                # time spread over the cores it can use, over the sequential wall time
                bound = cpu / min(workers, cores) / seq
                rows[f"workers{workers}"].append(dict(wall=t, cpu=cpu, ratio=t / seq, cpu_ratio=cpu / seq_cpu,
                                                      startup=start, equal=equal, bound=bound))
                label = f"--workers {workers}" + ("" if equal else "  POINTS DIFFER")
                out(f"  {label:<16}{t:>8.1f}{t / seq:>7.2f}{cpu:>8.1f}{cpu / seq_cpu:>7.2f}{start:>21.1f}"
                    f"{bound:>7.2f}   {_load(short=True)}")
    figures = {k: dict(rounds=v, **{m: float(np.median([x[m] for x in v]))
                                    for m in ("wall", "cpu", "ratio", "cpu_ratio")})
               for k, v in rows.items()}
    ratio = figures["workers2"]["ratio"]
    bound = float(np.median([x["bound"] for x in rows["workers2"]]))
    out(f"  target: --workers 2 <= {TARGET} x sequential (wall, start-up included): "
        f"{'met' if ratio <= TARGET else 'missed'} (median {ratio:.2f}, CPU {figures['workers2']['cpu_ratio']:.2f}; "
        f"bound {bound:.2f}: its CPU time spread over {min(2, cores)} busy cores); {_load()}")
    return figures


if __name__ == "__main__":
    run()
