"""Benchmarks of the stippler, run by ``lbganim bench`` (``make bench``).

Five measurements, printed as plain-text tables:

1. One LBG iteration (cell statistics + split/keep/remove step) at 1200x1000 with about
   15k points from a converged set (the paper's section 4 figure: about 8 iterations per
   second on a GTX 980 Ti), and the statistics pass alone. Median of repeats, compile
   excluded. Target: <= 25 ms per iteration.
2. A 512x512 photograph from the default starting set (the dither start) to a finished
   set of about 20k dots (the dot size is chosen for that count): seconds, iterations,
   points. Target: <= 0.5 s.
3. One iteration at four sizes (pixels x points) to show how the cost grows, per point
   and per pixel.
4. The first iteration in a fresh process, with the kernels compiled from scratch
   (an empty ``NUMBA_CACHE_DIR``) and loaded from that cache (the same folder again),
   timed from process start. Target: cached < 2 s.
5. A 1411x1411 photograph (the sample upscaled) with 3 px dots (~190k dots) from the
   default starting set: the stippler in-process and ``lbganim image`` as a whole
   process; and the stippler from one point (``start_set = "point"``, the paper's start)
   beside. Target: <= 2.5 s whole process.

Timings on a shared machine are noisy: every figure is a median, and the spread
(min-max) and the CPU time (all threads together) are printed beside it.
"""
from __future__ import annotations

import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from ..errors import LbganimError

#: (side in pixels, points) of the scaling table
SIZES = ((256, 2_000), (512, 8_000), (1024, 30_000), (2048, 120_000))
SIZES_QUICK = SIZES[:3]

TARGET_ITERATION_MS = 25.0
TARGET_CONVERGE_S = 0.5
TARGET_CACHED_S = 2.0


# -- inputs ------------------------------------------------------------------------------------
def sample_density(width: int, height: int) -> np.ndarray:
    """The sample photograph as a darkness map of ``width`` x ``height`` (centre-cropped to
    the aspect ratio, then resized)."""
    import cv2

    from .. import density as D
    from ..io.image import sample

    g = D.to_grey(D.read_image(sample()))
    h, w = g.shape
    aspect = width / height
    if w / h > aspect:
        cw = max(int(round(h * aspect)), 1)
        x0 = (w - cw) // 2
        g = g[:, x0:x0 + cw]
    else:
        ch = max(int(round(w / aspect)), 1)
        y0 = (h - ch) // 2
        g = g[y0:y0 + ch]
    interp = cv2.INTER_AREA if width < g.shape[1] else cv2.INTER_CUBIC
    g = cv2.resize(np.ascontiguousarray(g), (width, height), interpolation=interp)
    return D.darkness(np.clip(g, 0.0, 1.0))


def dot_size_for(rho: np.ndarray, n: int) -> float:
    """Constant dot diameter whose ink, ``n`` times over, equals the density's mass."""
    return math.sqrt(4.0 * float(rho.sum(dtype=np.float64)) / (math.pi * n))


def converged_stippler(rho: np.ndarray, n: int, *, max_iterations: int = 50):
    """A Stippler holding a converged (or nearly so), relaxed set of about ``n`` points."""
    from ..params import StippleParams
    from ..stipple import Stippler

    st = Stippler(rho, StippleParams(size=dot_size_for(rho, n), max_iterations=max_iterations,
                                     relax_iterations=2))
    st.run()
    return st


# -- timing helpers ----------------------------------------------------------------------------
class Timing:
    """Median and spread of repeated measurements, in seconds.

    ``cpu`` holds the matching process CPU times (all threads together): on a loaded
    machine the wall time grows while the CPU time stays near the work done.
    """

    def __init__(self, samples, cpu=None):
        self.samples = sorted(samples)
        self.cpu = sorted(cpu) if cpu else []

    @property
    def cpu_median(self):
        return statistics.median(self.cpu) if self.cpu else float("nan")

    @property
    def median(self):
        return statistics.median(self.samples)

    def ms(self, digits=1):
        return f"{self.median * 1e3:.{digits}f}"

    def spread_ms(self, digits=1):
        return f"{self.samples[0] * 1e3:.{digits}f}-{self.samples[-1] * 1e3:.{digits}f}"


