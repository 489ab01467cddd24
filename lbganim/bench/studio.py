"""The studio's live view in a real browser: ``python -m lbganim.bench.studio``.

Starts ``lbganim studio``, drives headless Chromium (Playwright, ``/usr/bin/chromium``) on a
512x512 photograph (the sample, centre-cropped and resized) with the dot size of about 20k
dots, and prints what the page measured with ``performance.now()``:

* the time from opening the picture to its first update (received, and drawn);
* the live updates per second from the first update to the converged set, and while the
  set holds at least 90% of its final dots;
* the time from a changed value to its first update (a warm start), and the warm run's
  updates per second (all of it near the final count);
* the dot count, the page's drawing time per update, and the stippler's own iteration
  time at that count in this process (the bound on the update rate);
* the load average before and after (the figures mean little on a busy machine).

Options: ``--dots N`` (default 20000), ``--changes K`` value changes (default 3),
``--keep DIR`` to keep the screenshot ``studio-bench.png`` there.
"""
from __future__ import annotations

import argparse
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

CHROMIUM = "/usr/bin/chromium"


def photo(path: Path, side: int = 512) -> np.ndarray:
    """The sample photograph as a ``side`` x ``side`` PNG; returns its darkness."""
    import cv2

    from .. import density as D
    from ..io.image import sample

    g = cv2.imread(str(sample()), cv2.IMREAD_GRAYSCALE)
    h, w = g.shape
    s = min(h, w)
    g = g[(h - s) // 2:(h - s) // 2 + s, (w - s) // 2:(w - s) // 2 + s]
    g = cv2.resize(g, (side, side), interpolation=cv2.INTER_AREA if side < s else cv2.INTER_CUBIC)
    cv2.imwrite(str(path), g)
    return D.darkness(D.to_grey(D.read_image(path)))


def stippler_iteration_ms(rho, size: float) -> tuple[float, int]:
    """Median wall time of one of the stippler's iterations at >= 90% of its final count
    (this process, no browser), and that count."""
    from ..params import StippleParams
    from ..stipple import Stippler
    from ..warmup import warmup

    warmup()
    stamps = []
    st = Stippler(rho, StippleParams(size=size))
    res = st.run(callback=lambda s: stamps.append((time.perf_counter(), len(s.xy))))
    n = len(res)
    dt = [b[0] - a[0] for a, b in zip(stamps, stamps[1:]) if b[1] >= 0.9 * n]
    return 1000 * statistics.median(dt), n


#: the same dots as one canvas path of arcs (the page's drawing before it drew pixels), for comparison
ARCS = """() => {
  const pts = window.studio.lastUpdate, c = document.createElement('canvas'), g = c.getContext('2d');
  c.width = pts.width; c.height = pts.height;
  const t = [];
  for (let k = 0; k < 30; k++) {
    const t0 = performance.now();
    g.fillStyle = '#fff'; g.fillRect(0, 0, c.width, c.height); g.fillStyle = '#000'; g.beginPath();
    for (let i = 0; i < pts.n; i++) { const r = 0.5 * pts.d[i], x = pts.xy[2 * i], y = pts.xy[2 * i + 1];
      g.moveTo(x + r, y); g.arc(x, y, r, 0, 6.283185307179586); }
    g.fill(); g.getImageData(0, 0, 1, 1); t.push(performance.now() - t0);
  }
  return t.sort((a, b) => a - b); }"""


def cpu_seconds(root: int) -> dict[int, float]:
    """CPU seconds (user + system) of ``root`` and every process under it, by pid (Linux
    /proc; empty elsewhere)."""
    tick = os.sysconf("SC_CLK_TCK")
    procs = {}
    for d in Path("/proc").glob("[0-9]*"):
        try:
            f = (d / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        procs[int(d.name)] = (int(f[1]), (int(f[11]) + int(f[12])) / tick)
    out, todo = {}, [root]
    while todo:
        p = todo.pop()
        if p in procs:
            out[p] = procs[p][1]
            todo += [q for q, (pp, _) in procs.items() if pp == p]
    return out


def start_studio(out: Path):
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "") if env.get("PYTHONPATH") else root
    proc = subprocess.Popen([sys.executable, "-m", "lbganim", "studio", "--no-browser", "--port", "0",
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)
    line = proc.stdout.readline()
    if not line.startswith("studio: http"):
        proc.kill()
        raise SystemExit(f"the studio did not start: {line!r} {proc.stderr.read()}")
    return proc, line.split(" ", 1)[1].strip()


def rates(trace, gen: int, final: int) -> dict:
    """Live updates per second of run ``gen`` from the page's trace (rows: ms, dots, kind,
    generation, drawn)."""
    live = [r for r in trace if r[3] == gen and r[2] == 1]
    out = {"updates": len(live), "drawn": sum(1 for r in live if r[4])}
    if len(live) > 1:
        out["rate"] = (len(live) - 1) / ((live[-1][0] - live[0][0]) / 1000)
    big = [r for r in live if r[1] >= 0.9 * final]
    if len(big) > 1:
        out["rate_big"] = (len(big) - 1) / ((big[-1][0] - big[0][0]) / 1000)
        out["big"] = len(big)
    return out


def wait_exact(pg, after_gen: int):
    # polled every 100 ms, not at every animation frame (which would add work to the page)
    pg.wait_for_function(f"window.studio.exact && window.studio.lastGen > {after_gen}", timeout=300_000,
                         polling=100)
    return pg.evaluate("[window.studio.dots, window.studio.lastGen]")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m lbganim.bench.studio", description=__doc__.split("\n")[0])
    ap.add_argument("--dots", type=int, default=20_000)
    ap.add_argument("--changes", type=int, default=3)
    ap.add_argument("--keep", metavar="DIR")
    a = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    from .still import dot_size_for

    load0 = os.getloadavg()
    tmp = Path(tempfile.mkdtemp(prefix="lbganim-bench-studio-"))
    proc = None
    try:
        pic = tmp / "photo512.png"
        rho = photo(pic)
        size = round(dot_size_for(rho, a.dots), 2)  # the dots' ink equals the picture's
        iter_ms, n_alone = stippler_iteration_ms(rho, size)
        proc, url = start_studio(tmp / "out")
        with sync_playwright() as p:
            args = ["--no-sandbox"] if os.geteuid() == 0 else []
            b = p.chromium.launch(executable_path=CHROMIUM if os.path.exists(CHROMIUM) else None, args=args)
            pg = b.new_page(viewport={"width": 1280, "height": 900})
            pg.goto(url)
            pg.wait_for_function("window.studio && window.studio.ready", timeout=60_000)
            pg.fill('[name="stipple.size"]', str(size))
            pg.press('[name="stipple.size"]', "Tab")
            # once for the compile caches and the page's first draw, then measured
            pg.click("#sample")
            wait_exact(pg, -1)
            gen0 = pg.evaluate("window.studio.lastGen")
            pg.evaluate("window.studio.drawTotal = 0; window.studio.drawn = 0")
            cpu0, t0 = cpu_seconds(os.getpid()), time.perf_counter()
            pg.set_input_files("#file", str(pic))
            dots, gen = wait_exact(pg, gen0)
            cpu1, t1 = cpu_seconds(os.getpid()), time.perf_counter()
            studio_pids = set(cpu_seconds(proc.pid))
            cold_gen = gen
            trace = pg.evaluate("window.studio.trace")
            t = pg.evaluate("window.studio.timing")
            first = t["firstUpdate"]
            drawn = [r for r in trace if r[3] == gen and r[4]]
            cold = rates(trace, gen, dots)
            draw_ms = pg.evaluate("window.studio.drawTotal / Math.max(window.studio.drawn, 1)")
            own = pg.evaluate("window.studio.drawTimes(30)")
            arcs = pg.evaluate(ARCS)
            lat, warm = [], []
            for k in range(a.changes):
                v = size * (0.97 if k % 2 == 0 else 1.0)
                pg.fill('[name="stipple.size"]', f"{v:.3f}")
                pg.press('[name="stipple.size"]', "Tab")
                d2, g2 = wait_exact(pg, gen)
                lat.append(pg.evaluate("window.studio.timing.changeLatency"))
                warm.append(rates(pg.evaluate("window.studio.trace"), g2, d2))
                gen = g2
            used = {p: cpu1.get(p, 0.0) - cpu0.get(p, 0.0) for p in cpu1 if p != os.getpid()}
            cpu_studio = sum(v for p, v in used.items() if p in studio_pids)
            cpu_browser = sum(v for p, v in used.items() if p not in studio_pids)
            if a.keep:
                Path(a.keep).mkdir(parents=True, exist_ok=True)
                pg.screenshot(path=str(Path(a.keep) / "studio-bench.png"))
            b.close()
        load1 = os.getloadavg()
        print(f"lbganim studio live view: {pic.name} 512x512, dot size {size} px, headless Chromium")
        print(f"  load average before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, "
              f"after {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f} ({os.cpu_count()} CPUs)")
        print(f"  dots (converged, the command's count): {dots}")
        print(f"  first update after opening: {first:.3f} s"
              + (f" (drawn {(drawn[0][0] - trace[[r[3] for r in trace].index(cold_gen)][0]) / 1000 + first:.3f} s)"
                 if drawn else ""))
        print(f"  cold run: {cold['updates']} live updates ({cold['drawn']} drawn), "
              f"{cold.get('rate', 0):.1f}/s from the first point, "
              f"{cold.get('rate_big', 0):.1f}/s over the {cold.get('big', 0)} at >= 90% of the dots")
        print(f"  change to first update: {', '.join(f'{x:.3f}' for x in lat)} s "
              f"(median {statistics.median(lat):.3f} s)" if lat else "  no changes")
        for k, w in enumerate(warm):
            print(f"  warm run {k + 1}: {w['updates']} live updates ({w['drawn']} drawn), "
                  f"{w.get('rate', 0):.1f}/s, {w.get('rate_big', 0):.1f}/s at >= 90% of the dots")
        if cold["updates"]:
            k = cold["updates"]
            per = (cpu_studio + cpu_browser) / k
            print(f"  CPU of the cold run ({t1 - t0:.2f} s, read to converged): studio {1000 * cpu_studio / k:.0f} ms, "
                  f"browser {1000 * cpu_browser / k:.0f} ms a live update (on {os.cpu_count()} idle "
                  f"cores: at most {os.cpu_count() / per:.0f} updates/s)")
        print(f"  page drawing: {draw_ms:.1f} ms an update while live; the last update drawn 30 times: "
              f"min {own[0]:.1f} ms, median {own[15]:.1f} ms (as one canvas path of arcs: min "
              f"{arcs[0]:.1f} ms, median {arcs[15]:.1f} ms)")
        print(f"  the stippler alone (this process): {iter_ms:.1f} ms an iteration at >= 90% of "
              f"{n_alone} dots, {1000 / iter_ms:.1f} iterations/s")
        return 0
    finally:
        if proc is not None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
