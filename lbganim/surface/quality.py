"""Mesh quality as in the paper's Table 1 (after Yan et al. 2014).

Q = 6/sqrt(3) * A / (p h) per triangle (A area, p half-perimeter, h longest edge; 1 for
an equilateral triangle), the smallest and largest angles, the share of triangles with
an angle under 30 degrees, the share of vertices of valence 5 to 7, and the two-sided
Hausdorff distance to a reference surface in percent of the reference's bounding-box
diagonal.
"""
from __future__ import annotations

import numpy as np

from . import kernels as K

COLUMNS = ("vertices", "Q_min", "Q_avg", "theta_min", "theta_min_avg", "theta_max",
           "pct_theta_lt_30", "pct_valence_567", "hausdorff_pct")
HEADER = ("X", "Q_min", "Q_avg", "θ_min", "mean θ_min", "θ_max", "% θ<30°", "% V567", "d_H %")


def triangle_quality(V, F):
    """Q (float64 (M,)) and the three angles in degrees (M, 3) of each triangle."""
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    a = np.linalg.norm(B - C, axis=1)  # opposite corner 0
    b = np.linalg.norm(C - A, axis=1)
    c = np.linalg.norm(A - B, axis=1)
    area = 0.5 * np.linalg.norm(np.cross(B - A, C - A), axis=1)
    p = 0.5 * (a + b + c)
    h = np.maximum(np.maximum(a, b), c)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = 6.0 / np.sqrt(3.0) * area / (p * h)
        ang = np.degrees(np.stack([
            np.arccos(np.clip((b * b + c * c - a * a) / (2 * b * c), -1, 1)),
            np.arccos(np.clip((a * a + c * c - b * b) / (2 * a * c), -1, 1)),
            np.arccos(np.clip((a * a + b * b - c * c) / (2 * a * b), -1, 1))], axis=1))
    return np.nan_to_num(q), np.nan_to_num(ang)


def valence(F, n_vertices):
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    e = np.unique(e, axis=0)
    return np.bincount(e.ravel(), minlength=n_vertices)


def surface_samples(V, F, n, seed=0):
    """The vertices, the edge midpoints and ``n`` area-weighted random points of a mesh."""
    rng = np.random.default_rng(seed)
    a = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    t = rng.choice(len(F), size=n, p=a / a.sum())
    r = rng.random((n, 2))
    flip = r.sum(1) > 1
    r[flip] = 1 - r[flip]
    P = V[F[t, 0]] + r[:, :1] * (V[F[t, 1]] - V[F[t, 0]]) + r[:, 1:] * (V[F[t, 2]] - V[F[t, 0]])
    mids = 0.5 * (V[F] + V[F[:, [1, 2, 0]]]).reshape(-1, 3)
    return np.vstack([V[np.unique(F)], mids, P])


def distances_to(P, mesh, k=8):
    """Distance from each point to the mesh (closest point among the faces around its k
    nearest vertices)."""
    from scipy.spatial import cKDTree

    k = min(k, len(mesh.V))
    _, cand = cKDTree(mesh.V).query(P, k=k)
    cand = np.ascontiguousarray(np.asarray(cand).reshape(len(P), k), dtype=np.int64)
    out = np.empty_like(P)
    face = np.empty(len(P), np.int64)
    d2 = np.empty(len(P))
    K.closest_points(np.ascontiguousarray(P, dtype=np.float64), cand, mesh.V, mesh.F,
                     mesh.vf_start, mesh.vf_face, out, face, d2)
    return np.sqrt(d2)


def hausdorff(a, b, samples=200_000, seed=0):
    """Two-sided Hausdorff distance between meshes ``a`` and ``b`` (Mesh objects), from
    their vertices, edge midpoints and ``samples`` random surface points each."""
    da = distances_to(surface_samples(a.V, a.F, samples, seed), b)
    db = distances_to(surface_samples(b.V, b.F, samples, seed + 1), a)
    return float(max(da.max(), db.max()))


def table1(V, F, reference=None, samples=200_000) -> dict:
    """The Table 1 columns of mesh (V, F); the Hausdorff column needs ``reference`` (Mesh)."""
    from .mesh import build

    V = np.asarray(V, np.float64)
    F = np.asarray(F, np.int64)
    q, ang = triangle_quality(V, F)
    tmin = ang.min(axis=1)
    used = np.unique(F)
    val = valence(F, len(V))[used]
    row = {
        "vertices": int(len(used)),
        "Q_min": float(q.min()), "Q_avg": float(q.mean()),
        "theta_min": float(tmin.min()), "theta_min_avg": float(tmin.mean()),
        "theta_max": float(ang.max()),
        "pct_theta_lt_30": float(100.0 * np.mean(tmin < 30.0)),
        "pct_valence_567": float(100.0 * np.mean((val >= 5) & (val <= 7))),
        "hausdorff_pct": None,
    }
    if reference is not None:
        m = build(V, F, check=False)
        row["hausdorff_pct"] = 100.0 * hausdorff(m, reference, samples) / reference.diagonal()
    return row


def format_table(rows: dict[str, dict]) -> str:
    """Plain-text table, one row per named mesh."""
    width = max([5] + [len(n) for n in rows])
    head = f"{'mesh':<{width}}  " + "  ".join(f"{h:>10}" for h in HEADER)
    lines = [head]
    for name, r in rows.items():
        cells = []
        for c in COLUMNS:
            v = r[c]
            if v is None:
                cells.append(f"{'-':>10}")
            elif c == "vertices":
                cells.append(f"{v:>10d}")
            elif c.startswith("Q"):
                cells.append(f"{v:>10.3f}")
            else:
                cells.append(f"{v:>10.2f}")
        lines.append(f"{name:<{width}}  " + "  ".join(cells))
    return "\n".join(lines)


def density_at(mesh, P, faces, rho):
    """The per-vertex density interpolated linearly at points P lying on ``faces``."""
    a, b, c = (mesh.V[mesh.F[faces, k]] for k in range(3))
    v0, v1, v2 = b - a, c - a, P - a
    d00 = np.einsum("ij,ij->i", v0, v0)
    d01 = np.einsum("ij,ij->i", v0, v1)
    d11 = np.einsum("ij,ij->i", v1, v1)
    d20 = np.einsum("ij,ij->i", v2, v0)
    d21 = np.einsum("ij,ij->i", v2, v1)
    den = np.maximum(d00 * d11 - d01 * d01, 1e-300)
    v = (d11 * d20 - d01 * d21) / den
    w = (d00 * d21 - d01 * d20) / den
    r = rho[mesh.F[faces]]
    return (1 - v - w) * r[:, 0] + v * r[:, 1] + w * r[:, 2]


def density_correlation(out) -> dict:
    """How well the point density follows the target: per point, the local density
    1 / (its cell's area) against the target density rho(p) / (target mass). Returns the
    Pearson correlation of their logarithms and the median and 5-95 % range of their ratio."""
    res = out.points
    local = 1.0 / np.maximum(res.cells.area, 1e-300)
    want = density_at(out.mesh, res.xyz, res.face, out.rho) / res.target
    ok = (res.cells.area > 0) & (want > 0)
    ratio = local[ok] / want[ok]
    return {"correlation": float(np.corrcoef(np.log(local[ok]), np.log(want[ok]))[0, 1]),
            "ratio_median": float(np.median(ratio)),
            "ratio_p05": float(np.percentile(ratio, 5)), "ratio_p95": float(np.percentile(ratio, 95))}