def time_iteration(st, repeats: int) -> tuple[Timing, Timing]:
    """(full step, statistics pass) timings on the stippler's current point set.

    Every repeat starts from the same points; one untimed call first so the arrays are
    warm and any compile for these shapes is done.
    """
    from ..stipple import History

    xy, ids, next_id = st.xy.copy(), st.ids.copy(), st.next_id
    history = st.history
    lower, upper = st.params.hysteresis(st.schedule_iteration)
    step, stats, cpu = [], [], []
    for r in range(repeats + 1):
        st.set_points(xy, ids, next_id)
        t = time.perf_counter()
        st.compute_stats()
        dt_stats = time.perf_counter() - t
        st.set_points(xy, ids, next_id)
        st.history = History()
        c = time.process_time()
        t = time.perf_counter()
        st.step(lower, upper)
        dt_step = time.perf_counter() - t
        dt_cpu = time.process_time() - c
        if r:
            stats.append(dt_stats)
            step.append(dt_step)
            cpu.append(dt_cpu)
    st.set_points(xy, ids, next_id)
    st.history = history
    return Timing(step, cpu), Timing(stats)


# -- the four measurements ---------------------------------------------------------------------
def bench_iteration(repeats: int, out):
    rho = sample_density(1200, 1000)
    st = converged_stippler(rho, 15_000)
    step, stats = time_iteration(st, repeats)
    ok = "ok" if step.median * 1e3 <= TARGET_ITERATION_MS else "above target"
    out(f"1. One iteration at 1200x1000, {len(st.xy)} points (converged set), "
        f"median of {repeats}:")
    out(f"   {'':28s} {'median ms':>10s} {'min-max ms':>14s} {'cpu ms':>8s}")
    out(f"   {'statistics + LBG step':28s} {step.ms():>10s} {step.spread_ms():>14s} "
        f"{step.cpu_median * 1e3:8.1f}   target <= {TARGET_ITERATION_MS:g} ms: {ok}")
    out(f"   {'statistics pass alone':28s} {stats.ms():>10s} {stats.spread_ms():>14s}")
    out(f"   -> {1.0 / step.median:.1f} iterations per second "
        f"(paper, GTX 980 Ti with supersampling 2: about 8)")
    return step


def bench_converge(repeats: int, out):
    from ..params import StippleParams
    from ..stipple import Stippler

    rho = sample_density(512, 512)
    n = 20_000
    p = StippleParams(size=dot_size_for(rho, n))
    Stippler(rho, p).run()  # untimed: warm caches and any compile for these shapes
    times, cpu, res = [], [], None
    for _ in range(repeats):
        c = time.process_time()
        t = time.perf_counter()
        st = Stippler(rho, p)
        res = st.run()
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    tm = Timing(times, cpu)
    h = res.history
    lbg = next((k + 1 for k in range(min(len(h), p.max_iterations))
                if h.splits[k] == 0 and h.removals[k] == 0), None)
    ok = "ok" if tm.median <= TARGET_CONVERGE_S else "above target"
    out(f"2. 512x512 photograph from the {p.start_set} start, dot size {p.size:.3f} px for ~{n} dots, "
        f"median of {repeats}:")
    out(f"   {'seconds':>8s} {'min-max s':>12s} {'cpu s':>7s} {'iterations':>11s} "
        f"{'LBG phase':>12s} {'points':>7s} {'mean mass/ink':>14s}")
    lbg_s = f"{lbg}" if lbg is not None else f"{p.max_iterations} (limit)"
    out(f"   {tm.median:8.3f} {tm.samples[0]:5.3f}-{tm.samples[-1]:<6.3f} {tm.cpu_median:7.3f} "
        f"{len(h):>11d} {lbg_s:>12s} {len(res):>7d} {float(np.mean(res.mass_ratio)):>14.4f}   "
        f"target <= {TARGET_CONVERGE_S:g} s: {ok}")
    out("   (iterations: all steps incl. balancing and relaxation; LBG phase: until an "
        "iteration neither split nor removed)")
    return tm


def bench_scaling(sizes, repeats: int, out):
    out(f"3. One iteration by size (converged sets; median of {repeats}):")
    out(f"   {'pixels':>11s} {'points':>7s} {'step ms':>9s} {'stats ms':>9s} "
        f"{'ns/point':>9s} {'ns/pixel':>9s} {'min-max step ms':>16s} {'cpu ms':>8s}")
    rows = []
    for side, n in sizes:
        rho = sample_density(side, side)
        # a capped LBG phase: the last iterations of a full run change a handful of points
        st = converged_stippler(rho, n, max_iterations=25)
        step, stats = time_iteration(st, repeats)
        m = len(st.xy)
        rows.append((side, m, step, stats))
        out(f"   {f'{side}x{side}':>11s} {m:>7d} {step.ms():>9s} {stats.ms():>9s} "
            f"{step.median * 1e9 / m:>9.0f} {step.median * 1e9 / (side * side):>9.2f} "
            f"{step.spread_ms():>16s} {step.cpu_median * 1e3:8.1f}")
    if len(rows) >= 2:
        (s0, n0, t0, _), (s1, n1, t1, _) = rows[0], rows[-1]
        growth = math.log(t1.median / t0.median) / math.log(n1 / n0)
        out(f"   cost grows as points^{growth:.2f} from {n0} to {n1} points "
            f"(pixels x{(s1 / s0) ** 2:.0f}, points x{n1 / n0:.0f})")
    return rows


