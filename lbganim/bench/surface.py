"""Benchmark of the surface sampler (paper section 5, Table 1), for ``make bench``.

From reading a mesh to writing its remesh: ~35k input vertices to 4750 curvature-adaptive
vertices (the paper's bunny row), with the time per stage, the LBG iterations, the Table 1
columns and how well the point density follows the target density. Without a mesh file
(the Stanford bunny is not shipped) a procedural bumpy sphere of about the bunny's size
stands in.
"""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

#: the paper's Table 1 bunny row, the floor of every column
PAPER_BUNNY = {"vertices": 4746, "Q_min": 0.390, "Q_avg": 0.799, "theta_min": 17.72,
               "theta_min_avg": 43.93, "theta_max": 129.24, "pct_theta_lt_30": 0.766,
               "pct_valence_567": 95.1, "hausdorff_pct": 0.47}
#: larger is better for these columns, smaller for the others
_HIGHER = {"Q_min", "Q_avg", "theta_min", "theta_min_avg", "pct_valence_567"}


def bumpy_sphere(path):
    """An icosphere with 40,962 vertices and smooth radial bumps, written to ``path``."""
    from ..surface import mesh as M

    m = M.icosphere(6)
    d = m.V
    r = 1.0 + 0.08 * np.sin(5 * d[:, 0]) * np.sin(4 * d[:, 1] + 1) * np.cos(3 * d[:, 2]) \
        + 0.05 * np.exp(-((d[:, 2] - 0.9) ** 2) / 0.01)
    M.write_mesh(path, d * r[:, None], m.F)
    return path


def run(mesh=None, *, points=4750, quick=False, threads=None):
    """Time ``lbganim surface`` stages on ``mesh`` (a path; default the environment's
    LBGANIM_BENCH_MESH, else a procedural stand-in) and print the Table 1 row."""
    import numba

    from ..params import GROUPS  # noqa: F401  (SurfaceParams registers itself)
    from ..surface import mesh as M
    from ..surface.params import SurfaceParams
    from ..surface.pipeline import make_density, remesh
    from ..surface.quality import density_correlation, format_table, table1

    if threads:
        numba.set_num_threads(threads)
    mesh = mesh or os.environ.get("LBGANIM_BENCH_MESH")
    with tempfile.TemporaryDirectory() as tmp:
        if mesh is None:
            mesh = bumpy_sphere(Path(tmp) / "bumpy.ply")
            name = "bumpy sphere (procedural)"
        else:
            name = Path(mesh).name
        # warm-up: compile or load every kernel on a tiny mesh first
        remesh(M.icosphere(2), SurfaceParams(points=40, density="uniform"))
        c0 = time.process_time()
        t0 = time.perf_counter()
        m, _, _ = M.read_mesh(mesh)
        t1 = time.perf_counter()
        p = SurfaceParams(points=points)
        rho = make_density(m, p)
        t2 = time.perf_counter()
        out = remesh(m, p, rho=rho)
        t3 = time.perf_counter()
        M.write_mesh(Path(tmp) / "out.ply", out.V, out.F)
        t4 = time.perf_counter()
        cpu = time.process_time() - c0
    h = out.points.history
    print(f"\nSurface remeshing: {name}, {len(m.V)} -> {len(out.V)} vertices "
          f"({numba.get_num_threads()} threads, load {os.getloadavg()[0]:.1f})")
    print(f"  read {t1 - t0:.2f} s, density {t2 - t1:.2f} s, sampling + remesh {t3 - t2:.2f} s, "
          f"write {t4 - t3:.2f} s; total {t4 - t0:.2f} s, CPU {cpu:.2f} s (all threads; "
          f"without the imports and the kernels' loading, which the whole command adds: "
          f"time it with `time lbganim surface MESH --points {points} -o out.ply`)")
    print(f"  iterations: {out.points.lbg_iterations} split/remove until converged, {len(h)} in all; "
          f"remesh: {out.report}")
    row = table1(out.V, out.F, m, samples=50_000 if quick else 200_000)
    print(format_table({"paper (bunny)": PAPER_BUNNY, "lbganim": row}))
    worse = [c for c, v in PAPER_BUNNY.items() if c != "vertices" and row[c] is not None
             and ((row[c] < v) if c in _HIGHER else (row[c] > v))]
    print("  every column at least the paper's" if not worse else f"  below the paper on: {', '.join(worse)}")
    dc = density_correlation(out)
    print(f"  point density vs target density: correlation of logs {dc['correlation']:.3f}, ratio "
          f"median {dc['ratio_median']:.2f} (5-95 %: {dc['ratio_p05']:.2f}-{dc['ratio_p95']:.2f})")
    return {"seconds": t4 - t0, "cpu_seconds": cpu, "iterations": len(h), "table1": row,
            "density": dc}
