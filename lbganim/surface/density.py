"""Densities on a mesh: uniform, from the mean squared curvature (paper section 5), or given.

Mean curvature comes from the cotangent Laplace-Beltrami operator: at a vertex,
Delta x = (1 / A) sum_j (cot a_ij + cot b_ij) / 2 (x_j - x_i), A its barycentric area, is
the mean curvature normal times 2, so H = |Delta x| / 2. The operator is robust on irregular
scanned meshes but noisy at the scale of the input's triangles, so the squared
curvature is smoothed over a few rings before it becomes a density.
"""
from __future__ import annotations

import numpy as np

from ..errors import LbganimError
from .mesh import Mesh


def _laplace(mesh: Mesh, X):
    """The cotangent Laplacian times X (NV, 3): sum_j (cot a_ij + cot b_ij) / 2 (x_j - x_i)
    at each vertex (numpy sums; scipy.sparse would cost 0.2 s to import)."""
    V, F = mesh.V, mesh.F
    nv = len(V)
    out = np.zeros((nv, X.shape[1]))
    for k in range(3):
        i, j, o = F[:, (k + 1) % 3], F[:, (k + 2) % 3], F[:, k]
        u = V[i] - V[o]
        v = V[j] - V[o]
        cross = np.linalg.norm(np.cross(u, v), axis=1)
        w = 0.5 * np.einsum("ij,ij->i", u, v) / np.maximum(cross, 1e-300)
        d = X[j] - X[i]
        for c in range(X.shape[1]):
            out[:, c] += np.bincount(i, w * d[:, c], nv) - np.bincount(j, w * d[:, c], nv)
    return out


def _edges(mesh: Mesh):
    """The mesh's edges, each once: int64 (NE,), (NE,)."""
    F = mesh.F
    a = np.concatenate([F[:, 0], F[:, 1], F[:, 2]])
    b = np.concatenate([F[:, 1], F[:, 2], F[:, 0]])
    key = np.unique(np.minimum(a, b) * len(mesh.V) + np.maximum(a, b))
    return key // len(mesh.V), key % len(mesh.V)


def _neighbour_sum(i, j, x, n):
    """Sum over each vertex's neighbours of x (edges i-j, each once)."""
    return np.bincount(i, x[j], n) + np.bincount(j, x[i], n)


def boundary_vertices(mesh: Mesh) -> np.ndarray:
    t, k = np.nonzero(mesh.face_adj < 0)
    return np.unique(np.concatenate([mesh.F[t, k], mesh.F[t, (k + 1) % 3]]))


def mean_curvature(mesh: Mesh) -> np.ndarray:
    """|H| per vertex (float64 (NV,)); boundary vertices take their interior neighbours' mean."""
    area = np.maximum(mesh.vertex_areas(), 1e-300)
    hn = _laplace(mesh, mesh.V) / area[:, None]
    H = 0.5 * np.linalg.norm(hn, axis=1)
    b = boundary_vertices(mesh)
    if len(b):
        # the operator is one-sided on the boundary: borrow from the interior
        inner = np.ones(len(H), bool)
        inner[b] = False
        i, j = _edges(mesh)
        n = len(H)
        for _ in range(4):
            s = _neighbour_sum(i, j, H * inner, n)
            c = _neighbour_sum(i, j, inner.astype(float), n)
            fill = b[c[b] > 0]
            H[fill] = s[fill] / c[fill]
            inner[fill] = True
            b = b[c[b] == 0]
            if not len(b):
                break
        H[b] = 0.0
        H = np.maximum(H, boundary_curvature(mesh))
    return H


def _boundary_loops(mesh: Mesh):
    """Boundary vertices with a vertex before and after (a -> b along each boundary edge):
    (vertices, previous, next), the last two int64 (NV,), -1 off the boundary."""
    t, k = np.nonzero(mesh.face_adj < 0)
    a, b = mesh.F[t, k], mesh.F[t, (k + 1) % 3]
    nxt = np.full(len(mesh.V), -1, np.int64)
    nxt[a] = b  # boundary edges run a -> b; a manifold boundary vertex has one of each
    prv = np.full(len(mesh.V), -1, np.int64)
    prv[b] = a
    return a[(nxt[a] >= 0) & (prv[a] >= 0)], prv, nxt