_CHILD = r"""
import os, time
t0 = float(os.environ["LBGANIM_BENCH_T0"])
import numpy as np
t_import0 = time.time()
from lbganim.params import StippleParams
from lbganim.stipple import Stippler
t_import = time.time() - t_import0
y, x = np.mgrid[0:128, 0:128]
rho = (0.05 + 0.9 * x / 127.0).astype(np.float32)
st = Stippler(rho, StippleParams(size=3.0))
st.init_random(64)
st.step(*st.params.hysteresis(0))
print(f"{time.time() - t0:.6f} {t_import:.6f}")
"""


def _first_iteration(cache_dir: str, threads: int | None) -> tuple[float, float]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir, LBGANIM_BENCH_T0="")
    if threads:
        env["NUMBA_NUM_THREADS"] = str(threads)
    env.pop("NUMBA_DISABLE_JIT", None)
    t0 = time.time()
    env["LBGANIM_BENCH_T0"] = repr(t0)
    p = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True, text=True,
                       timeout=600)
    if p.returncode != 0:
        last = (p.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise RuntimeError(f"benchmark child process failed: {last}")
    total, imp = map(float, p.stdout.split()[-2:])
    return total, imp


def bench_first_call(threads, out):
    out("4. First iteration in a fresh process, from process start (python -c ...):")
    out(f"   {'':34s} {'seconds':>8s} {'of which import':>16s}")
    with tempfile.TemporaryDirectory(prefix="lbganim-numba-cache-") as cache:
        rows = []
        for label in ("cold: empty NUMBA_CACHE_DIR (compile)", "cached: same NUMBA_CACHE_DIR"):
            try:
                total, imp = _first_iteration(cache, threads)
            except (RuntimeError, subprocess.TimeoutExpired) as e:
                out(f"   {label:34s} failed: {e}")
                return None
            rows.append(total)
            out(f"   {label:34s} {total:8.2f} {imp:16.2f}")
    ok = "ok" if rows[1] < TARGET_CACHED_S else "above target"
    out(f"   cached target < {TARGET_CACHED_S:g} s: {ok}")
    return rows


#: the large still of the issue: side in pixels and dot diameter (about 190k dots)
LARGE_SIDE, LARGE_DOT = 1411, 3.0
TARGET_LARGE_S = 2.5


def large_photo(path) -> None:
    """The sample photograph centre-cropped to a square and upscaled (cubic) to
    LARGE_SIDE x LARGE_SIDE, written as an 8-bit grey PNG."""
    import cv2

    from .. import density as D
    from ..io.image import sample
    from ..io.sinks import write_png

    g = D.to_grey(D.read_image(sample()))
    h, w = g.shape
    s = min(h, w)
    g = g[(h - s) // 2:(h - s) // 2 + s, (w - s) // 2:(w - s) // 2 + s]
    g = cv2.resize(np.ascontiguousarray(g), (LARGE_SIDE, LARGE_SIDE), interpolation=cv2.INTER_CUBIC)
    write_png(path, np.clip(g * 255.0 + 0.5, 0, 255).astype(np.uint8))


def bench_large(repeats: int, out, *, one_point: bool = True):
    """The 1411x1411 photograph with 3 px dots from the default start: the stippler in
    this process (median of ``repeats``, CPU time beside) and ``lbganim image`` in a fresh
    process from start-up to the written points file; then (``one_point``) the stippler
    once from one point."""
    from ..density import load_density
    from ..params import DensityParams, StippleParams
    from ..stipple import Stippler

    with tempfile.TemporaryDirectory(prefix="lbganim-bench-large-") as tmp:
        photo = os.path.join(tmp, "photo.png")
        large_photo(photo)
        rho = load_density(photo, DensityParams())
        p = StippleParams(size=LARGE_DOT)
        times, cpu, res = [], [], None
        for _ in range(repeats):
            c = time.process_time()
            t = time.perf_counter()
            res = Stippler(rho, p).run()
            times.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
        tm = Timing(times, cpu)
        t = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "lbganim", "image", photo, "--size", f"{LARGE_DOT:g}",
                               "-o", os.path.join(tmp, "out.npz"), "-q", "--no-config-file"],
                              capture_output=True, text=True, timeout=3600)
        whole = time.perf_counter() - t
        if one_point:
            c = time.process_time()
            t = time.perf_counter()
            one = Stippler(rho, p.replace(start_set="point")).run()
            one_s, one_cpu = time.perf_counter() - t, time.process_time() - c

    def rms(r):
        return float(np.sqrt(np.mean((r.mass_ratio - 1.0) ** 2)))

    ok = "ok" if proc.returncode == 0 and whole <= TARGET_LARGE_S else "above target"
    out(f"5. {LARGE_SIDE}x{LARGE_SIDE} photograph (the sample, upscaled), {LARGE_DOT:g} px dots:")
    out(f"   {'start':>6s} {'stippler s':>10s} {'cpu s':>7s} {'iterations':>11s} {'points':>7s} "
        f"{'mean mass/ink':>14s} {'rms mass/ink-1':>15s} {'whole process s':>16s}")
    out(f"   {p.start_set:>6s} {tm.median:10.2f} {tm.cpu_median:7.2f} {len(res.history):>11d} {len(res):>7d} "
        f"{float(np.mean(res.mass_ratio)):>14.4f} {rms(res):>15.4f} "
        f"{whole if proc.returncode == 0 else float('nan'):>16.2f}   target <= {TARGET_LARGE_S:g} s "
        f"whole process: {ok}")
    if one_point:
        out(f"   {'point':>6s} {one_s:10.2f} {one_cpu:7.2f} {len(one.history):>11d} {len(one):>7d} "
            f"{float(np.mean(one.mass_ratio)):>14.4f} {rms(one):>15.4f} {'':>16s}   (one run, the paper's start)")
    return tm, whole


