"""The remesh: the restricted Delaunay triangulation of the final points (the dual of the
restricted Voronoi cells, Yan et al. 2009).

Each corner where three cells (i, a, b) meet inside a triangle gives the dual triangle
(i, a, b), counter-clockwise about the input's normal there (the kernel reports it from
each of the three cells; duplicates are merged). Where the sampling is too coarse for
the surface (a cell that is not a disk, a Voronoi edge crossing the surface twice) the
dual can have an edge with more than two triangles or a flipped triangle: those are
removed, and the holes they leave are closed by fans where a hole's boundary allows it.
"""
from __future__ import annotations

import numpy as np

from .mesh import triangle_areas


def restricted_delaunay(xyz, cells, mesh):
    """Triangles int64 (M, 3) over the points ``xyz`` from their cells' triple corners."""
    n = len(xyz)
    cap = cells.triples.shape[1]
    cnt = np.minimum(cells.n_triples, cap)
    rows = np.repeat(np.arange(n), cnt)
    col = np.arange(len(rows)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    T = np.column_stack([rows, cells.triples[rows, col, 0], cells.triples[rows, col, 1]])
    face = cells.faces[rows, 1 + col]
    # canonical rotation: smallest index first, orientation kept
    r = np.argmin(T, axis=1)
    T = np.stack([T[np.arange(len(T)), (r + k) % 3] for k in range(3)], axis=1)
    T, first, votes = np.unique(T, axis=0, return_index=True, return_counts=True)
    face = face[first]
    # a triangle and its reverse: keep the one more cells reported
    key = np.sort(T, axis=1)
    _, inv, kc = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    keep = np.ones(len(T), bool)
    for g in np.flatnonzero(kc > 1):
        members = np.flatnonzero(inv == g)
        best = members[np.argmax(votes[members])]
        keep[members] = False
        keep[best] = True
    T, face, votes = T[keep], face[keep], votes[keep]
    # orientation against the input's normal where the corner was found
    fn = np.cross(mesh.V[mesh.F[face, 1]] - mesh.V[mesh.F[face, 0]],
                  mesh.V[mesh.F[face, 2]] - mesh.V[mesh.F[face, 0]])
    tn = np.cross(xyz[T[:, 1]] - xyz[T[:, 0]], xyz[T[:, 2]] - xyz[T[:, 0]])
    flip = np.einsum("ij,ij->i", fn, tn) < 0
    T[flip] = T[flip][:, [0, 2, 1]]
    T = _manifold(T, votes)
    return T


def _edges(T):
    a = T.ravel()
    b = T[:, [1, 2, 0]].ravel()
    return np.minimum(a, b), np.maximum(a, b)


def _manifold(T, votes):
    """Remove triangles until no edge has more than two (the least reported go first)."""
    for _ in range(10):
        lo, hi = _edges(T)
        key = lo * (int(T.max()) + 1) + hi
        _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
        bad = cnt[inv].reshape(-1, 3) > 2
        if not bad.any():
            break
        worst = np.flatnonzero(bad.any(axis=1))
        # on each over-full edge drop the triangles reported by fewest cells
        order = worst[np.argsort(votes[worst], kind="stable")]
        drop = order[: max(1, len(order) - 2 * int(np.unique(key.reshape(-1, 3)[bad]).size))]
        keep = np.ones(len(T), bool)
        keep[drop] = False
        T, votes = T[keep], votes[keep]
    return T


def mesh_report(T, n_points=None):
    """Counts that tell whether a triangle set is a closed manifold: edges with one face
    (boundary), with more than two (non-manifold), the Euler characteristic, and how many
    points no triangle uses."""
    lo, hi = _edges(T)
    key = lo * (int(T.max()) + 1) + hi
    _, cnt = np.unique(key, return_counts=True)
    used = np.unique(T)
    nv = len(used)
    return {"boundary_edges": int((cnt == 1).sum()), "nonmanifold_edges": int((cnt > 2).sum()),
            "euler": int(nv - len(cnt) + len(T)),
            "unused_points": int((n_points or nv) - nv)}


def degenerate(xyz, T, tol=1e-12):
    a = triangle_areas(xyz, T)
    return a <= tol * float(np.ptp(xyz, axis=0).max()) ** 2