def _turning(mesh: Mesh, v, prv, nxt, reach):
    """Turning angle (radians) of the boundary at vertices v between the chords to the
    vertices ``reach`` steps back and ahead, and the mean chord length."""
    p, q = v.copy(), v.copy()
    for _ in range(reach):
        p = np.where(prv[p] >= 0, prv[p], p)
        q = np.where(nxt[q] >= 0, nxt[q], q)
    e1 = mesh.V[v] - mesh.V[p]
    e2 = mesh.V[q] - mesh.V[v]
    l1, l2 = np.linalg.norm(e1, axis=1), np.linalg.norm(e2, axis=1)
    c = np.einsum("ij,ij->i", e1, e2) / np.maximum(l1 * l2, 1e-300)
    return np.arccos(np.clip(c, -1, 1)), 0.5 * (l1 + l2)


def boundary_curvature(mesh: Mesh, reach: int = 2) -> np.ndarray:
    """Curvature of the boundary polylines at their vertices, 0 elsewhere: the turning
    angle between the chords to the vertices ``reach`` steps back and ahead, over the
    mean chord length (a scanner's jagged boundary is noisy edge by edge). A curved
    boundary needs points as much as a curved surface does, or the remesh's boundary
    chords cut its corners."""
    v, prv, nxt = _boundary_loops(mesh)
    ang, chord = _turning(mesh, v, prv, nxt, reach)
    out = np.zeros(len(mesh.V))
    out[v] = ang / np.maximum(chord, 1e-300)
    return out


def smooth(mesh: Mesh, values: np.ndarray, iterations: int) -> np.ndarray:
    """Area-weighted averaging over the one-ring, ``iterations`` times."""
    if iterations <= 0:
        return values
    i, j = _edges(mesh)
    n = len(mesh.V)
    area = mesh.vertex_areas()
    norm = area + _neighbour_sum(i, j, area, n)
    for _ in range(iterations):
        values = (area * values + _neighbour_sum(i, j, area * values, n)) / norm
    return values


def normalise(mesh: Mesh, rho: np.ndarray) -> np.ndarray:
    """Scale so the area-weighted mean is 1 (then a cell of area A at mean density has mass A)."""
    area = mesh.vertex_areas()
    mean = float(rho @ area) / float(area.sum())
    if not mean > 0:
        raise LbganimError("the density is zero everywhere")
    return rho / mean


def mean_edge_length(mesh: Mesh) -> float:
    V, F = mesh.V, mesh.F
    return float(np.linalg.norm(V[F] - V[F[:, [1, 2, 0]]], axis=2).mean())


def smoothing_passes(mesh: Mesh, length: float) -> int:
    """One-ring averaging passes that spread a value over about ``length``: averaging
    diffuses, so k passes reach about sqrt(k) edges."""
    return int(min(np.ceil((length / mean_edge_length(mesh)) ** 2), 1000))


def curvature_density(mesh: Mesh, *, contrast: float = 1.0, floor: float = 0.05,
                      smooth_rings: int = 3, ceiling: float = 0.0) -> np.ndarray:
    """Density from the mean squared curvature H^2 (float64 (NV,), area-mean 1).

    ``smooth_rings`` one-ring averaging passes smooth H^2 first (see
    :func:`smoothing_passes`). ``contrast`` raises the (smoothed, normalised) H^2 to that power: 1 puts points at
    density H^2, so edges are about 1 / |H| long; 0.5 halves the contrast. ``floor`` is
    the least density, relative to the mean, so flat areas still get points; a positive
    ``ceiling`` caps the density, relative to the mean.
    """
    H = mean_curvature(mesh)
    h2 = smooth(mesh, H * H, smooth_rings)
    if not np.any(h2 > 0):
        return np.ones(len(mesh.V))
    rho = normalise(mesh, h2) ** contrast
    rho = normalise(mesh, rho)
    if ceiling > 0:
        rho = np.minimum(rho, ceiling)
    rho = np.maximum(rho, floor)
    return normalise(mesh, rho)


def load_vertex_values(path, n_vertices=None) -> np.ndarray:
    """Per-vertex density values from a .npy file or a text file (one number per line)."""
    from pathlib import Path

    p = Path(path)
    if not p.exists():
        raise LbganimError(f"density file not found: {p}")
    if p.is_dir():
        raise LbganimError(f"cannot read density file {p}: it is a directory")
    try:
        v = np.load(p) if p.suffix.lower() == ".npy" else np.loadtxt(p, ndmin=1)
        v = np.asarray(v, dtype=np.float64).ravel()  # a .npy of text or records: not numbers
    except (ValueError, TypeError, OSError) as e:
        raise LbganimError(f"cannot read density file {p}: {str(e).splitlines()[0] if str(e) else type(e).__name__}") from None
    if not np.all(np.isfinite(v)) or np.any(v < 0) or v.ndim != 1:
        raise LbganimError(f"density file {p} must hold finite values >= 0")
    if n_vertices is not None and len(v) != n_vertices:
        raise LbganimError(f"density file {p} has {len(v)} values for {n_vertices} vertices")
    return v