# -- driver ------------------------------------------------------------------------------------
def machine_lines(threads_set) -> list[str]:
    import numba

    try:
        affinity = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        affinity = os.cpu_count()
    try:
        layer = numba.threading_layer()
    except ValueError:  # only known after a parallel kernel ran
        layer = "(not yet chosen)"
    load = ""
    if hasattr(os, "getloadavg"):
        load = "  load average " + " ".join(f"{v:.2f}" for v in os.getloadavg())
    return [
        f"machine: {platform.machine()} {platform.processor() or ''}".rstrip()
        + f", {os.cpu_count()} cores ({affinity} usable){load}",
        f"python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}, "
        f"numba threads {numba.get_num_threads()} of {numba.config.NUMBA_NUM_THREADS}"
        + (" (set by --threads)" if threads_set else "") + f", threading layer {layer}",
    ]


def run(*, quick: bool = False, threads: int | None = None, first_call: bool = True,
        out=print) -> dict:
    """Run the benchmarks and print their tables with ``out``; returns the figures."""
    import numba

    from ..warmup import warmup

    if threads is not None:
        if not 1 <= threads <= numba.config.NUMBA_NUM_THREADS:
            raise LbganimError(f"--threads must be between 1 and {numba.config.NUMBA_NUM_THREADS} "
                               f"(got {threads})")
        numba.set_num_threads(threads)
    t_start = time.perf_counter()
    warmup()  # compile or load every kernel before anything is timed
    out(f"lbganim bench{' --quick' if quick else ''}")
    for line in machine_lines(threads is not None):
        out(line)
    out("Timings are medians of repeats; on a shared machine they vary, see min-max.")
    out("")
    figures = {}
    figures["iteration"] = bench_iteration(5 if quick else 15, out)
    out("")
    figures["converge"] = bench_converge(1 if quick else 3, out)
    out("")
    figures["scaling"] = bench_scaling(SIZES_QUICK if quick else SIZES, 3 if quick else 7, out)
    out("")
    if first_call:
        figures["first_call"] = bench_first_call(threads, out)
        out("")
    figures["large"] = bench_large(1 if quick else 3, out, one_point=not quick)
    out("")
    out(f"total bench time {time.perf_counter() - t_start:.1f} s")
    return figures


def main(argv=None) -> int:
    """``python -m lbganim.bench.still``: the same as ``lbganim bench``."""
    from ..cli import main as cli_main

    return cli_main(["bench", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
